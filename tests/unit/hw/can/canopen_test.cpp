#include "teleop/hw/can/canopen.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace teleop::hw::can;

TEST(Canopen, ClassifiesThePredefinedConnectionSet) {
  EXPECT_EQ(classify(0x000).function, Function::Nmt);
  EXPECT_EQ(classify(0x080).function, Function::Sync);
  EXPECT_EQ(classify(0x081).function, Function::Emcy);
  EXPECT_EQ(classify(0x081).node, 1);
  EXPECT_EQ(classify(0x1FF).function, Function::Tpdo1);
  EXPECT_EQ(classify(0x1FF).node, 127);
  EXPECT_EQ(classify(0x202).function, Function::Rpdo1);
  EXPECT_EQ(classify(0x283).function, Function::Tpdo2);
  EXPECT_EQ(classify(0x585).function, Function::SdoTx);
  EXPECT_EQ(classify(0x605).function, Function::SdoRx);
  EXPECT_EQ(classify(0x77F).function, Function::Heartbeat);
  EXPECT_EQ(classify(0x700).function, Function::Unknown);  // node 0 is not a node
  EXPECT_EQ(classify(0x800).function, Function::Unknown);
}

TEST(Canopen, NmtEncodesAndRejectsBadFrames) {
  const Frame f = encode_nmt(NmtCommand::ResetCommunication, 5);
  EXPECT_EQ(to_candump(f), "000#8205");
  NmtFrame n;
  ASSERT_EQ(decode_nmt(f, n), FrameError::Ok);
  EXPECT_EQ(n.command, NmtCommand::ResetCommunication);
  EXPECT_EQ(n.node, 5);
  EXPECT_EQ(decode_nmt(make_frame(0x000, {0x01}), n), FrameError::BadLength);  // truncated
  EXPECT_EQ(decode_nmt(make_frame(0x000, {0x03, 0x01}), n), FrameError::BadValue);
  EXPECT_EQ(decode_nmt(make_frame(0x000, {0x01, 0x80}), n), FrameError::BadValue);  // node 128
  EXPECT_EQ(decode_nmt(make_frame(0x001, {0x01, 0x01}), n), FrameError::WrongId);
  Frame rtr = f;
  rtr.rtr = true;
  EXPECT_EQ(decode_nmt(rtr, n), FrameError::NotCanopen);
}

TEST(Canopen, HeartbeatAndBootUp) {
  EXPECT_EQ(to_candump(encode_heartbeat(2, NmtState::Operational)), "702#05");
  EXPECT_EQ(to_candump(encode_heartbeat(2, NmtState::BootUp)), "702#00");
  Heartbeat h;
  ASSERT_EQ(decode_heartbeat(make_frame(0x77F, {0x7F}), h), FrameError::Ok);
  EXPECT_EQ(h.node, 127);
  EXPECT_EQ(h.state, NmtState::PreOperational);
  ASSERT_EQ(decode_heartbeat(make_frame(0x701, {0x85}), h), FrameError::Ok);  // toggle bit ignored
  EXPECT_EQ(h.state, NmtState::Operational);
  EXPECT_EQ(decode_heartbeat(make_frame(0x701, {}), h), FrameError::BadLength);
  EXPECT_EQ(decode_heartbeat(make_frame(0x701, {5, 0}), h), FrameError::BadLength);
  EXPECT_EQ(decode_heartbeat(make_frame(0x701, {0x06}), h), FrameError::BadValue);
  EXPECT_EQ(decode_heartbeat(make_frame(0x181, {0x05}), h), FrameError::WrongId);
}

TEST(Canopen, SyncWithAndWithoutCounter) {
  int c = -1;
  EXPECT_EQ(to_candump(encode_sync()), "080#");
  ASSERT_EQ(decode_sync(encode_sync(), c), FrameError::Ok);
  EXPECT_EQ(c, 0);
  ASSERT_EQ(decode_sync(encode_sync(240), c), FrameError::Ok);
  EXPECT_EQ(c, 240);
  EXPECT_EQ(decode_sync(make_frame(0x080, {241}), c), FrameError::BadValue);
  EXPECT_EQ(decode_sync(make_frame(0x080, {1, 2}), c), FrameError::BadLength);
}

