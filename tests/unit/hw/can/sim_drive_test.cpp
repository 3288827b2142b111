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
