#pragma once
// Shared helpers for the net tests: a file writer and the tc-table check; the scratch directory
// is test_support::TempDir (temp_dir.hpp, included here), which also removes itself.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "temp_dir.hpp"
#include "teleop/net/dist_table.hpp"

namespace teleop::net::testing {

inline std::filesystem::path write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

/// True if iproute2's normal/pareto/paretonormal tables are where load_dist_table() looks.
inline bool have_tc_tables() {
  for (const auto& d : tc_dist_dirs()) {
    std::error_code ec;
    if (std::filesystem::exists(d / "normal.dist", ec) && std::filesystem::exists(d / "pareto.dist", ec) &&
        std::filesystem::exists(d / "paretonormal.dist", ec)) {
      return true;
    }
  }
  return false;
}

}  // namespace teleop::net::testing
