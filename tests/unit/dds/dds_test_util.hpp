#pragma once
// Shared by the dds tests: a private domain per test (pid + test name) on the localhost profile,
// so parallel ctest runs and other users' DDS traffic never meet ours, and no packet leaves lo.
#include <gtest/gtest.h>
#include <unistd.h>

#include <functional>
#include <string>

#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/domain.hpp"

namespace teleop::dds::test {

inline std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("none");
}

inline std::uint32_t private_domain() {
  const std::uint64_t h = std::hash<std::string>{}(test_name());
  return auto_domain_id(h ^ (static_cast<std::uint64_t>(::getpid()) << 20));
}

/// A partition name unique to this test and process (second layer of isolation).
inline std::string private_partition(const std::string& suffix) {
  return "t" + std::to_string(::getpid()) + "_" + std::to_string(std::hash<std::string>{}(test_name()) % 100000) +
         "_" + suffix;
}

}  // namespace teleop::dds::test
