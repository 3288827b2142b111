#include "teleop/hw/daq/comedi_config.hpp"

#include "teleop/hw/daq/fake_board.hpp"

#include <gtest/gtest.h>

using namespace teleop;
using namespace teleop::hw::daq;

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
inputs:
  - {subdevice: 0, channel: 3, range: 1, reference: diff, signal: velocity, axis: 1, scale: 0.5, offset: -0.1}
  - {channel: 4}
outputs:
  - {channel: 2, signal: position_ref, scale: 2}
stream: {enabled: true, scan_period_s: 0.0002, reduce: latest, max_stale_reads: 5}
)");
  EXPECT_EQ(p.key, "slave.device");
  EXPECT_EQ(p.file, "/dev/comedi1");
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
