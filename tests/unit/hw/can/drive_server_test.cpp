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

namespace {
std::string drive_params_error(const DriveBusFlags& f) {
  try {
    (void)drive_params(f);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DriveParams, OneDrivePerNodeFlagWithTheSharedParametersAndTheFaultsOnOne) {
  DriveBusFlags f;
  f.nodes = {"3", "5:0"};
  f.counts_per_rad = 4096.0;
  f.kp_Nm_per_rad = 7.0;
  f.fault_node = 5;
  f.emcy_at_s = 2.5;
  f.emcy_code = "0x3210";
  const auto d = drive_params(f);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].node, 3);
  EXPECT_EQ(d[0].joint, 0);  // its position
  EXPECT_EQ(d[1].node, 5);
  EXPECT_EQ(d[1].joint, 0);  // given
  EXPECT_EQ(d[0].counts_per_rad, 4096.0);
  EXPECT_EQ(d[1].kp_Nm_per_rad, 7.0);
  EXPECT_LT(d[0].faults.emcy_at_s, 0.0);
  EXPECT_EQ(d[1].faults.emcy_at_s, 2.5);
  EXPECT_EQ(d[1].faults.emcy_code, 0x3210);
  f.fault_node = 0;  // default: the first
  const auto e = drive_params(f);
  EXPECT_EQ(e[0].faults.emcy_at_s, 2.5);
  EXPECT_LT(e[1].faults.emcy_at_s, 0.0);
}

TEST(DriveParams, BadFlagsNameTheFlagAndTheValue) {
  DriveBusFlags f;
  f.nodes = {"1:x"};
  EXPECT_EQ(drive_params_error(f), "--node '1:x': expected NODE_ID[:JOINT] (integers, e.g. 1:0)");
  f.nodes = {"128"};
  EXPECT_EQ(drive_params_error(f), "--node '128': node id 128 is outside 1..127");
  f.nodes = {"1:2"};
  EXPECT_EQ(drive_params_error(f), "--node '1:2': joint 2 is outside 0..1 (the SCARA has two)");
  f.nodes = {"1", "2", "3"};  // the third defaults to joint 2
  EXPECT_EQ(drive_params_error(f), "--node '3': joint 2 is outside 0..1 (the SCARA has two)");
  f.nodes = {"1"};
  f.emcy_code = "0x10000";
  EXPECT_EQ(drive_params_error(f), "--emcy-code '0x10000': expected a code 0x0001..0xFFFF (e.g. 0x2310)");
  f.emcy_code = "0x2310";
  f.fault_node = 9;
  EXPECT_EQ(drive_params_error(f), "--fault-node 9 is not one of the --node ids");
  f.nodes.clear();
  EXPECT_NE(drive_params_error(f), "");
}

TEST(DriveParams, TheArmHasTheDrivesOwnPowerStage) {
  const plant::ScaraParams p = drive_arm_params();
  EXPECT_EQ(p.motor.input_delay_s, 0.0);
  EXPECT_EQ(p.motor.current_sensor_delay_s, 0.0);
  EXPECT_EQ(p.dac_bits, 0);
  EXPECT_EQ(p.substep_s, 5e-4);
  EXPECT_NO_THROW(plant::validate(p));
}
