#include "teleop/hw/daq/comedi_device.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/daq/fake_board.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "param_key.hpp"

using namespace teleop;
using namespace teleop::hw;
using namespace teleop::hw::daq;

namespace {
// Two joints: potentiometers on AI 0/1 (0.5 rad per V), amplifiers on AO 0/1 (2 V per N·m).
ComediParams scara() {
  ComediParams p;
  p.inputs = {ChannelParams{0, 0, 0, Reference::Ground, Signal::Position, 0, 0.5, 0.0},
              ChannelParams{0, 1, 0, Reference::Ground, Signal::Position, 1, 0.5, 0.0}};
  p.outputs = {ChannelParams{1, 0, 0, Reference::Ground, Signal::Effort, 0, 2.0, 0.0},
               ChannelParams{1, 1, 0, Reference::Ground, Signal::Effort, 1, 2.0, 0.0}};
  return p;
}

std::string message_of(const ComediParams& p) {
  try {
    validate(p, comedi_test_board());
  } catch (const core::ParamError& e) {
    return e.what();
  }
  return "<no throw>";
}

std::string key_of_params(const ComediParams& p) {
  return key_of([&] { validate(p, comedi_test_board()); });
}

struct Rig {
  FakeBoard* board;
  std::unique_ptr<ComediDevice> dev;
};
Rig make(const ComediParams& p) {
  auto b = std::make_unique<FakeBoard>(comedi_test_board());
  FakeBoard* raw = b.get();
  return Rig{raw, std::make_unique<ComediDevice>(std::move(b), p)};
}
}  // namespace

TEST(ComediValidate, AcceptsTheScaraWiring) { EXPECT_EQ(key_of_params(scara()), "<no throw>"); }

TEST(ComediValidate, NamesTheKeyTheValueAndWhatTheBoardHas) {
  ComediParams p = scara();
  p.inputs[1].channel = 9;
  EXPECT_EQ(key_of_params(p), "device.inputs[1].channel");
  EXPECT_NE(message_of(p).find("value 9: subdevice 0 has channels 0..7"), std::string::npos) << message_of(p);

  p = scara();
  p.outputs[0].range = 2;
  EXPECT_EQ(key_of_params(p), "device.outputs[0].range");
  EXPECT_NE(message_of(p).find("has ranges 0: [-10, 10] V, 1: [-5, 5] V"), std::string::npos) << message_of(p);

  p = scara();
  p.inputs[0].subdevice = 7;
  EXPECT_EQ(key_of_params(p), "device.inputs[0].subdevice");
  EXPECT_NE(message_of(p).find("analog input subdevices: 0"), std::string::npos) << message_of(p);

  p = scara();
  p.inputs[0].reference = Reference::Diff;
  EXPECT_EQ(key_of_params(p), "device.inputs[0].reference");
  EXPECT_NE(message_of(p).find("value diff: subdevice 0 supports ground"), std::string::npos) << message_of(p);
}

TEST(ComediValidate, InputsNeedAnInputSubdeviceAndOutputsAnOutput) {
  ComediParams p = scara();
  p.inputs[0].subdevice = 1;
  EXPECT_EQ(key_of_params(p), "device.inputs[0].subdevice");
  EXPECT_NE(message_of(p).find("is an analog output subdevice"), std::string::npos) << message_of(p);
  p = scara();
  p.outputs[1].subdevice = 0;
  EXPECT_EQ(key_of_params(p), "device.outputs[1].subdevice");
}

TEST(ComediValidate, SignalsAxesAndScales) {
  ComediParams p = scara();
  p.inputs[0].signal = Signal::Effort;
  EXPECT_EQ(key_of_params(p), "device.inputs[0].signal");
  p = scara();
  p.outputs[0].signal = Signal::Force;
  EXPECT_EQ(key_of_params(p), "device.outputs[0].signal");
  p = scara();
  p.inputs[1].axis = 2;  // dof 2
  EXPECT_EQ(key_of_params(p), "device.inputs[1].axis");
  p = scara();
  p.outputs[1].scale = 0.0;
  EXPECT_EQ(key_of_params(p), "device.outputs[1].scale");
  p = scara();
  p.inputs[0].offset = NAN;
  EXPECT_EQ(key_of_params(p), "device.inputs[0].offset");
  p = scara();
  p.dof = 4;
  EXPECT_EQ(key_of_params(p), "device.dof");
  p.dof = 2;
  p.key = "slave.device";
  p.inputs[0].channel = 8;
  EXPECT_EQ(key_of_params(p), "slave.device.inputs[0].channel");
}

