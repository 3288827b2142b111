#include "teleop/hw/can/can_device.hpp"

#include "can_rig.hpp"
#include "param_key.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace teleop;
using namespace teleop::hw::can;
using teleop::test_support::CanRig;

namespace {
bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }
}  // namespace

TEST(CanDevice, ValidatesItsParameters) {
  auto p = CanRig::two_joints();
  EXPECT_EQ(key_of([&] { validate(p); }), "<no throw>");
  auto q = p;
  q.nodes[1].id = 128;
  EXPECT_EQ(key_of([&] { validate(q, "device."); }), "device.nodes[1].id");
  try {
    validate(q, "device.");
  } catch (const core::ParamError& e) {
    EXPECT_TRUE(contains(e.what(), "128")) << e.what();
    EXPECT_TRUE(contains(e.what(), "[1, 127]")) << e.what();
  }
  q = p;
  q.nodes[1].id = 0;
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes[1].id");
  q = p;
  q.nodes[1].id = 1;
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes[1].id");  // duplicate
  q = p;
  q.nodes[1].joint = 0;
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes[1].joint");
  q = p;
  q.nodes[0].counts_per_rad = 0;
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes[0].counts_per_rad");
  q = p;
  q.nodes[0].rated_torque_Nm = NAN;
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes[0].rated_torque_Nm");
  q = p;
  q.nodes.clear();
  EXPECT_EQ(key_of([&] { validate(q); }), "nodes");
  q = p;
  q.sync_period_ms = 0;
  EXPECT_EQ(key_of([&] { validate(q); }), "sync_period_ms");
  q = p;
  q.heartbeat_ms = 0;
  EXPECT_EQ(key_of([&] { validate(q); }), "heartbeat_ms");
  q = p;
  q.interface = "";
  EXPECT_EQ(key_of([&] { validate(q); }), "interface");
  EXPECT_EQ(key_of([&] { parse_drive_mode("csv", "device.mode"); }), "device.mode");
  EXPECT_EQ(parse_drive_mode("cst"), DriveMode::Cst);
  LoopbackBus bus;
  EXPECT_THROW(CanDevice(q, bus.endpoint()), core::ParamError);
}

TEST(CanDevice, BringsBothDrivesToOperationEnabledInCsp) {
  CanRig rig;
  EXPECT_EQ(rig.dev->dof(), 2);
  ASSERT_TRUE(rig.run_until_ok(500)) << rig.dev->describe() << " cause: " << rig.dev->fault_cause();
  EXPECT_TRUE(rig.dev->all_enabled());
  EXPECT_EQ(rig.drives->drive(0).state(), cia402::State::OperationEnabled);
  EXPECT_EQ(rig.drives->drive(1).state(), cia402::State::OperationEnabled);
  EXPECT_EQ(rig.drives->drive(0).nmt_state(), NmtState::Operational);
  // what the master wrote by SDO
  EXPECT_EQ(rig.drives->drive(0).od(0x6060, 0), 8u);
  EXPECT_EQ(rig.drives->drive(1).od(0x1017, 0), 20u);
  EXPECT_EQ(rig.drives->drive(1).od(0x1A00, 3), 0x60770010u);
  EXPECT_EQ(rig.dev->fault_cause(), "");
  EXPECT_EQ(rig.dev->counters().faults, 0u);
  // Setup cost: about 30 SDO round trips per node, one per cycle, both nodes in parallel.
  std::cout << "enabled after " << (rig.now_ns - 1'000'000'000) / 1'000'000 << " ms\n";
}

TEST(CanDevice, CspFollowsPositionCommandsWithoutJumpAtEnable) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  const double q0 = rig.m.position(0);
  EXPECT_NEAR(q0, 0.0, 2e-3);  // enabling held the arm where it was
  core::Command c;
  c.position_mode = true;
  c.position_ref << 0.3, -0.2, 0.0;
  for (int i = 0; i < 1500; ++i) rig.cycle(c);
  EXPECT_EQ(rig.last_read, hw::Status::Ok);
  EXPECT_NEAR(rig.drives->plant().true_position()(0), 0.3, 0.02);
  EXPECT_NEAR(rig.drives->plant().true_position()(1), -0.2, 0.02);
  // measurement = plant truth through counts (1000 counts/rad -> 1 mrad resolution)
  EXPECT_NEAR(rig.m.position(0), rig.drives->plant().true_position()(0), 2e-3);
  EXPECT_NEAR(rig.m.position(1), rig.drives->plant().true_position()(1), 2e-3);
  EXPECT_EQ(static_cast<std::int32_t>(rig.drives->drive(0).od(0x607A, 0)), 300);
  // A command without position_mode holds the present target (the node's safe state).
  for (int i = 0; i < 200; ++i) rig.cycle(core::Command{});
  EXPECT_EQ(static_cast<std::int32_t>(rig.drives->drive(0).od(0x607A, 0)), 300);
}

