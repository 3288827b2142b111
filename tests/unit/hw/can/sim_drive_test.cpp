#include "teleop/hw/can/sim_drive.hpp"

#include "param_key.hpp"

#include <gtest/gtest.h>

using namespace teleop;
using namespace teleop::hw::can;

namespace {
struct Drive {
  SimDrive d;
  std::vector<Frame> out;
  explicit Drive(SimDriveParams p = {}) : d(p) { d.power_on(0, out); }
  Sdo sdo(const Frame& req) {
    out.clear();
    d.on_frame(req, 0, out);
    Sdo s;
    EXPECT_EQ(out.size(), 1u);
    if (!out.empty()) {
      EXPECT_EQ(decode_sdo_response(out.back(), s), FrameError::Ok);
    }
    return s;
  }
};
}  // namespace

TEST(SimDrive, BootsIntoPreOperationalWithABootUpMessage) {
  Drive x;
  ASSERT_EQ(x.out.size(), 1u);
  EXPECT_EQ(to_candump(x.out[0]), "701#00");
  EXPECT_EQ(x.d.nmt_state(), NmtState::PreOperational);
  EXPECT_EQ(x.d.state(), cia402::State::SwitchOnDisabled);
  EXPECT_EQ(key_of([] { SimDriveParams p; p.node = 128; SimDrive d(p); }), "node");
}

TEST(SimDrive, SdoServerAnswersAndAbortsLikeCia301) {
  Drive x;
  Sdo s = x.sdo(encode_sdo_upload(1, 0x1000, 0));
  EXPECT_EQ(s.kind, SdoKind::UploadResponse);
  EXPECT_EQ(s.value, 0x00020192u);
  EXPECT_EQ(x.sdo(encode_sdo_upload(1, 0x2000, 0)).value, sdo_abort::kNoObject);
  EXPECT_EQ(x.sdo(encode_sdo_upload(1, 0x1018, 9)).value, sdo_abort::kNoSubindex);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1000, 0, 1, 4)).value, sdo_abort::kReadOnly);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x6060, 0, 3, 1)).value, sdo_abort::kValueRange);  // mode 3 unsupported
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x6060, 0, 8, 2)).value, sdo_abort::kLengthMismatch);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x6060, 0, 10, 1)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.d.od(0x6061, 0), 10u);
  // mapping rules: the PDO must be disabled and the count 0 before entries change
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 1, 0x60410010, 4)).value, sdo_abort::kUnsupportedAccess);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1800, 1, 0x80000181u, 4)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 1, 0x60410010, 4)).value, sdo_abort::kUnsupportedAccess);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 0, 0, 1)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 1, 0x10000020, 4)).value, sdo_abort::kNotMappable);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 1, 0x60640020, 4)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 2, 0x60640020, 4)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 3, 0x60410010, 4)).kind, SdoKind::DownloadResponse);
  EXPECT_EQ(x.sdo(encode_sdo_download(1, 0x1A00, 0, 3, 1)).value, sdo_abort::kPdoTooLong);  // 80 bits
  // segmented transfer request -> abort "command specifier"
  EXPECT_EQ(x.sdo(make_frame(0x601, {0x21, 0x00, 0x10, 0x00, 9, 0, 0, 0})).value, sdo_abort::kBadCommand);
}

TEST(SimDrive, NmtGatesSdoAndPdos) {
  Drive x;
  x.out.clear();
  x.d.on_frame(encode_nmt(NmtCommand::Stop, 1), 0, x.out);
  EXPECT_EQ(x.d.nmt_state(), NmtState::Stopped);
  x.d.on_frame(encode_sdo_upload(1, 0x1000, 0), 0, x.out);
  EXPECT_TRUE(x.out.empty());  // no SDO in stopped
  x.d.on_frame(encode_nmt(NmtCommand::Start, 0), 0, x.out);  // node 0 = all
  EXPECT_EQ(x.d.nmt_state(), NmtState::Operational);
  x.d.on_frame(encode_nmt(NmtCommand::Stop, 2), 0, x.out);    // another node's command
  EXPECT_EQ(x.d.nmt_state(), NmtState::Operational);
  x.out.clear();
  x.d.on_frame(encode_nmt(NmtCommand::ResetCommunication, 1), 0, x.out);
  ASSERT_EQ(x.out.size(), 1u);
  EXPECT_EQ(to_candump(x.out[0]), "701#00");
  EXPECT_EQ(x.d.nmt_state(), NmtState::PreOperational);
}

TEST(SimDrive, HeartbeatProducerFollows0x1017) {
  Drive x;
  x.sdo(encode_sdo_download(1, 0x1017, 0, 10, 2));
  x.out.clear();
  for (std::int64_t t = 0; t <= 100'000'000; t += 1'000'000) x.d.poll(t, x.out);
  EXPECT_EQ(x.out.size(), 11u);  // t = 0, 10, ..., 100 ms
  EXPECT_EQ(to_candump(x.out[0]), "701#7F");
}

