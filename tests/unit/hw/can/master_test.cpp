#include "teleop/hw/can/master.hpp"

#include "param_key.hpp"

#include <gtest/gtest.h>

using namespace teleop::hw::can;

TEST(DriveClient, SetupSequenceWritesModeHeartbeatAndMapping) {
  const auto s = setup_sequence(4, DriveMode::Cst, 25);
  ASSERT_GT(s.size(), 20u);
  EXPECT_TRUE(s.front().upload);
  EXPECT_EQ(s.front().index, 0x1000);
  auto find = [&](std::uint16_t i, std::uint8_t sub, std::uint32_t v) {
    for (const auto& st : s)
      if (!st.upload && st.index == i && st.sub == sub && st.value == v) return true;
    return false;
  };
  EXPECT_TRUE(find(0x1017, 0, 25));
  EXPECT_TRUE(find(0x6060, 0, 10));
  EXPECT_TRUE(find(0x1400, 1, 0x80000204u));  // disabled while remapped ...
  EXPECT_TRUE(find(0x1400, 1, 0x204u));       // ... then enabled
  EXPECT_TRUE(find(0x1600, 2, 0x60710010u));  // target torque
  EXPECT_TRUE(find(0x1A00, 0, 3));
  EXPECT_TRUE(find(0x1801, 1, 0x284u));
  EXPECT_TRUE(find(0x1800, 2, 1));  // on every SYNC
  // without a timeout no RPDO event timer; with one, written (optional: a drive may lack it)
  for (const auto& st : s) EXPECT_FALSE(st.index == 0x1400 && st.sub == 5);
  const auto t = setup_sequence(4, DriveMode::Cst, 25, 60);
  int timers = 0;
  for (const auto& st : t) {
    if (st.index == 0x1400 && st.sub == 5) {
      ++timers;
      EXPECT_EQ(st.value, 60u);
      EXPECT_EQ(st.size, 2);
      EXPECT_TRUE(st.optional);
    }
  }
  EXPECT_EQ(timers, 1);
  EXPECT_EQ(t.size(), s.size() + 1);
}

TEST(DriveClient, ValidatesParameters) {
  DriveClientParams p;
  p.node = 0;
  EXPECT_EQ(key_of([&] { DriveClient c(p); }), "node");
  p.node = 1;
  p.sdo_timeout_ms = 0;
  EXPECT_EQ(key_of([&] { DriveClient c(p); }), "sdo_timeout_ms");
}

TEST(DriveClient, ResetsWaitsForBootUpAndStartsSdoSetup) {
  DriveClientParams p;
  p.node = 3;
  DriveClient c(p);
  std::vector<Frame> out;
  c.service(0, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(to_candump(out[0]), "000#8203");  // NMT reset communication node 3
  EXPECT_EQ(c.phase(), Phase::WaitBoot);
  out.clear();
  EXPECT_EQ(c.on_frame(encode_heartbeat(3, NmtState::BootUp), Function::Heartbeat, 1'000'000), FrameError::Ok);
  EXPECT_EQ(c.phase(), Phase::Configure);
  c.service(1'000'000, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(to_candump(out[0]), "603#4000100000000000");  // upload device type
  // An answer to another object is not taken as the answer.
  EXPECT_EQ(c.on_frame(encode_sdo_download_response(3, 0x6060, 0), Function::SdoTx, 2'000'000), FrameError::BadValue);
  EXPECT_EQ(c.on_frame(encode_sdo_upload_response(3, 0x1000, 0, 0x00020192, 4), Function::SdoTx, 2'000'000), FrameError::Ok);
  out.clear();
  c.service(2'000'000, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(to_candump(out[0]), "603#2B17100032000000");  // heartbeat 50 ms
}

TEST(DriveClient, AnOptionalStepTheDriveAbortsIsSkipped) {
  DriveClientParams p;
  p.node = 2;
  p.heartbeat_timeout_ms = 100;
  p.boot_wait_ms = 0;
  DriveClient c(p);
  std::vector<Frame> out;
  std::int64_t t = 0;
  for (int i = 0; i < 200 && c.phase() != Phase::Starting && c.phase() != Phase::Failed; ++i, t += 1'000'000) {
    out.clear();
    c.service(t, out);
    for (const Frame& f : out) {  // a drive without RPDO event timer: aborts 0x1400:05, accepts the rest
      Sdo s;
      if (decode_sdo_request(f, s) != FrameError::Ok) continue;
      Frame answer = s.index == 0x1400 && s.sub == 5 ? encode_sdo_abort(2, s.index, s.sub, sdo_abort::kNoSubindex)
                     : s.kind == SdoKind::UploadRequest
                         ? encode_sdo_upload_response(2, s.index, s.sub, s.index == 0x1000 ? 0x00020192u : 8u, 4)
                         : encode_sdo_download_response(2, s.index, s.sub);
      c.on_frame(answer, Function::SdoTx, t);
    }
  }
  EXPECT_EQ(c.phase(), Phase::Starting) << c.fault_cause();
  EXPECT_FALSE(c.faulted());
  EXPECT_EQ(c.counters().sdo_skipped, 1u);
  EXPECT_EQ(c.counters().sdo_aborts, 0u);
}

TEST(DriveClient, SdoTimeoutRetriesThenFails) {
  DriveClientParams p;
  p.sdo_timeout_ms = 10;
  p.sdo_retries = 3;
  p.boot_wait_ms = 5;
  DriveClient c(p);
  std::vector<Frame> out;
  for (std::int64_t t = 0; t < 100'000'000 && c.phase() != Phase::Failed; t += 1'000'000) c.service(t, out);
  EXPECT_EQ(c.phase(), Phase::Failed);
  EXPECT_TRUE(c.faulted());
  EXPECT_EQ(c.counters().sdo_timeouts, 3u);
  EXPECT_EQ(c.fault_cause(), "no SDO answer from node 1 (0x1000:00, 3 tries of 10 ms)");
  int uploads = 0;
  for (const auto& f : out) uploads += to_candump(f) == "601#4000100000000000";
  EXPECT_EQ(uploads, 3);
  auto ev = c.take_fault_event();
  ASSERT_TRUE(ev.has_value());
  EXPECT_FALSE(c.take_fault_event().has_value());  // reported once
}

TEST(DriveClient, FaultResetEdgesAreRateLimited) {
  DriveClientParams p;
  p.fault_reset_interval_ms = 100;
  DriveClient c(p);
  // Force the drive state to Fault through a TPDO (phase Reset: state is still tracked).
  ASSERT_EQ(c.on_frame(encode_tpdo1(1, Tpdo1{0x0008, 0, 0}), Function::Tpdo1, 0), FrameError::Ok);
  int edges = 0;
  std::uint16_t prev = 0;
  for (std::int64_t t = 200'000'000; t < 700'000'000; t += 1'000'000) {
    const std::uint16_t cw = c.next_controlword(t);
    if ((cw & 0x80) && !(prev & 0x80)) ++edges;
    prev = cw;
  }
  EXPECT_EQ(edges, 5);  // 500 ms / 100 ms
}