TEST(Canopen, EmcyDecodesIntoAReadableMessage) {
  Emcy e;
  const Frame f = make_frame(0x081, {0x10, 0x23, 0x03, 0xDE, 0xAD, 0xBE, 0xEF, 0x01});
  ASSERT_EQ(decode_emcy(f, e), FrameError::Ok);
  EXPECT_EQ(e.node, 1);
  EXPECT_EQ(e.code, 0x2310);
  EXPECT_EQ(e.error_register, 0x03);
  EXPECT_EQ(describe(e),
            "EMCY node 1 code 0x2310 (continuous over-current) register 0x03 (generic, current) vendor DE AD BE EF 01");
  EXPECT_EQ(encode_emcy(e).data, f.data);
  EXPECT_EQ(emcy_code_text(0x8130), "life guard or heartbeat error");
  EXPECT_EQ(emcy_code_text(0x2399), "current class");  // unknown code: named by its class
  EXPECT_EQ(emcy_code_text(0xFF42), "device specific");
  EXPECT_EQ(error_register_text(0), "none");
  for (std::uint8_t n = 0; n < 8; ++n) {  // truncated EMCY
    Frame t = f;
    t.len = n;
    EXPECT_EQ(decode_emcy(t, e), FrameError::BadLength) << int(n);
  }
}

TEST(Canopen, SdoExpeditedDownloadUploadAndAbort) {
  // Values checked by hand against CiA 301 §7.2.4.3: ccs 1, e = 1, s = 1, n = 4 - size.
  EXPECT_EQ(to_candump(encode_sdo_download(2, 0x6060, 0, 8, 1)), "602#2F60600008000000");
  EXPECT_EQ(to_candump(encode_sdo_download(2, 0x1017, 0, 50, 2)), "602#2B17100032000000");
  EXPECT_EQ(to_candump(encode_sdo_download(2, 0x1400, 1, 0x80000202u, 4)), "602#2300140102020080");
  EXPECT_EQ(to_candump(encode_sdo_upload(2, 0x1000, 0)), "602#4000100000000000");
  Sdo s;
  ASSERT_EQ(decode_sdo_request(encode_sdo_download(2, 0x6060, 0, 0x1FF, 1), s), FrameError::Ok);
  EXPECT_EQ(s.kind, SdoKind::DownloadRequest);
  EXPECT_EQ(s.size, 1);
  EXPECT_EQ(s.value, 0xFFu);  // masked to the indicated size
  ASSERT_EQ(decode_sdo_response(encode_sdo_upload_response(2, 0x1000, 0, 0x00020192, 4), s), FrameError::Ok);
  EXPECT_EQ(s.kind, SdoKind::UploadResponse);
  EXPECT_EQ(s.value, 0x00020192u);
  EXPECT_EQ(s.index, 0x1000);
  ASSERT_EQ(decode_sdo_response(make_frame(0x582, {0x42, 0x00, 0x10, 0x00, 1, 2, 3, 4}), s), FrameError::Ok);
  EXPECT_EQ(s.size, 4);  // expedited without size indication: 4 bytes
  ASSERT_EQ(decode_sdo_response(encode_sdo_download_response(2, 0x6060, 0), s), FrameError::Ok);
  EXPECT_EQ(s.kind, SdoKind::DownloadResponse);
  ASSERT_EQ(decode_sdo_response(encode_sdo_abort(2, 0x6060, 0, sdo_abort::kValueRange), s), FrameError::Ok);
  EXPECT_EQ(s.kind, SdoKind::Abort);
  EXPECT_EQ(s.value, 0x06090030u);
  EXPECT_EQ(sdo_abort_text(s.value), "invalid value for parameter");
  EXPECT_EQ(sdo_abort_text(0x12345678), "unknown abort code");
  // segmented transfers are outside the subset; short SDO frames are malformed
  EXPECT_EQ(decode_sdo_response(make_frame(0x582, {0x41, 0x00, 0x10, 0x00, 9, 0, 0, 0}), s), FrameError::Unsupported);
  EXPECT_EQ(decode_sdo_request(make_frame(0x602, {0x21, 0x00, 0x10, 0x00, 9, 0, 0, 0}), s), FrameError::Unsupported);
  EXPECT_EQ(decode_sdo_response(make_frame(0x582, {0x60, 0x00, 0x10}), s), FrameError::BadLength);
  EXPECT_EQ(decode_sdo_response(make_frame(0x582, {0xE0, 0, 0, 0, 0, 0, 0, 0}), s), FrameError::BadValue);
  EXPECT_EQ(decode_sdo_request(encode_sdo_upload(2, 0x1000, 0), s), FrameError::Ok);
  EXPECT_EQ(decode_sdo_response(encode_sdo_upload(2, 0x1000, 0), s), FrameError::WrongId);
}

