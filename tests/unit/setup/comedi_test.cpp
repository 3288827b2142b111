#include "teleop/setup/parse.hpp"

#include "teleop/hw/daq/fake_board.hpp"
#include "teleop/setup/experiment.hpp"

#include <filesystem>

#include <gtest/gtest.h>

using namespace teleop;
using namespace teleop::hw::daq;
using teleop::setup::parse_comedi_params;

namespace {
ComediParams parse(const std::string& yaml, int dof = 2) {
  core::ConfigNode n(core::load_yaml_string(yaml, "test"), "slave.device");
  return parse_comedi_params(n, dof, {"kind", "plant"});
}
std::string error_of(const std::string& yaml) {
  try {
    parse(yaml);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "<no throw>";
}
}  // namespace

TEST(ComediConfig, ParsesEveryKey) {
  const ComediParams p = parse(R"(
kind: comedi
plant: scara
file: /dev/comedi1
velocity_filter_hz: 5
inputs:
  - {subdevice: 0, channel: 3, range: 1, reference: diff, signal: velocity, axis: 1, scale: 0.5, offset: -0.1}
  - {channel: 4}
outputs:
  - {channel: 2, signal: position_ref, scale: 2}
stream: {enabled: true, scan_period_s: 0.0002, reduce: latest, max_stale_reads: 5}
)");
  EXPECT_EQ(p.key, "slave.device");
  EXPECT_EQ(p.file, "/dev/comedi1");
  EXPECT_DOUBLE_EQ(p.velocity_filter_hz, 5.0);
  EXPECT_EQ(p.dof, 2);
  ASSERT_EQ(p.inputs.size(), 2u);
  EXPECT_EQ(p.inputs[0].channel, 3u);
  EXPECT_EQ(p.inputs[0].range, 1u);
  EXPECT_EQ(p.inputs[0].reference, Reference::Diff);
  EXPECT_EQ(p.inputs[0].signal, Signal::Velocity);
  EXPECT_EQ(p.inputs[0].axis, 1u);
  EXPECT_DOUBLE_EQ(p.inputs[0].scale, 0.5);
  EXPECT_DOUBLE_EQ(p.inputs[0].offset, -0.1);
  EXPECT_EQ(p.inputs[1].subdevice, 0u);  // defaults: inputs on 0, outputs on 1 (comedi_test's layout)
  EXPECT_EQ(p.inputs[1].signal, Signal::Position);
  ASSERT_EQ(p.outputs.size(), 1u);
  EXPECT_EQ(p.outputs[0].subdevice, 1u);
  EXPECT_EQ(p.outputs[0].signal, Signal::PositionRef);
  EXPECT_TRUE(p.stream.enabled);
  EXPECT_DOUBLE_EQ(p.stream.scan_period_s, 2e-4);
  EXPECT_EQ(p.stream.reduce, StreamReduce::Latest);
  EXPECT_EQ(p.stream.max_stale_reads, 5);
}

TEST(ComediConfig, ErrorsNameTheKey) {
  EXPECT_NE(error_of("kind: comedi\ninputs: [{channel: 0, reference: floating}]")
                .find("slave.device.inputs[0].reference"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi\ninputs: [{channel: 0, signal: effort}]").find("slave.device.inputs[0].signal"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi\noutputs: [{channel: 0, axis: 2}]").find("slave.device.outputs[0].axis"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi\ninputs: [{channel: 0, chanel: 1}]").find("unknown key 'slave.device.inputs[0].chanel'"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi\ninputs: [{channel: 0}]\nfiel: x").find("unknown key 'slave.device.fiel'"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi\ninputs: {channel: 0}").find("slave.device.inputs: expected a list"),
            std::string::npos);
  EXPECT_NE(error_of("kind: comedi").find("slave.device.inputs: a comedi device needs at least one"), std::string::npos);
  EXPECT_NE(error_of("kind: comedi\ninputs: [{channel: 0}]\nstream: {scan_period_s: 0}")
                .find("slave.device.stream.scan_period_s"),
            std::string::npos);
}

// Parsed keys are the ones the board validation reports.
TEST(ComediConfig, BoardErrorsCarryTheConfigPath) {
  const ComediParams p = parse("kind: comedi\ninputs: [{channel: 0}, {channel: 9}]");
  try {
    validate(p, comedi_test_board());
    FAIL() << "no throw";
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "slave.device.inputs[1].channel");
  }
}

// The wiring: examples/scara_daq.yaml names a card this build host does not have, and the
// validation that `teleop run` does first says so with the key (exit 2 upstream). In the VM, with
// comedi_test, the same file loads: tests/system/daq/scara_daq_test.cpp.
TEST(ComediConfig, TheExampleIsValidatedAgainstTheBoard) {
  const std::string ex = std::string(TELEOP_SOURCE_DIR) + "/examples/scara_daq.yaml";
  if (std::filesystem::exists("/dev/comedi0")) GTEST_SKIP() << "a Comedi board is present";
  try {
    (void)teleop::setup::load_experiment(ex, {});
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("slave.device.file: '/dev/comedi0' does not exist"), std::string::npos)
        << e.what();
  }
  try {
    (void)teleop::setup::load_experiment(ex, {"slave.device.kind=can_bus"});
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("slave.device.kind"), std::string::npos) << e.what();
  }
  try {
    (void)teleop::setup::load_experiment(ex, {"slave.device.inputs=[{channel: 0, gain: 2}]"});
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'slave.device.inputs[0].gain'"), std::string::npos) << e.what();
  }
}
