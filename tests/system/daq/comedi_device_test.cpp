// In the VM (tests/system/vm-run.sh): hw::ComediDevice and ComediBoard on comedi_test, /dev/comedi0.
// comedi_test: AI subdevice 0 and AO subdevice 1, 8 channels each, 16 bit, ranges ±10 V and ±5 V;
// a single read of AI channel n returns the code last written to AO channel n.
#include "teleop/hw/daq/comedi_device.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/daq/acquisition.hpp"
#include "teleop/hw/daq/comedi_board.hpp"
#include "teleop/hw/daq/fake_board.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

using namespace teleop;
using namespace teleop::hw;
using namespace teleop::hw::daq;

namespace {
ComediParams loopback(unsigned first_channel, unsigned n, unsigned range) {
  ComediParams p;
  p.dof = static_cast<int>(n);
  for (unsigned a = 0; a < n; ++a) {
    p.inputs.push_back(ChannelParams{0, first_channel + a, range, Reference::Ground, Signal::Position, a, 1.0, 0.0});
    p.outputs.push_back(ChannelParams{1, first_channel + a, range, Reference::Ground, Signal::Effort, a, 1.0, 0.0});
  }
  return p;
}

std::string error_of(const ComediParams& p, std::string* key = nullptr) {
  try {
    ComediDevice d(p);
  } catch (const core::ParamError& e) {
    if (key) *key = e.key();
    return e.what();
  }
  return "<no throw>";
}
}  // namespace

// The double the unit tests use describes the real driver.
TEST(ComediTestBoard, DescriptionMatchesTheFakeBoard) {
  ComediBoard b("/dev/comedi0");
  const BoardInfo& real = b.info();
  const BoardInfo fake = comedi_test_board();
  EXPECT_EQ(real.driver, "comedi_test");
  EXPECT_EQ(describe(real), describe(fake));
  ASSERT_EQ(real.subdevices.size(), fake.subdevices.size());
  for (std::size_t s = 0; s < real.subdevices.size(); ++s) {
    const SubdeviceInfo &r = real.subdevices[s], &f = fake.subdevices[s];
    EXPECT_EQ(r.type, f.type) << s;
    EXPECT_EQ(r.references, f.references) << s;
    EXPECT_EQ(r.streaming, f.streaming) << s;
    ASSERT_EQ(r.channels.size(), f.channels.size()) << s;
    for (std::size_t c = 0; c < r.channels.size(); ++c) {
      EXPECT_EQ(r.channels[c].maxdata, f.channels[c].maxdata);
      ASSERT_EQ(r.channels[c].ranges.size(), f.channels[c].ranges.size());
      for (std::size_t k = 0; k < r.channels[c].ranges.size(); ++k) {
        EXPECT_EQ(to_string(r.channels[c].ranges[k]), to_string(f.channels[c].ranges[k]));
      }
    }
  }
  EXPECT_EQ(b.calibration_file(), "");  // comedi_test has none: linear conversion
}

// Acceptance: values written to AO channel n and read back on AI channel n agree within one
// quantization step after conversion through the ranges — all 8 channels, both ranges, 41 values
// each across the range (3 channels per device: dof ≤ 3).
TEST(ComediDeviceLoopback, AllChannelsBothRangesWithinOneStep) {
  for (unsigned range = 0; range < 2; ++range) {
    const double full = range == 0 ? 10.0 : 5.0;
    double worst_steps = 0.0;
    for (unsigned first = 0; first < 8; first += 3) {
      const unsigned n = std::min(3u, 8u - first);
      ComediDevice dev(loopback(first, n, range));
      const double step = dev.input_converter(0).step();
      EXPECT_NEAR(step, 2.0 * full / 65535.0, 1e-12);
      for (int k = 0; k <= 40; ++k) {
        core::Command cmd;
        for (unsigned a = 0; a < n; ++a) {
          // Distinct per channel so that a crossed channel would show; inside the open range.
          cmd.effort(a) = -0.95 * full + 1.9 * full * ((k + 7 * a) % 41) / 40.0;
        }
        ASSERT_EQ(dev.write(cmd), Status::Ok) << dev.last_error();
        core::Measurement m;
        ASSERT_EQ(dev.read(m), Status::Ok) << dev.last_error();
        for (unsigned a = 0; a < n; ++a) {
          const double err = std::abs(m.position(a) - cmd.effort(a));
          worst_steps = std::max(worst_steps, err / step);
          EXPECT_LE(err, step) << "channel " << first + a << " range " << range << " wrote " << cmd.effort(a)
                               << " read " << m.position(a);
          // The loopback carries the code itself: the read is exactly the quantized write.
          EXPECT_DOUBLE_EQ(m.position(a), dev.output_converter(a).quantize(cmd.effort(a)));
        }
      }
    }
    std::printf("[ loopback ] range %u (±%g V): worst |read − written| = %.3f steps of %.1f µV\n", range, full,
                worst_steps, 2.0 * full / 65535.0 * 1e6);
  }
}