TEST(CanDevice, CstAppliesTorqueInNewtonMetres) {
  CanRig rig(CanRig::two_joints(DriveMode::Cst));
  ASSERT_TRUE(rig.run_until_ok(500)) << rig.dev->fault_cause();
  EXPECT_EQ(rig.drives->drive(0).od(0x6060, 0), 10u);
  core::Command c;
  c.effort << 0.1, -0.05, 0.0;  // N·m; rated 2 N·m -> 50 ‰ and -25 ‰
  for (int i = 0; i < 100; ++i) rig.cycle(c);
  EXPECT_EQ(static_cast<std::int16_t>(rig.drives->drive(0).od(0x6071, 0)), 50);
  EXPECT_EQ(static_cast<std::int16_t>(rig.drives->drive(1).od(0x6071, 0)), -25);
  EXPECT_GT(rig.m.velocity(0), 0.0);
  EXPECT_LT(rig.m.velocity(1), 0.0);
  // the drive's current loop produces about the torque asked (torque actual = Kt I)
  EXPECT_NEAR(rig.m.effort(0), 0.1, 0.03);
  core::Command bad;
  bad.effort << NAN, 0, 0;
  rig.cycle(bad);
  EXPECT_EQ(rig.last_write, hw::Status::Fault);  // refused; zero torque sent
  EXPECT_EQ(static_cast<std::int16_t>(rig.drives->drive(0).od(0x6071, 0)), 0);
}

TEST(CanDevice, HeartbeatLossFaultsWithinThreeHeartbeatPeriodsAndRecoversAfterRestart) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  rig.kill_drives();
  const std::int64_t killed = rig.now_ns;
  ASSERT_TRUE(rig.run_until([&] { return rig.last_read == hw::Status::Fault; }, 200));
  const double detect_ms = static_cast<double>(rig.now_ns - killed) * 1e-6;
  EXPECT_LE(detect_ms, 3 * 20.0);
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "heartbeat lost node")) << rig.dev->fault_cause();
  EXPECT_GE(rig.dev->counters().heartbeat_lost, 2u);
  EXPECT_GT(rig.dev->counters().pdo_missing, 0u);
  for (int i = 0; i < 50; ++i) {  // stays faulted while the drives are gone
    rig.cycle();
    EXPECT_EQ(rig.last_read, hw::Status::Fault);
  }
  rig.start_drives(CanRig::two_drives());  // restart: boot-up -> setup -> enable
  ASSERT_TRUE(rig.run_until_ok(1000)) << rig.dev->describe() << " cause: " << rig.dev->fault_cause();
  EXPECT_EQ(rig.dev->node(0).counters().enabled_count, 2u);
}

