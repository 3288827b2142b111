#pragma once
// Shared helpers for the net tests: a file writer and the tc-table check; the scratch directory
// is test_support::TempDir (temp_dir.hpp, included here), which also removes itself.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "capability.hpp"
#include "temp_dir.hpp"
#include "teleop/net/dist_table.hpp"

namespace teleop::net::testing {

inline std::filesystem::path write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

/// "" if iproute2's normal/pareto/paretonormal tables are where load_dist_table() looks, else why
/// not (for TELEOP_REQUIRE_CAPABILITY: CI installs iproute2, so there a missing table fails).
inline std::string need_tc_tables() {
  for (const auto& d : tc_dist_dirs()) {
    std::error_code ec;
    if (std::filesystem::exists(d / "normal.dist", ec) && std::filesystem::exists(d / "pareto.dist", ec) &&
        std::filesystem::exists(d / "paretonormal.dist", ec)) {
      return "";
    }
  }
  return "iproute2's tc distribution tables (normal, pareto, paretonormal .dist) not installed";
}

}  // namespace teleop::net::testing
