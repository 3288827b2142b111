#pragma once
// Shared helpers for the net tests: a per-test scratch directory and file writer.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "teleop/net/dist_table.hpp"

namespace teleop::net::testing {

inline std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string("teleop-net-") + info->test_suite_name() + "-" + info->name() + "-" +
                           std::to_string(::getpid());
  const auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::create_directories(dir);
  return dir;
}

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