TEST(ComediValidate, OneChannelPerSignalAndOneOwnerPerChannel) {
  ComediParams p = scara();
  p.inputs[1].axis = 0;  // both inputs would be position[0]
  EXPECT_EQ(key_of_params(p), "device.inputs[1].signal");
  EXPECT_NE(message_of(p).find("already carried by device.inputs[0]"), std::string::npos);
  p = scara();
  p.outputs[1].channel = 0;
  EXPECT_EQ(key_of_params(p), "device.outputs[1].channel");
  p = scara();
  p.inputs.clear();
  p.outputs.clear();
  EXPECT_EQ(key_of_params(p), "device.inputs");
}

TEST(ComediValidate, StreamingScansOneCapableSubdevice) {
  ComediParams p = scara();
  p.stream.enabled = true;
  EXPECT_EQ(key_of_params(p), "<no throw>");
  p.stream.scan_period_s = 0.0;
  EXPECT_EQ(key_of_params(p), "device.stream.scan_period_s");
  BoardInfo b = comedi_test_board();
  b.subdevices[0].streaming = false;
  p = scara();
  p.stream.enabled = true;
  EXPECT_EQ(key_of([&] { validate(p, b); }), "device.stream.enabled");
  b = comedi_test_board();
  b.subdevices.push_back(b.subdevices[0]);  // a second AI subdevice
  p.inputs[1].subdevice = 2;
  EXPECT_EQ(key_of([&] { validate(p, b); }), "device.inputs[1].subdevice");
}

TEST(ComediDevice, ConstructorValidates) {
  ComediParams p = scara();
  p.outputs[0].channel = 12;
  EXPECT_EQ(key_of([&] { make(p); }), "device.outputs[0].channel");
  EXPECT_EQ(key_of([&] { ComediDevice(nullptr, scara()); }), "board");
}

// Output -> loopback -> input: an effort of 1.5 N·m is 3 V on AO 0, read back on AI 0 as 3 V,
// which the potentiometer scale makes 1.5 rad — within one quantization step.
TEST(ComediDevice, WritesThroughTheRangesAndReadsBack) {
  Rig r = make(scara());
  core::Command cmd;
  cmd.effort = core::Vec3(1.5, -4.0, 0.0);
  ASSERT_EQ(r.dev->write(cmd), Status::Ok);
  ASSERT_EQ(r.board->writes().size(), 2u);
  const Converter& ao0 = r.dev->output_converter(0);
  EXPECT_EQ(std::get<2>(r.board->writes()[0]), ao0.from_phys(3.0));
  core::Measurement m;
  ASSERT_EQ(r.dev->read(m), Status::Ok);
  const double step = r.dev->input_converter(0).step();
  EXPECT_NEAR(m.position(0), 0.5 * 3.0, 0.5 * step);
  EXPECT_NEAR(m.position(1), 0.5 * -8.0, 0.5 * step);
  EXPECT_EQ(m.position(2), 0.0);
  EXPECT_EQ(r.dev->clamped_writes(), 0u);
}

TEST(ComediDevice, ClampsOutputsBeyondTheRangeAndCountsThem) {
  Rig r = make(scara());
  core::Command cmd;
  cmd.effort = core::Vec3(6.0, 0.0, 0.0);  // 12 V on a ±10 V range
  ASSERT_EQ(r.dev->write(cmd), Status::Ok);
  EXPECT_EQ(std::get<2>(r.board->writes()[0]), 0xffffu);
  EXPECT_EQ(r.dev->clamped_writes(), 1u);
}

TEST(ComediDevice, NonFiniteCommandIsAFaultAndWritesNothing) {
  Rig r = make(scara());
  core::Command cmd;
  cmd.effort = core::Vec3(0.1, NAN, 0.0);
  EXPECT_EQ(r.dev->write(cmd), Status::Fault);
  EXPECT_TRUE(r.board->writes().empty());
  EXPECT_NE(r.dev->last_error().find("device.outputs[1]"), std::string::npos) << r.dev->last_error();
}

TEST(ComediDevice, DriverErrorsAreCommErrorsWithTheCause) {
  Rig r = make(scara());
  core::Measurement m;
  m.position = core::Vec3(7, 7, 7);
  r.board->fail_reads("comedi_data_read: Input/output error");
  EXPECT_EQ(r.dev->read(m), Status::CommError);
  EXPECT_EQ(r.dev->last_error(), "device.inputs[0]: comedi_data_read: Input/output error");
  EXPECT_EQ(m.position, core::Vec3(7, 7, 7));  // untouched
  r.board->fail_reads("");
  EXPECT_EQ(r.dev->read(m), Status::Ok);
  r.board->fail_writes("comedi_data_write: No such device");
  EXPECT_EQ(r.dev->write(core::Command{}), Status::CommError);
  EXPECT_NE(r.dev->last_error().find("device.outputs[0]: comedi_data_write"), std::string::npos);
}