TEST(CanDevice, KilledDrivesComeBackThroughFaultReset) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  for (int i = 0; i < 20; ++i) rig.cycle();
  const SimBusSnapshot before = rig.drives->snapshot();  // what the killed process leaves behind
  ASSERT_TRUE(before.drives[0].monitor_armed);
  EXPECT_EQ(before.drives[0].rpdo_timeout_ms, 40);  // the adapter's heartbeat timeout, 2 x 20 ms
  rig.kill_drives();
  const std::int64_t killed = rig.now_ns;
  ASSERT_TRUE(rig.run_until([&] { return rig.last_read == hw::Status::Fault; }, 200));
  EXPECT_LE(static_cast<double>(rig.now_ns - killed) * 1e-6, 3 * 20.0);
  for (int i = 0; i < 200; ++i) rig.cycle();  // away 200 ms > the drives' 40 ms RPDO deadline
  std::vector<Frame> seen;
  rig.tap = &seen;
  rig.restart_drives(CanRig::two_drives(), before);
  EXPECT_EQ(rig.drives->drive(0).state(), cia402::State::Fault);
  ASSERT_TRUE(rig.run_until_ok(1000)) << rig.dev->describe() << " cause: " << rig.dev->fault_cause();
  rig.tap = nullptr;
  for (std::size_t n = 0; n < 2; ++n) {
    EXPECT_EQ(rig.dev->node(n).counters().enabled_after_fault_reset, 1u) << n;
    EXPECT_GE(rig.dev->node(n).counters().fault_resets, 1u) << n;
  }
  bool emcy_cause = false;
  for (const auto& e : rig.dev->faults()) emcy_cause |= contains(e.cause, "EMCY node 1 code 0x8250 (RPDO timeout)");
  EXPECT_TRUE(emcy_cause);
  // node 1's controlwords after the restart, without repeats: fault reset, then up to enabled
  std::vector<std::uint16_t> cws;
  for (const Frame& f : seen) {
    if (f.id != kRpdo1Base + 1) continue;
    const std::uint16_t cw = get_u16(f, 0);
    if (cws.empty() || cws.back() != cw) cws.push_back(cw);
  }
  // (0x00 while the adapter waits for the first statusword after NMT start)
  EXPECT_EQ(cws, (std::vector<std::uint16_t>{cia402::cw::kDisableVoltage, cia402::cw::kFaultReset, cia402::cw::kShutdown,
                                             cia402::cw::kSwitchOn, cia402::cw::kEnableOperation}))
      << ::testing::PrintToString(cws);
  // and the arm is where the killed process left it (not back at zero)
  EXPECT_NEAR(rig.m.position(0), before.position_rad[0], 0.01);
}

TEST(CanDevice, DrivesStopByThemselvesWhenTheAdapterDies) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  for (int i = 0; i < 60; ++i) {  // the adapter's process is gone: the drives run on, unfed (deadline 40 ms)
    rig.pump_drives();
    rig.now_ns += rig.period_ns;
  }
  EXPECT_EQ(rig.drives->drive(0).state(), cia402::State::Fault);
  EXPECT_EQ(rig.drives->drive(1).state(), cia402::State::Fault);
  EXPECT_EQ(rig.drives->drive(0).od(0x603F, 0), kEmcyRpdoTimeout);
  // the adapter back: EMCY in the cause, then fault reset and enabled again
  ASSERT_TRUE(rig.run_until([&] { return rig.last_read == hw::Status::Fault; }, 50));
  ASSERT_TRUE(rig.run_until_ok(1000)) << rig.dev->describe();
  EXPECT_EQ(rig.dev->node(0).counters().enabled_after_fault_reset, 1u);
}

TEST(CanDevice, OwnStallIsNotBlamedOnTheDrives) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  // The whole machine stalls 300 ms (> 2 x 20 ms timeout): neither the drives nor the adapter ran.
  rig.now_ns += 300'000'000;
  for (int i = 0; i < 100; ++i) {
    rig.cycle();
    EXPECT_EQ(rig.last_read, hw::Status::Ok) << i;
  }
  EXPECT_EQ(rig.dev->counters().heartbeat_lost, 0u);
  EXPECT_EQ(rig.dev->node(0).counters().own_stalls, 1u);
  // but a drive that stays silent after the stall is still lost
  rig.kill_drives();
  EXPECT_TRUE(rig.run_until([&] { return rig.last_read == hw::Status::Fault; }, 60));
}