TEST(Canopen, PdosCarryTheMappedObjects) {
  Rpdo1 r;
  r.controlword = 0x000F;
  r.target_position = -2;
  EXPECT_EQ(to_candump(encode_rpdo1(1, DriveMode::Csp, r)), "201#0F00FEFFFFFF");
  r.target_torque = -1000;
  EXPECT_EQ(to_candump(encode_rpdo1(1, DriveMode::Cst, r)), "201#0F0018FC");
  Rpdo1 back;
  int node = 0;
  ASSERT_EQ(decode_rpdo1(encode_rpdo1(3, DriveMode::Cst, r), DriveMode::Cst, node, back), FrameError::Ok);
  EXPECT_EQ(node, 3);
  EXPECT_EQ(back.target_torque, -1000);
  EXPECT_EQ(decode_rpdo1(encode_rpdo1(3, DriveMode::Cst, r), DriveMode::Csp, node, back), FrameError::BadLength);

  Tpdo1 t{0x0637, 123456, -250};
  const Frame f = encode_tpdo1(2, t);
  EXPECT_EQ(to_candump(f), "182#370640E2010006FF");
  Tpdo1 u;
  ASSERT_EQ(decode_tpdo1(f, node, u), FrameError::Ok);
  EXPECT_EQ(node, 2);
  EXPECT_EQ(u.statusword, 0x0637);
  EXPECT_EQ(u.position, 123456);
  EXPECT_EQ(u.torque, -250);
  for (std::uint8_t n = 0; n < 8; ++n) {
    Frame s = f;
    s.len = n;
    EXPECT_EQ(decode_tpdo1(s, node, u), FrameError::BadLength);
  }
  Frame big = f;
  big.len = 15;  // a raw socket could hand over a bogus length: never read past 8
  EXPECT_EQ(decode_tpdo1(big, node, u), FrameError::BadLength);
  Tpdo2 v;
  ASSERT_EQ(decode_tpdo2(encode_tpdo2(2, Tpdo2{-70000}), node, v), FrameError::Ok);
  EXPECT_EQ(v.velocity, -70000);
  EXPECT_EQ(decode_tpdo2(make_frame(0x282, {1, 2, 3}), node, v), FrameError::BadLength);
  EXPECT_EQ(rpdo1_mapping(DriveMode::Csp)[1], 0x607A0020u);
  EXPECT_EQ(tpdo1_mapping()[2], 0x60770010u);
}

// 10^5 random frames: every decoder returns a FrameError, never reads out of bounds (run under
// ASan with the asan preset), and a frame accepted by one decoder belongs to its COB-ID.
TEST(Canopen, FuzzedFramesAreAllClassified) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 15), id(0, 0x7FF);
  std::size_t accepted = 0, rejected = 0;
  for (int i = 0; i < 100000; ++i) {
    Frame f;
    f.id = static_cast<std::uint32_t>(id(rng));
    f.len = static_cast<std::uint8_t>(len(rng));
    for (auto& b : f.data) b = static_cast<std::uint8_t>(byte(rng));
    f.rtr = (i % 97) == 0;
    f.extended = (i % 89) == 0;
    if (i % 3 == 0) f.id = (f.id & 0x7F) | (0x80u * static_cast<std::uint32_t>(byte(rng) % 15));  // CANopen ids
    NmtFrame n;
    Heartbeat h;
    Emcy e;
    Sdo s;
    Tpdo1 t1;
    Tpdo2 t2;
    Rpdo1 r;
    int node = 0, counter = 0;
    const FrameError results[] = {decode_nmt(f, n),          decode_heartbeat(f, h),  decode_emcy(f, e),
                                  decode_sdo_request(f, s),  decode_sdo_response(f, s), decode_tpdo1(f, node, t1),
                                  decode_tpdo2(f, node, t2), decode_rpdo1(f, DriveMode::Csp, node, r),
                                  decode_sync(f, counter)};
    int ok = 0;
    for (FrameError r2 : results) ok += r2 == FrameError::Ok;
    EXPECT_LE(ok, 1);  // the COB-ID picks exactly one decoder
    if (ok > 0) {
      ++accepted;
      EXPECT_LE(f.len, 8);
      EXPECT_FALSE(f.rtr || f.extended);
    } else {
      ++rejected;
    }
  }
  EXPECT_EQ(accepted + rejected, 100000u);
  EXPECT_GT(accepted, 1000u);
  EXPECT_GT(rejected, 50000u);
}