TEST(SimDrive, SyncAppliesTheLatchedRpdoAndAnswersWithTpdos) {
  Drive x;
  x.d.on_frame(encode_nmt(NmtCommand::Start, 1), 0, x.out);
  x.sdo(encode_sdo_download(1, 0x1800, 2, 1, 1));  // TPDO1 on every SYNC (default map: sw + position)
  x.sdo(encode_sdo_download(1, 0x1400, 2, 1, 1));  // RPDO1 applied on SYNC (default: on reception)
  x.out.clear();
  Rpdo1 r;
  r.controlword = cia402::cw::kShutdown;
  x.d.on_frame(encode_rpdo1(1, DriveMode::Csp, r), 0, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::SwitchOnDisabled);  // latched, not applied yet
  x.d.on_frame(encode_sync(), 0, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::ReadyToSwitchOn);
  ASSERT_EQ(x.out.size(), 1u);
  EXPECT_EQ(x.out[0].id, 0x181u);
  EXPECT_EQ(x.out[0].len, 6);  // default mapping: statusword + position
  EXPECT_EQ(cia402::decode_statusword(get_u16(x.out[0], 0)), cia402::State::ReadyToSwitchOn);
  // a too-short RPDO is not processed (counted)
  x.d.on_frame(make_frame(0x201, {0x07}), 0, x.out);
  x.d.on_frame(encode_sync(), 0, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::ReadyToSwitchOn);
  EXPECT_EQ(x.d.counters().rpdo_length_errors, 1u);
}

TEST(SimDrive, InjectedFaultSendsEmcyAndResetClearsIt) {
  SimDriveParams p;
  p.faults.emcy_at_s = 0.5;
  p.faults.emcy_code = 0x3210;
  Drive x(p);
  x.out.clear();
  x.d.poll(400'000'000, x.out);
  EXPECT_TRUE(x.out.empty());
  x.d.poll(500'000'000, x.out);
  ASSERT_EQ(x.out.size(), 1u);
  Emcy e;
  ASSERT_EQ(decode_emcy(x.out[0], e), FrameError::Ok);
  EXPECT_EQ(e.code, 0x3210);
  EXPECT_EQ(e.error_register, 0x05);  // generic + voltage
  EXPECT_EQ(x.d.state(), cia402::State::Fault);
  x.d.poll(600'000'000, x.out);
  EXPECT_EQ(x.out.size(), 1u);  // once only
  x.d.on_frame(encode_sdo_download(1, 0x6040, 0, cia402::cw::kFaultReset, 2), 0, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::SwitchOnDisabled);
  EXPECT_EQ(x.d.od(0x603F, 0), 0u);
}

namespace {
// Operational drive with RPDO1's deadline at `timer_ms`, enabled through RPDOs at t = 0..3 ms.
Drive enabled_drive_with_deadline(std::uint32_t timer_ms) {
  Drive x;
  x.sdo(encode_sdo_download(1, 0x1400, 5, timer_ms, 2));
  x.d.on_frame(encode_nmt(NmtCommand::Start, 1), 0, x.out);
  std::int64_t t = 0;
  for (std::uint16_t cw : {cia402::cw::kShutdown, cia402::cw::kSwitchOn, cia402::cw::kEnableOperation}) {
    Rpdo1 r;
    r.controlword = cw;
    x.d.on_frame(encode_rpdo1(1, DriveMode::Csp, r), t, x.out);  // default type 255: on reception
    x.d.poll(t, x.out);
    t += 1'000'000;
  }
  EXPECT_EQ(x.d.state(), cia402::State::OperationEnabled);
  x.out.clear();
  return x;
}
std::vector<Emcy> emcys(const std::vector<Frame>& frames) {
  std::vector<Emcy> v;
  for (const Frame& f : frames) {
    Emcy e;
    if (classify(f.id).function == Function::Emcy && decode_emcy(f, e) == FrameError::Ok) v.push_back(e);
  }
  return v;
}
}  // namespace

TEST(SimDrive, RpdoDeadlineFaultsWithEmcy8250) {
  Drive x = enabled_drive_with_deadline(50);  // last RPDO at t = 2 ms
  for (std::int64_t t = 3'000'000; t <= 52'000'000; t += 1'000'000) x.d.poll(t, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::OperationEnabled);  // 50 ms after the last RPDO: still in time
  EXPECT_TRUE(emcys(x.out).empty());
  x.d.poll(53'000'000, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::Fault);
  const auto e = emcys(x.out);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].code, kEmcyRpdoTimeout);
  EXPECT_EQ(e[0].error_register, 0x11);  // generic + communication
  EXPECT_EQ(x.d.od(0x603F, 0), 0x8250u);
  EXPECT_EQ(describe(e[0]).find("RPDO timeout") != std::string::npos, true) << describe(e[0]);
  for (std::int64_t t = 54'000'000; t <= 300'000'000; t += 1'000'000) x.d.poll(t, x.out);
  EXPECT_EQ(emcys(x.out).size(), 1u);  // once, re-armed only by the next RPDO
  // fault reset (rising edge of bit 7) then the usual sequence: running again
  Rpdo1 r;
  r.controlword = cia402::cw::kFaultReset;
  x.d.on_frame(encode_rpdo1(1, DriveMode::Csp, r), 301'000'000, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::SwitchOnDisabled);
  EXPECT_EQ(x.d.od(0x603F, 0), 0u);
}

