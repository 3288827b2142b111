#include "teleop/hw/can/drive_server.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

using namespace teleop;
using namespace teleop::hw::can;

namespace {
std::string temp_path(const char* tag) {
  return (std::filesystem::temp_directory_path() / ("teleop-drive-state-" + std::to_string(::getpid()) + "-" + tag)).string();
}
}  // namespace

TEST(DriveStateFile, KeepsTheSnapshotForTheNextProcess) {
  const std::string path = temp_path("roundtrip");
  std::filesystem::remove(path);
  SimBusSnapshot s;
  s.t_ns = 123456789;
  s.position_rad = {0.5, -0.25};
  s.drives.push_back({1, cia402::State::OperationEnabled, 0, 500, true});
  s.drives.push_back({2, cia402::State::Fault, 0x2310, 500, false});
  {
    DriveStateFile f(path);
    EXPECT_FALSE(f.load().has_value());  // a new file holds nothing
    f.store(s);
  }  // the process is gone (no flush, no close needed: a shared mapping)
  DriveStateFile again(path);
  const auto got = again.load();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->t_ns, s.t_ns);
  EXPECT_EQ(got->position_rad, s.position_rad);
  ASSERT_EQ(got->drives.size(), 2u);
  EXPECT_EQ(got->drives[0].node, 1);
  EXPECT_EQ(got->drives[0].state, cia402::State::OperationEnabled);
  EXPECT_TRUE(got->drives[0].monitor_armed);
  EXPECT_EQ(got->drives[0].rpdo_timeout_ms, 500);
  EXPECT_EQ(got->drives[1].state, cia402::State::Fault);
  EXPECT_EQ(got->drives[1].error_code, 0x2310);
  std::filesystem::remove(path);
}

TEST(DriveStateFile, IgnoresAForeignFileAndRefusesAnUnusablePath) {
  const std::string path = temp_path("foreign");
  {
    std::ofstream o(path, std::ios::binary);
    o << std::string(4096, 'x');
  }
  DriveStateFile f(path);
  EXPECT_FALSE(f.load().has_value());
  std::filesystem::remove(path);
  try {
    DriveStateFile bad("/nonexistent-dir/x.state");
    ADD_FAILURE() << "no error";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--state-file /nonexistent-dir/x.state"), std::string::npos) << e.what();
  }
}