TEST(CanDevice, InjectedEmcyFaultsWithTheCodeThenFaultResetReEnables) {
  auto drives = CanRig::two_drives();
  drives[0].faults.emcy_at_s = 0.4;
  drives[0].faults.emcy_code = 0x2310;
  CanRig rig(CanRig::two_joints(), drives);
  ASSERT_TRUE(rig.run_until_ok(399));
  ASSERT_TRUE(rig.run_until([&] { return rig.last_read != hw::Status::Ok; }, 600));
  EXPECT_EQ(rig.last_read, hw::Status::Fault);
  EXPECT_NEAR(static_cast<double>(rig.now_ns - 1'000'000'000) * 1e-9, 0.4, 0.003);  // on the next cycle
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "EMCY node 1 code 0x2310 (continuous over-current)") ||
              contains(rig.dev->fault_cause(), "0x2310"))
      << rig.dev->fault_cause();
  bool saw_emcy_event = false;
  for (const auto& e : rig.dev->faults()) saw_emcy_event |= contains(e.cause, "EMCY node 1 code 0x2310");
  EXPECT_TRUE(saw_emcy_event);
  EXPECT_EQ(rig.drives->drive(0).state(), cia402::State::Fault);
  ASSERT_TRUE(rig.run_until_ok(1000)) << rig.dev->describe();
  EXPECT_GE(rig.dev->node(0).counters().fault_resets, 1u);
  EXPECT_EQ(rig.drives->drive(0).od(0x603F, 0), 0u);  // error code cleared by the reset
}

TEST(CanDevice, QuickStopBrakesDisablesAndReEnablesWithoutFault) {
  CanRig rig(CanRig::two_joints(DriveMode::Cst));
  ASSERT_TRUE(rig.run_until_ok(500));
  core::Command c;
  c.effort << 0.2, 0.0, 0.0;
  for (int i = 0; i < 200; ++i) rig.cycle(c);
  ASSERT_GT(rig.m.velocity(0), 1.0);  // spinning
  rig.dev->set_quick_stop(true);
  bool saw_quick_stop = false;
  for (int i = 0; i < 1500; ++i) {
    rig.cycle(c);
    saw_quick_stop |= rig.drives->drive(0).state() == cia402::State::QuickStopActive;
    if (i >= 2) {
      EXPECT_NE(rig.last_read, hw::Status::Ok) << i;  // one SYNC round trip to see it
    }
  }
  EXPECT_TRUE(saw_quick_stop);
  EXPECT_EQ(rig.drives->drive(0).state(), cia402::State::SwitchOnDisabled);  // stopped, then off
  EXPECT_LT(std::abs(rig.drives->plant().true_velocity()(0)), 0.05);
  EXPECT_EQ(rig.last_read, hw::Status::NotReady);
  EXPECT_EQ(rig.dev->counters().faults, 0u);
  rig.dev->set_quick_stop(false);
  EXPECT_TRUE(rig.run_until_ok(100));
  EXPECT_EQ(rig.dev->counters().faults, 0u);
}

TEST(CanDevice, StoppedHeartbeatOrSilentNodeFaults) {
  for (int which = 0; which < 2; ++which) {
    auto drives = CanRig::two_drives();
    if (which == 0) drives[1].faults.stop_heartbeat_at_s = 0.5;
    if (which == 1) drives[1].faults.silent_at_s = 0.5;
    CanRig rig(CanRig::two_joints(), drives);
    ASSERT_TRUE(rig.run_until_ok(499));
    ASSERT_TRUE(rig.run_until([&] { return rig.last_read != hw::Status::Ok; }, 700)) << which;
    EXPECT_EQ(rig.last_read, hw::Status::Fault);
    const double t_s = static_cast<double>(rig.now_ns - 1'000'000'000) * 1e-9;
    EXPECT_GT(t_s, 0.5);
    EXPECT_LE(t_s, 0.5 + 3 * 0.020);  // within three heartbeat periods
    EXPECT_TRUE(contains(rig.dev->fault_cause(), "heartbeat lost node 2")) << rig.dev->fault_cause();
    EXPECT_TRUE(rig.dev->node(0).enabled());  // the other node is unaffected
    if (which == 0) {
      // alive but unheard: the adapter quick-stops it instead of leaving it on its last target
      for (int i = 0; i < 5; ++i) rig.cycle();
      EXPECT_NE(rig.drives->drive(1).state(), cia402::State::OperationEnabled);
      EXPECT_EQ(rig.drives->drive(1).od(0x6040, 0), cia402::cw::kQuickStop);
    }
  }
}

TEST(CanDevice, AbsentNodeNeverEngages) {
  auto p = CanRig::two_joints();
  p.nodes[1].id = 3;  // no drive answers as node 3
  CanRig rig(p);
  EXPECT_FALSE(rig.run_until_ok(800));
  EXPECT_EQ(rig.last_read, hw::Status::Fault);
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "no SDO answer from node 3 (0x1000:00")) << rig.dev->fault_cause();
  EXPECT_TRUE(rig.dev->node(0).enabled());
}