TEST(SimDrive, RpdoDeadlineNeedsTheTimerAndAFirstRpdoAndIgnoresOwnStalls) {
  Drive off = enabled_drive_with_deadline(0);  // timer 0: no monitoring
  off.d.poll(5'000'000'000, off.out);
  EXPECT_EQ(off.d.state(), cia402::State::OperationEnabled);
  Drive x;  // timer set, operational, but no RPDO yet: not armed
  x.sdo(encode_sdo_download(1, 0x1400, 5, 20, 2));
  x.d.on_frame(encode_nmt(NmtCommand::Start, 1), 0, x.out);
  for (std::int64_t t = 0; t <= 200'000'000; t += 1'000'000) x.d.poll(t, x.out);
  EXPECT_EQ(x.d.state(), cia402::State::SwitchOnDisabled);
  EXPECT_EQ(x.d.counters().rpdo_timeouts, 0u);
  // the simulating process itself stalled 300 ms (poll gap > half the timer): not the master's fault
  Drive y = enabled_drive_with_deadline(20);
  y.d.poll(300'000'000, y.out);
  EXPECT_EQ(y.d.state(), cia402::State::OperationEnabled);
  EXPECT_EQ(y.d.counters().own_stalls, 1u);
  y.d.poll(309'000'000, y.out);  // ... but silence after it counts (9 ms stepped polls)
  for (std::int64_t t = 310'000'000; t <= 330'000'000; t += 1'000'000) y.d.poll(t, y.out);
  EXPECT_EQ(y.d.state(), cia402::State::Fault);
}

TEST(SimDrive, RestartedDriveKeepsItsFaultAndTheDeadlineItMissed) {
  Drive a = enabled_drive_with_deadline(50);
  const SimDriveSnapshot was = a.d.snapshot();
  EXPECT_EQ(was.state, cia402::State::OperationEnabled);
  EXPECT_TRUE(was.monitor_armed);
  EXPECT_EQ(was.rpdo_timeout_ms, 50);
  {  // away 1.5 s > 50 ms: boots, then reports the RPDO timeout and sits in Fault
    SimDrive d{SimDriveParams{}};
    std::vector<Frame> out;
    d.power_on(0, was, 1'500'000'000, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(to_candump(out[0]), "701#00");  // boot-up first
    const auto e = emcys(out);
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].code, kEmcyRpdoTimeout);
    EXPECT_EQ(d.state(), cia402::State::Fault);
    EXPECT_EQ(d.nmt_state(), NmtState::PreOperational);
  }
  {  // back within the deadline (a quick restart): no fault
    SimDrive d{SimDriveParams{}};
    std::vector<Frame> out;
    d.power_on(0, was, 30'000'000, out);
    EXPECT_EQ(out.size(), 1u);
    EXPECT_EQ(d.state(), cia402::State::SwitchOnDisabled);
  }
  {  // a latched EMCY fault stays latched across the restart, with its code
    SimDriveSnapshot f = was;
    f.state = cia402::State::Fault;
    f.error_code = 0x2310;
    SimDrive d{SimDriveParams{}};
    std::vector<Frame> out;
    d.power_on(0, f, 10'000'000, out);
    const auto e = emcys(out);
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].code, 0x2310);
    EXPECT_EQ(d.state(), cia402::State::Fault);
  }
}

TEST(SimDriveBus, RestartKeepsTheArmWhereItWas) {
  SimDriveParams p;
  SimDriveBus bus({p});
  std::vector<Frame> out;
  bus.power_on(0, out);
  SimBusSnapshot s = bus.snapshot();
  s.position_rad = {0.25, -0.5};
  SimDriveBus again({p});
  again.power_on(2'000'000'000, s, out);
  EXPECT_NEAR(again.plant().true_position()(0), 0.25, 1e-12);
  EXPECT_NEAR(again.plant().true_position()(1), -0.5, 1e-12);
  EXPECT_EQ(again.snapshot().position_rad[0], 0.25);
}

TEST(SimDrive, SilentNodeIgnoresEverything) {
  SimDriveParams p;
  p.faults.silent_at_s = 0.1;
  Drive x(p);
  x.d.poll(100'000'000, x.out);
  x.out.clear();
  x.d.on_frame(encode_sdo_upload(1, 0x1000, 0), 100'000'000, x.out);
  EXPECT_TRUE(x.out.empty());
  EXPECT_TRUE(x.d.silent());
}

TEST(SimDriveBus, RefusesDuplicateNodesAndJoints) {
  SimDriveParams a, b;
  b.joint = 1;
  EXPECT_EQ(key_of([&] { SimDriveBus bus({a, b}); }), "drives[1].node");
  b.node = 2;
  b.joint = 0;
  EXPECT_EQ(key_of([&] { SimDriveBus bus({a, b}); }), "drives[1].joint");
  b.joint = 2;
  EXPECT_EQ(key_of([&] { SimDriveBus bus({a, b}); }), "drives[1].joint");
}
