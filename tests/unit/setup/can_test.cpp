// `device: {kind: can}`: keys parsed and validated with the YAML path in the message (exit code 2
// upstream); no socket is opened here (parse only), the interface is checked in the VM tests.
#include "teleop/setup/can.hpp"
#include "teleop/setup/parse.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "teleop/core/config.hpp"
#include "teleop/core/error.hpp"

namespace teleop::setup {
namespace {

using testing::HasSubstr;

const char* kDevice = R"(
kind: can
plant: scara
interface: vcan0
mode: cst
sync_period_ms: 5
heartbeat_ms: 50
nodes:
  - {id: 1, joint: 0, counts_per_rad: 1000, rated_torque_Nm: 2}
  - {id: 2, joint: 1, counts_per_rad: 1000, rated_torque_Nm: 2}
)";

std::string error_of(const std::string& assignment) {
  YAML::Node n = core::load_yaml_string(kDevice, "test");
  if (!assignment.empty()) core::apply_override(n, assignment);
  try {
    (void)parse_can_device(core::ConfigNode(n, "slave.device"), 0.06);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CanSetup, ParsesTheExampleKeys) {
  const auto p = parse_can_device(core::ConfigNode(core::load_yaml_string(kDevice, "test"), "slave.device"), 0.06);
  EXPECT_EQ(p.interface, "vcan0");
  EXPECT_EQ(p.mode, hw::can::DriveMode::Cst);
  EXPECT_DOUBLE_EQ(p.sync_period_ms, 5.0);
  EXPECT_EQ(p.heartbeat_ms, 50);
  ASSERT_EQ(p.nodes.size(), 2u);
  EXPECT_EQ(p.nodes[1].id, 2);
  EXPECT_EQ(p.nodes[1].joint, 1);
  EXPECT_DOUBLE_EQ(p.nodes[1].rated_torque_Nm, 2.0);
  EXPECT_DOUBLE_EQ(p.effort_to_Nm, 0.06);  // the setup's default
}

TEST(CanSetup, ErrorsNameTheKey) {
  EXPECT_EQ(error_of(""), "(no error)");
  EXPECT_THAT(error_of("nodes=[{id: 1, joint: 0}, {id: 128, joint: 1}]"),
              HasSubstr("slave.device.nodes[1].id: value 128 is outside the allowed range [1, 127]"));
  EXPECT_THAT(error_of("nodes=[{id: 1, joint: 0}, {id: 1, joint: 1}]"), HasSubstr("slave.device.nodes[1].id"));
  EXPECT_THAT(error_of("nodes=[{id: 1, jiont: 0}]"), HasSubstr("slave.device.nodes[0]"));
  EXPECT_THAT(error_of("nodes=[]"), HasSubstr("slave.device.nodes"));
  EXPECT_THAT(error_of("mode=csv"), HasSubstr("slave.device.mode"));
  EXPECT_THAT(error_of("sync_period_ms=0"), HasSubstr("slave.device.sync_period_ms"));
  EXPECT_THAT(error_of("heartbeat_ms=0"), HasSubstr("slave.device.heartbeat_ms"));
  EXPECT_THAT(error_of("interfce=can0"), HasSubstr("interfce"));
  EXPECT_THAT(error_of("nodes=[3]"), HasSubstr("slave.device.nodes[0]: expected a map"));
}

TEST(CanSetup, MissingInterfaceNamesTheKey) {
  const auto p = parse_can_device(core::ConfigNode(core::load_yaml_string(kDevice, "test"), "slave.device"), 0.06);
  auto q = p;
  q.interface = "nosuchcan3";
  try {
    (void)make_can_device(q, "slave.device");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("slave.device.interface: CAN interface 'nosuchcan3'"));
  }
}

}  // namespace
}  // namespace teleop::setup