TEST(CanDevice, SdoAbortNamesTheObject) {
  auto drives = CanRig::two_drives();
  CanRig rig(CanRig::two_joints(), drives);
  // A drive that refuses every download of 0x6060 would abort; emulate by answering node 1's
  // SDOs ourselves: detach the simulated drives and answer the first upload, abort the next.
  rig.kill_drives();
  auto port = rig.bus.endpoint();
  Frame f;
  bool done = false;
  for (int i = 0; i < 2000 && !done; ++i) {
    rig.cycle();
    while (port->receive(f) == IoStatus::Ok) {
      Sdo s;
      if (decode_sdo_request(f, s) != FrameError::Ok || s.node != 1) continue;
      if (s.index == 0x1000) port->send(encode_sdo_upload_response(1, 0x1000, 0, 0x00020192, 4));
      else if (s.index == 0x1017) port->send(encode_sdo_download_response(1, 0x1017, 0));
      else port->send(encode_sdo_abort(1, s.index, s.sub, sdo_abort::kValueRange));
    }
    done = contains(rig.dev->fault_cause(), "SDO abort");
  }
  ASSERT_TRUE(done) << rig.dev->fault_cause();
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "SDO abort node 1 0x6060:00 code 0x06090030 (invalid value for parameter)"))
      << rig.dev->fault_cause();
}

TEST(CanDevice, NotACia402DeviceIsRefused) {
  CanRig rig(CanRig::two_joints(), {});
  auto port = rig.bus.endpoint();
  Frame f;
  for (int i = 0; i < 500; ++i) {
    rig.cycle();
    while (port->receive(f) == IoStatus::Ok) {
      Sdo s;
      if (decode_sdo_request(f, s) == FrameError::Ok && s.index == 0x1000)
        port->send(encode_sdo_upload_response(s.node, 0x1000, 0, 0x00000191, 4));  // CiA 401 I/O module
    }
  }
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "is not a CiA 402 drive (device type 0x00000191)")) << rig.dev->fault_cause();
}

TEST(CanDevice, ForeignAndMalformedFramesAreCountedNotActedOn) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  const CanCounters before = rig.dev->counters();
  rig.bus.inject(encode_tpdo1(9, Tpdo1{0x27, 5, 0}));        // a PDO for a node we do not drive
  rig.bus.inject(make_frame(0x181, {0x27, 0x06, 1, 2}));      // truncated TPDO1 of node 1
  rig.bus.inject(make_frame(0x701, {0x33}));                  // heartbeat with an undefined state
  Frame ext = make_frame(0x181, {0, 0, 0, 0, 0, 0, 0, 0});
  ext.extended = true;
  rig.bus.inject(ext);
  rig.bus.inject(encode_nmt(NmtCommand::Start, 0));           // another master's NMT (counted)
  rig.cycle();
  const CanCounters& c = rig.dev->counters();
  EXPECT_EQ(c.rx_unknown_node, before.rx_unknown_node + 1);
  EXPECT_EQ(c.rx_rejected, before.rx_rejected + 4);
  EXPECT_EQ(c.rx_nmt, before.rx_nmt + 1);
  EXPECT_EQ(rig.last_read, hw::Status::Ok);  // nothing of it disturbed the drives
  EXPECT_NEAR(rig.m.position(0), rig.drives->plant().true_position()(0), 2e-3);
}