TEST(ComediDevice, ASaturatedInputIsAFault) {
  Rig r = make(scara());
  r.board->set_raw(0, 1, 0xffff);
  core::Measurement m;
  EXPECT_EQ(r.dev->read(m), Status::Fault);
  EXPECT_NE(r.dev->last_error().find("device.inputs[1]: reading at the end of its range [-10, 10] V"),
            std::string::npos)
      << r.dev->last_error();
  EXPECT_EQ(r.dev->saturated_reads(), 1u);
}

TEST(ComediDevice, InputSignalsGoToTheirFields) {
  ComediParams p;
  p.dof = 3;
  p.inputs = {ChannelParams{0, 0, 1, Reference::Ground, Signal::Velocity, 2, 10.0, 0.0},
              ChannelParams{0, 1, 0, Reference::Ground, Signal::Force, 0, -1.0, 0.25},
              ChannelParams{0, 2, 0, Reference::Ground, Signal::ForceAux, 1, 1.0, 0.0}};
  Rig r = make(p);
  const Converter& c0 = r.dev->input_converter(0);  // ±5 V range
  const Converter& c1 = r.dev->input_converter(1);
  r.board->set_raw(0, 0, c0.from_phys(2.0));
  r.board->set_raw(0, 1, c1.from_phys(1.0));
  core::Measurement m;
  ASSERT_EQ(r.dev->read(m), Status::Ok);
  EXPECT_NEAR(m.velocity(2), 20.0, 10.0 * c0.step());
  EXPECT_NEAR(m.force(0), -0.75, c1.step());
  EXPECT_NEAR(m.force_aux(1), 0.0, r.dev->input_converter(2).step());
  EXPECT_GE(m.t_s, 0.0);
}

TEST(ComediDevice, DestructorLeavesOutputsAtAZeroCommand) {
  ComediParams p = scara();
  p.outputs[0].offset = 1.0;  // a zero signal is 1 V on this channel
  auto b = std::make_unique<FakeBoard>(comedi_test_board());
  const auto log = b->shared_writes();
  auto dev = std::make_unique<ComediDevice>(std::move(b), p);
  core::Command cmd;
  cmd.effort = core::Vec3(2.0, 2.0, 0.0);
  ASSERT_EQ(dev->write(cmd), Status::Ok);
  const Converter c = dev->output_converter(0);
  dev.reset();
  ASSERT_EQ(log->size(), 4u);
  EXPECT_EQ((*log)[2], std::make_tuple(1u, 0u, c.from_phys(1.0)));
  EXPECT_EQ((*log)[3], std::make_tuple(1u, 1u, c.from_phys(0.0)));
}

// Streaming: the mean of the scans since the previous read, or the latest.
TEST(ComediDevice, StreamReducesScansToOneValuePerInput) {
  ComediParams p = scara();
  p.stream.enabled = true;
  p.stream.scan_period_s = 1e-4;
  Rig r = make(p);
  EXPECT_TRUE(r.board->streaming());
  EXPECT_DOUBLE_EQ(r.dev->stream_scan_period_s(), 1e-4);
  const Converter& c = r.dev->input_converter(0);
  // Channel 0 ramps by 10 codes per scan from code 30000; channel 1 stays at 40000.
  r.board->set_stream([](std::uint64_t scan, std::size_t pos, const ScanChannel&) {
    return pos == 0 ? static_cast<std::uint32_t>(30000 + 10 * scan) : 40000u;
  }, 2 * 4 + 1);  // four whole scans and half of the fifth per read
  core::Measurement m;
  ASSERT_EQ(r.dev->read(m), Status::Ok);
  EXPECT_NEAR(m.position(0), 0.5 * c.to_phys(30015), 1e-9);  // mean of codes 30000..30030
  EXPECT_NEAR(m.position(1), 0.5 * c.to_phys(40000), 1e-9);
  EXPECT_EQ(r.dev->stream_scans(), 4u);
  ASSERT_EQ(r.dev->read(m), Status::Ok);  // the split scan 4 completes: scans 4..8 (9 samples + 1)
  EXPECT_EQ(r.dev->stream_scans(), 9u);
  EXPECT_NEAR(m.position(0), 0.5 * c.to_phys(30060), 1e-9);  // mean of 30040..30080
}