TEST(ComediDeviceLoopback, ScalesMapSignalsToVolts) {
  ComediParams p;
  p.dof = 1;
  // Amplifier 2 V per N·m on AO 4 (offset 0.5 V); sensor on AI 4 reading it back as 0.25 N·m per V.
  p.outputs = {ChannelParams{1, 4, 0, Reference::Ground, Signal::Effort, 0, 2.0, 0.5}};
  p.inputs = {ChannelParams{0, 4, 0, Reference::Ground, Signal::Force, 0, 0.25, 0.0}};
  ComediDevice dev(p);
  core::Command cmd;
  cmd.effort(0) = 1.5;  // 3.5 V
  ASSERT_EQ(dev.write(cmd), Status::Ok);
  core::Measurement m;
  ASSERT_EQ(dev.read(m), Status::Ok);
  EXPECT_NEAR(m.force(0), 0.25 * 3.5, 0.25 * dev.input_converter(0).step());
  cmd.effort(0) = 20.0;  // 40.5 V: clamped to +10 V, which reads back saturated
  ASSERT_EQ(dev.write(cmd), Status::Ok);
  EXPECT_EQ(dev.clamped_writes(), 1u);
  EXPECT_EQ(dev.read(m), Status::Fault);
  EXPECT_NE(dev.last_error().find("saturated"), std::string::npos) << dev.last_error();
}

// Bad input against the real board: each names the key, the value and what the board has.
TEST(ComediDeviceBadInput, MissingDeviceFile) {
  ComediParams p = loopback(0, 1, 0);
  p.file = "/dev/comedi5";
  std::string key;
  const std::string msg = error_of(p, &key);
  EXPECT_EQ(key, "device.file");
  EXPECT_NE(msg.find("'/dev/comedi5' does not exist (Comedi devices present: /dev/comedi0)"), std::string::npos) << msg;
}

TEST(ComediDeviceBadInput, ChannelRangeReferenceAndSubdeviceTheBoardDoesNotHave) {
  std::string key;
  ComediParams p = loopback(0, 2, 0);
  p.inputs[1].channel = 8;
  EXPECT_NE(error_of(p, &key).find("value 8: subdevice 0 has channels 0..7"), std::string::npos);
  EXPECT_EQ(key, "device.inputs[1].channel");
  p = loopback(0, 2, 0);
  p.outputs[0].range = 2;
  EXPECT_NE(error_of(p, &key).find("has ranges 0: [-10, 10] V, 1: [-5, 5] V"), std::string::npos);
  EXPECT_EQ(key, "device.outputs[0].range");
  p = loopback(0, 2, 0);
  p.inputs[0].reference = Reference::Diff;
  EXPECT_NE(error_of(p, &key).find("supports ground"), std::string::npos);
  EXPECT_EQ(key, "device.inputs[0].reference");
  p = loopback(0, 2, 0);
  p.inputs[0].subdevice = 1;
  EXPECT_NE(error_of(p, &key).find("is an analog output subdevice"), std::string::npos);
  EXPECT_EQ(key, "device.inputs[0].subdevice");
  p = loopback(0, 2, 0);
  p.outputs[0].subdevice = 2;
  EXPECT_NE(error_of(p, &key).find("the board has subdevices 0..1"), std::string::npos);
  EXPECT_EQ(key, "device.outputs[0].subdevice");
}

// A real driver error in the loop: a single read of a subdevice busy with a running acquisition
// (from another open of the same board) fails; the device reports CommError with the cause.
TEST(ComediDeviceRuntime, DriverErrorIsCommErrorNotAThrow) {
  ComediBoard streamer("/dev/comedi0");
  Acquisition busy(streamer, 0, {{0, 0, Reference::Ground}}, 1e-3);
  ComediParams p;
  p.dof = 1;
  p.inputs = {ChannelParams{0, 5, 0, Reference::Ground, Signal::Position, 0, 1.0, 0.0}};
  ComediDevice dev(p);
  core::Measurement m;
  m.position(0) = 42.0;
  EXPECT_EQ(dev.read(m), Status::CommError);
  EXPECT_EQ(m.position(0), 42.0);
  EXPECT_NE(dev.last_error().find("device.inputs[0]: comedi_data_read: "), std::string::npos) << dev.last_error();
  std::printf("[ runtime ] %s\n", dev.last_error().c_str());
}