TEST(CanDevice, ErrorFramesBusOffFaultsUntilTheBusWorksAgain) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  Frame e;
  e.error = true;
  e.len = 8;
  e.id = 0x004;  // CAN_ERR_CRTL
  e.data[1] = 0x10;  // rx error-passive
  rig.bus.inject(e);
  rig.cycle();
  EXPECT_EQ(rig.last_read, hw::Status::Ok);  // error-passive is a warning, counted
  EXPECT_EQ(rig.dev->counters().error_passive, 1u);
  e.id = 0x040;  // CAN_ERR_BUSOFF
  rig.bus.inject(e);
  rig.cycle();
  EXPECT_EQ(rig.last_read, hw::Status::Fault);
  EXPECT_TRUE(contains(rig.dev->fault_cause(), "bus-off")) << rig.dev->fault_cause();
  rig.cycle();  // frames arrive again (the drives answered the SYNC): back on the bus
  rig.cycle();
  EXPECT_EQ(rig.last_read, hw::Status::Ok);
  EXPECT_EQ(rig.dev->counters().error_frames, 2u);
}

TEST(CanDevice, LostAndLateTpdosAreCounted) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  const auto m0 = rig.dev->counters().pdo_missing;
  // 5 cycles where the drives' answers are held back, then delivered all at once (late).
  std::vector<Frame> held;
  for (int i = 0; i < 5; ++i) {
    rig.dev->read(rig.m);
    rig.dev->write(core::Command{});
    Frame f;
    while (rig.drive_port->receive(f) == IoStatus::Ok) rig.drives->on_frame(f, rig.now_ns, held);
    rig.now_ns += rig.period_ns;
  }
  for (const auto& f : held) rig.drive_port->send(f);
  rig.cycle();
  rig.cycle();
  const CanCounters& c = rig.dev->counters();
  // SYNCs 1..5 answered only after SYNC 5: windows 1..4 ended empty, window 5 got all five.
  EXPECT_EQ(c.pdo_missing - m0, 2u * 4u);
  EXPECT_EQ(c.pdo_late, 2u * 4u);
}

TEST(CanDevice, AdapterFramesHaveTheExpectedCobIdsAndPayloads) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  core::Command c;
  c.position_mode = true;
  c.position_ref << 0.001, -0.002, 0.0;  // 1 count, -2 counts
  rig.bus.clear_log();
  rig.cycle(c);
  std::vector<std::string> sent;
  for (const auto& f : rig.bus.log()) sent.push_back(to_candump(f));
  ASSERT_GE(sent.size(), 3u);
  EXPECT_EQ(sent[0], "201#0F0001000000");
  EXPECT_EQ(sent[1], "202#0F00FEFFFFFF");
  EXPECT_EQ(sent[2], "080#");
}

// 10^5 random frames through the adapter's frame handler, interleaved with cycles: every one is
// counted, none crashes, the counters add up, and the device keeps running.
TEST(CanDevice, FuzzedFramesAreCountedAndRejected) {
  CanRig rig;
  ASSERT_TRUE(rig.run_until_ok(500));
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 15), id(0, 0x7FF), kind(0, 99);
  const std::uint64_t rx0 = rig.dev->counters().rx;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    Frame f;
    f.id = static_cast<std::uint32_t>(id(rng));
    if (kind(rng) < 30) f.id = (f.id & 0x780) | static_cast<std::uint32_t>(1 + kind(rng) % 3);  // our nodes
    f.len = static_cast<std::uint8_t>(len(rng));
    for (auto& b : f.data) b = static_cast<std::uint8_t>(byte(rng));
    const int k = kind(rng);
    f.rtr = k == 0;
    f.extended = k == 1;
    f.error = k == 2;
    rig.dev->handle_frame(f);
    if (i % 1000 == 0) rig.cycle();
  }
  const CanCounters& c = rig.dev->counters();
  EXPECT_GE(c.rx - rx0, static_cast<std::uint64_t>(n));
  EXPECT_GT(c.rx_rejected, 50000u);
  EXPECT_GT(c.rx_unknown_node, 10000u);
  EXPECT_EQ(c.rx, c.rx_accepted + c.rx_rejected + c.error_frames);
  std::cout << "rx " << c.rx << " rejected " << c.rx_rejected << " unknown node " << c.rx_unknown_node
            << " error frames " << c.error_frames << " faults " << c.faults << "\n";
}