TEST(ComediDevice, StreamLatestAndStaleness) {
  ComediParams p = scara();
  p.stream.enabled = true;
  p.stream.reduce = StreamReduce::Latest;
  p.stream.max_stale_reads = 2;
  Rig r = make(p);
  core::Measurement m;
  EXPECT_EQ(r.dev->read(m), Status::NotReady);  // nothing acquired yet
  r.board->set_stream([](std::uint64_t scan, std::size_t, const ScanChannel&) {
    return static_cast<std::uint32_t>(20000 + scan);
  }, 6);
  ASSERT_EQ(r.dev->read(m), Status::Ok);
  const Converter& c = r.dev->input_converter(0);
  EXPECT_NEAR(m.position(0), 0.5 * c.to_phys(20002), 1e-9);
  r.board->set_stream(nullptr, 0);  // the acquisition stalls
  EXPECT_EQ(r.dev->read(m), Status::Ok);
  EXPECT_EQ(r.dev->read(m), Status::Ok);
  EXPECT_NEAR(m.position(0), 0.5 * c.to_phys(20002), 1e-9);  // held
  EXPECT_EQ(r.dev->read(m), Status::Timeout);
  EXPECT_NE(r.dev->last_error().find("device.stream: no new scan for 3 reads"), std::string::npos);
  r.board->fail_stream("acquisition buffer overflow (read too slowly; EPIPE)");
  EXPECT_EQ(r.dev->read(m), Status::CommError);
  EXPECT_EQ(r.dev->last_error(), "device.stream: acquisition buffer overflow (read too slowly; EPIPE)");
}

TEST(ComediDevice, StreamSaturationIsAFault) {
  ComediParams p = scara();
  p.stream.enabled = true;
  Rig r = make(p);
  r.board->set_stream([](std::uint64_t, std::size_t pos, const ScanChannel&) { return pos == 1 ? 0u : 30000u; }, 4);
  core::Measurement m;
  EXPECT_EQ(r.dev->read(m), Status::Fault);
  EXPECT_NE(r.dev->last_error().find("device.inputs[1]"), std::string::npos) << r.dev->last_error();
}

// Position-only axes get the SCARA model's velocity estimate: a backward difference over the time
// between reads, low-passed at velocity_filter_hz. Hand calculation, 10 Hz, reads 1 ms apart:
// alpha = 1 − exp(−2π·10·0.001) = 0.06089; a ramp of 2 rad/s gives v1 = 0.06089·2 = 0.12178 rad/s,
// v2 = v1 + alpha(2 − v1) = 0.23571 rad/s; a measured velocity channel is left as it is.
TEST(ComediDevice, EstimatesVelocityOfPositionOnlyAxes) {
  ComediParams p = scara();
  p.inputs.push_back(ChannelParams{0, 2, 0, Reference::Ground, Signal::Velocity, 1, 1.0, 0.0});
  double now = 0.0;
  auto b = std::make_unique<FakeBoard>(comedi_test_board());
  FakeBoard* board = b.get();
  ComediDevice dev(std::move(b), p, [&now] { return now; });
  const Converter& c = dev.input_converter(0);
  // Position = 0.5 rad/V · V; choose codes so that x0 follows 2 rad/s as closely as codes allow.
  core::Measurement m;
  std::vector<double> x;
  for (int k = 0; k < 3; ++k) {
    now = 0.001 * k;
    board->set_raw(0, 0, c.from_phys((0.002 * k) / 0.5));
    board->set_raw(0, 2, c.from_phys(1.5));
    ASSERT_EQ(dev.read(m), Status::Ok);
    x.push_back(m.position(0));
    if (k == 0) {
      EXPECT_EQ(m.velocity(0), 0.0);
    }
  }
  const double alpha = 1.0 - std::exp(-2.0 * M_PI * 10.0 * 0.001);
  EXPECT_NEAR(alpha, 0.06089, 1e-5);
  const double v1 = alpha * (x[1] - x[0]) / 0.001;
  const double v2 = v1 + alpha * ((x[2] - x[1]) / 0.001 - v1);
  EXPECT_NEAR(m.velocity(0), v2, 1e-9);
  EXPECT_NEAR(v2, 0.2357, 0.01);  // the ramp through 16-bit codes: within quantization of 2 rad/s
  EXPECT_NEAR(m.velocity(1), 1.5, c.step());  // measured, not estimated
  // A second read at the same instant keeps the estimate.
  ASSERT_EQ(dev.read(m), Status::Ok);
  EXPECT_NEAR(m.velocity(0), v2, 1e-9);
  EXPECT_DOUBLE_EQ(m.t_s, 0.002);
}

TEST(ComediDevice, VelocityEstimateCanBeOff) {
  ComediParams p = scara();
  p.velocity_filter_hz = 0.0;
  double now = 0.0;
  auto b = std::make_unique<FakeBoard>(comedi_test_board());
  FakeBoard* board = b.get();
  ComediDevice dev(std::move(b), p, [&now] { return now; });
  core::Measurement m;
  ASSERT_EQ(dev.read(m), Status::Ok);
  now = 0.001;
  board->set_raw(0, 0, 40000);
  ASSERT_EQ(dev.read(m), Status::Ok);
  EXPECT_EQ(m.velocity(0), 0.0);
  p.velocity_filter_hz = -1.0;
  EXPECT_EQ(key_of([&] { validate(p, comedi_test_board()); }), "device.velocity_filter_hz");
}
