// In the VM: examples/scara_daq.yaml on comedi_test — the experiment file's device section builds
// an hw::ComediDevice (setup/ factory), the slave's controller commands go out on AO 0/1 and come
// back on AI 0/1 through the example's scales, and bad channels name the config key.
#include "teleop/hw/daq/comedi_device.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/setup/factory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace teleop;

namespace {
const std::string kExample = std::string(TELEOP_SOURCE_DIR) + "/examples/scara_daq.yaml";
}

TEST(ScaraDaq, TheExampleBuildsAComediDeviceThatLoopsBack) {
  const setup::ExperimentConfig cfg = setup::load_experiment(kExample, {"slave.rate_hz=200", "master.rate_hz=200"});
  setup::NodeParts parts = setup::build_parts(node::Role::Slave, cfg);
  auto* dev = dynamic_cast<hw::ComediDevice*>(parts.device.get());
  ASSERT_NE(dev, nullptr);
  EXPECT_EQ(dev->dof(), 2);
  ASSERT_NE(parts.controller, nullptr);
  core::Command cmd;
  cmd.effort = core::Vec3(6.0, -3.0, 0.0);  // motor volts: 5 V and −2.5 V at the card
  ASSERT_EQ(dev->write(cmd), hw::Status::Ok) << dev->last_error();
  core::Measurement m;
  ASSERT_EQ(dev->read(m), hw::Status::Ok) << dev->last_error();
  // comedi_test: x = 0.3 rad/V · (0.8333 V/V · u)
  const double step_rad = 0.3 * dev->input_converter(0).step();
  EXPECT_NEAR(m.position(0), 0.3 * 0.8333 * 6.0, step_rad);
  EXPECT_NEAR(m.position(1), 0.3 * 0.8333 * -3.0, step_rad);
}

TEST(ScaraDaq, BadChannelsNameTheConfigKey) {
  try {
    (void)setup::load_experiment(kExample, {"slave.device.inputs=[{channel: 0}, {channel: 8, axis: 1}]"});
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("slave.device.inputs[1].channel: value 8: subdevice 0 has channels 0..7"),
              std::string::npos)
        << e.what();
  }
  try {
    (void)setup::load_experiment(kExample, {"slave.device.file=/dev/comedi3"});
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("slave.device.file: '/dev/comedi3' does not exist (Comedi devices present: "
                                         "/dev/comedi0)"),
              std::string::npos)
        << e.what();
  }
}
