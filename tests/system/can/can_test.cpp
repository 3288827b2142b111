// Real-kernel tests of hw/can (run inside the VM by tests/system/vm-run.sh: vcan0 exists and is up;
// can-utils candump/cansend come from the host through the read-only share):
//  - CanDevice against teleop-candrive processes: two joints, 1 kHz SYNC, 5 s; kill -> heartbeat
//    loss; restart -> back to operation enabled; injected EMCY -> Fault naming the code;
//  - can-utils interop: candump -L captures the adapter's frames (compared frame by frame with what
//    the adapter sent); frames from cansend (NMT, heartbeat, TPDO) are taken like a drive's;
//  - bad input on a real kernel: missing / non-CAN interface; 10^5 random frames on the bus.
// Timing inside TCG says little about real hardware; the numbers printed are for the report.
#include "teleop/core/error.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/time.hpp"
#include "teleop/hw/can/can_device.hpp"
#include "teleop/hw/can/socketcan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

using namespace teleop;
using namespace teleop::hw::can;

namespace {

const std::string kBin = TELEOP_BIN_DIR;
const std::string kIf = "vcan0";

/// A child process started by fork/exec, killed and reaped by PID in the destructor.
class Child {
 public:
  Child(const std::string& exe, const std::vector<std::string>& args, const std::string& out_path = "/dev/null") {
    pid_ = ::fork();
    if (pid_ == 0) {
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(exe.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      if (std::freopen(out_path.c_str(), "w", stdout) == nullptr) _exit(126);
      ::dup2(STDOUT_FILENO, STDERR_FILENO);
      ::execv(exe.c_str(), argv.data());
      _exit(127);
    }
  }
  ~Child() { stop(SIGKILL); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Sends `sig` and reaps; returns the exit status (or -signal).
  int stop(int sig = SIGTERM) {
    if (pid_ <= 0) return rc_;
    ::kill(pid_, sig);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    rc_ = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    return rc_;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int rc_ = 0;
};

int run(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

CanDeviceParams two_joints() {
  CanDeviceParams p;
  p.interface = kIf;
  p.nodes = {{1, 0, 1000.0, 2.0}, {2, 1, 1000.0, 2.0}};
  p.mode = DriveMode::Csp;
  p.sync_period_ms = 1.0;
  p.heartbeat_ms = 100;      // TCG on a busy host stalls processes for 100 ms and more
  p.sdo_timeout_ms = 200.0;  // TCG: a child may not be scheduled for tens of ms
  p.start_timeout_ms = 5000.0;
  return p;
}

std::vector<std::string> candrive_args(std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"--interface", kIf, "--node", "1:0", "--node", "2:1", "--counts-per-rad", "1000",
                                "--rated-torque-Nm", "2"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

/// Records every frame the adapter sends (to compare with candump).
class Recording : public Transport {
 public:
  explicit Recording(std::unique_ptr<Transport> inner) : inner_(std::move(inner)) {}
  IoStatus send(const Frame& f) noexcept override {
    const IoStatus s = inner_->send(f);
    if (s == IoStatus::Ok) sent.push_back(f);
    return s;
  }
  IoStatus receive(Frame& f) noexcept override { return inner_->receive(f); }
  int fd() const noexcept override { return inner_->fd(); }
  std::string describe_error() const override { return inner_->describe_error(); }
  std::vector<Frame> sent;

 private:
  std::unique_ptr<Transport> inner_;
};

struct LoopStats {
  std::int64_t cycles = 0, overruns = 0;
  std::int64_t not_ok = 0;
  double max_step_rad = 0.0;
};

/// Runs read/write at 1 kHz on absolute deadlines for `seconds`, calling body(t_s, status, m) to
/// get the command; stops early when `until` returns true.
template <class Body, class Until>
LoopStats loop(CanDevice& dev, double seconds, Body body, Until until) {
  LoopStats s;
  const std::int64_t period = 1'000'000;
  const std::int64_t t0 = core::mono_ns();
  std::int64_t deadline = t0 + period;
  core::Measurement m;
  while (core::mono_ns() - t0 < core::s_to_ns(seconds)) {
    core::sleep_until_ns(deadline);
    const hw::Status st = dev.read(m);
    const double t_s = core::ns_to_s(core::mono_ns() - t0);
    const core::Command c = body(t_s, st, m);
    dev.write(c);
    ++s.cycles;
    if (st != hw::Status::Ok) ++s.not_ok;
    if (until(st, m)) break;
    deadline += period;
    const std::int64_t now = core::mono_ns();
    if (now > deadline) {
      ++s.overruns;
      deadline = now + period - (now - deadline) % period;
    }
  }
  return s;
}

core::Command hold() { return core::Command{}; }

bool contains(const std::string& s, const std::string& w) { return s.find(w) != std::string::npos; }

}  // namespace

TEST(SystemCan, MissingAndNonCanInterfacesAreRefusedWithAClearMessage) {
  try {
    SocketCan s("vcan9");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), "CAN interface 'vcan9' does not exist")) << e.what();
  }
  try {
    SocketCan s("lo");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), "'lo' is not a CAN interface (hardware type 772")) << e.what();
  }
  auto p = two_joints();
  p.interface = "lo";
  EXPECT_THROW(CanDevice d(p), core::ConfigError);
  SocketCan ok(kIf);  // and vcan0 opens
  EXPECT_GE(ok.fd(), 0);
}

TEST(SystemCan, TwoJointsAt1kHzThenKillRestartAndEmcy) {
  auto drive = std::make_unique<Child>(kBin + "/teleop-candrive", candrive_args(), "/tmp/candrive1.log");
  CanDevice dev(two_joints());
  // 1. setup: both drives to operation enabled
  const std::int64_t t_setup = core::mono_ns();
  LoopStats s = loop(dev, 10.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
                     [](hw::Status st, const core::Measurement&) { return st == hw::Status::Ok; });
  ASSERT_TRUE(dev.all_enabled()) << dev.describe() << "; cause: " << dev.fault_cause();
  std::printf("setup: enabled after %.0f ms (%lld cycles)\n", core::ns_to_s(core::mono_ns() - t_setup) * 1e3,
              static_cast<long long>(s.cycles));

  // 2. 5 s of 1 kHz SYNC: a 0.5 Hz sine on both joints, positions both ways every cycle
  const CanCounters c0 = dev.counters();
  const auto tp0 = dev.node(0).counters().tpdo1, tp1 = dev.node(1).counters().tpdo1;
  double prev_cmd = 0.0, max_err = 0.0;
  int flows = 0;
  double last_pos = NAN;
  s = loop(dev, 5.0,
           [&](double t, hw::Status, const core::Measurement& m) {
             core::Command c;
             c.position_mode = true;
             c.position_ref << 0.2 * std::sin(2 * M_PI * 0.5 * t), -0.1 * std::sin(2 * M_PI * 0.5 * t), 0.0;
             s.max_step_rad = std::max(s.max_step_rad, std::abs(c.position_ref(0) - prev_cmd));
             prev_cmd = c.position_ref(0);
             if (t > 1.0) max_err = std::max(max_err, std::abs(m.position(0) - c.position_ref(0)));
             if (m.position(0) != last_pos) ++flows;
             last_pos = m.position(0);
             return c;
           },
           [](hw::Status, const core::Measurement&) { return false; });
  // Drain: 150 ms of read() only (no new SYNC), so every answer to a SYNC sent is in the counters.
  // Shorter than the drives' RPDO deadline (the heartbeat timeout, 200 ms): without RPDOs for longer
  // they would take this master for dead and fault (EMCY 0x8250).
  {
    core::Measurement md;
    for (const std::int64_t t_end = core::mono_ns() + 150'000'000; core::mono_ns() < t_end;) {
      dev.read(md);
      ::usleep(1000);
    }
  }
  const CanCounters c1 = dev.counters();
  const auto syncs = c1.syncs - c0.syncs;
  const auto tpdo_a = dev.node(0).counters().tpdo1 - tp0, tpdo_b = dev.node(1).counters().tpdo1 - tp1;
  std::printf("run 5 s: cycles %lld overruns %lld (%.1f %%) not-ok %lld syncs %llu tpdo1 %llu/%llu "
              "pdo_missing %llu pdo_late %llu faults %llu rx %llu tx %llu tx_failed %llu, position changed in %d cycles, "
              "|pos err| max after 1 s %.3f rad\n",
              static_cast<long long>(s.cycles), static_cast<long long>(s.overruns), 100.0 * s.overruns / s.cycles,
              static_cast<long long>(s.not_ok), static_cast<unsigned long long>(syncs),
              static_cast<unsigned long long>(tpdo_a), static_cast<unsigned long long>(tpdo_b),
              static_cast<unsigned long long>(c1.pdo_missing - c0.pdo_missing),
              static_cast<unsigned long long>(c1.pdo_late - c0.pdo_late),
              static_cast<unsigned long long>(c1.faults - c0.faults), static_cast<unsigned long long>(c1.rx - c0.rx),
              static_cast<unsigned long long>(c1.tx - c0.tx), static_cast<unsigned long long>(c1.tx_failed - c0.tx_failed),
              flows, max_err);
  EXPECT_TRUE(dev.all_enabled()) << dev.describe() << "; " << dev.fault_cause();
  EXPECT_GT(syncs, 1000u);             // TCG: measured 1473 of 5000 deadlines met (37 % overruns)
  // the drives answer every SYNC: no TPDO lost (+1: the answer to the SYNC sent just before c0)
  EXPECT_GE(tpdo_a, syncs);
  EXPECT_LE(tpdo_a, syncs + 1);
  EXPECT_GE(tpdo_b, syncs);
  EXPECT_LE(tpdo_b, syncs + 1);
  EXPECT_GT(flows, 500);               // the measured position moves with the command (1 count = 1 mrad)
  // A TPDO that missed its SYNC window and came later is late; after the drain none is lost.
  EXPECT_EQ(c1.pdo_missing - c0.pdo_missing, c1.pdo_late - c0.pdo_late) << "TPDOs lost";
  EXPECT_LT(max_err, 0.2);             // and follows it (0.2 rad amplitude; TCG stalls make it lag)

  // 3. kill the drive process -> heartbeat loss -> Fault within 3 heartbeat periods
  drive->stop(SIGKILL);
  const std::int64_t killed = core::mono_ns();
  s = loop(dev, 2.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
           [&](hw::Status st, const core::Measurement&) {
             return st == hw::Status::Fault && contains(dev.fault_cause(), "heartbeat lost node");
           });
  const double detect_ms = core::ns_to_s(core::mono_ns() - killed) * 1e3;
  std::printf("kill: Fault after %.1f ms (heartbeat 100 ms, timeout 200 ms): %s\n", detect_ms, dev.fault_cause().c_str());
  EXPECT_TRUE(contains(dev.fault_cause(), "heartbeat lost node")) << dev.fault_cause();
  EXPECT_LE(detect_ms, 3 * 100.0);

  // 4. restart -> boot-up -> setup -> operation enabled again
  drive = std::make_unique<Child>(kBin + "/teleop-candrive", candrive_args(), "/tmp/candrive2.log");
  const std::int64_t restarted = core::mono_ns();
  s = loop(dev, 10.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
           [](hw::Status st, const core::Measurement&) { return st == hw::Status::Ok; });
  std::printf("restart: Ok after %.0f ms\n", core::ns_to_s(core::mono_ns() - restarted) * 1e3);
  EXPECT_TRUE(dev.all_enabled()) << dev.describe() << "; " << dev.fault_cause();
  EXPECT_GE(dev.node(0).counters().enabled_count, 2u);  // more if TCG stalls flapped it
  drive->stop(SIGTERM);

  // 5. injected EMCY on node 2 -> Fault with the code; fault reset brings it back
  const auto resets0 = dev.node(1).counters().fault_resets;
  drive = std::make_unique<Child>(kBin + "/teleop-candrive",
                                  candrive_args({"--fault-node", "2", "--emcy-at", "1.5", "--emcy-code", "0x2310"}),
                                  "/tmp/candrive3.log");
  s = loop(dev, 10.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
           [&](hw::Status st, const core::Measurement&) { return st == hw::Status::Fault && contains(dev.fault_cause(), "EMCY"); });
  std::printf("emcy: %s\n", dev.fault_cause().c_str());
  bool emcy = false;
  for (const auto& e : dev.faults()) emcy |= contains(e.cause, "EMCY node 2 code 0x2310 (continuous over-current)");
  EXPECT_TRUE(emcy) << dev.fault_cause();
  s = loop(dev, 10.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
           [](hw::Status st, const core::Measurement&) { return st == hw::Status::Ok; });
  EXPECT_TRUE(dev.all_enabled()) << dev.describe();
  EXPECT_GT(dev.node(1).counters().fault_resets, resets0);  // the fault reset that cleared it
  EXPECT_EQ(drive->stop(SIGTERM), 0);  // candrive exits 0 on SIGTERM
}

TEST(SystemCan, CandumpCapturesExactlyTheAdaptersFrames) {
  const std::string log = "/tmp/candump-adapter.log";
  // candump above everything else (SCHED_FIFO 90) with a large receive buffer: starved, it drops frames
  Child dump("/usr/bin/chrt", {"-f", "90", "/usr/bin/candump", "-r", "4194304", "-L", kIf}, log);
  // candump bound before the first frame: under TCG its start (exec over 9p) can take longer than
  // any fixed sleep, so probe until it shows a frame of ours (0x7FF: no CANopen object here).
  {
    SocketCan probe(kIf, {});
    Frame f;
    f.id = 0x7FF;
    f.len = 0;
    bool bound = false;
    for (int i = 0; i < 100 && !bound; ++i) {  // <= 5 s
      probe.send(f);
      ::usleep(50'000);
      std::ifstream in(log);
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      bound = text.find("7FF#") != std::string::npos;
    }
    ASSERT_TRUE(bound) << "candump did not capture a probe frame within 5 s";
  }
  Child drive(kBin + "/teleop-candrive", candrive_args(), "/tmp/candrive4.log");
  auto rec = std::make_unique<Recording>(std::make_unique<SocketCan>(kIf, filters_for_nodes({1, 2}, true)));
  Recording* r = rec.get();
  CanDevice dev(two_joints(), std::move(rec));
  loop(dev, 10.0, [](double, hw::Status, const core::Measurement&) { return hold(); },
       [](hw::Status st, const core::Measurement&) { return st == hw::Status::Ok; });
  ASSERT_TRUE(dev.all_enabled());
  loop(dev, 0.2, [](double, hw::Status, const core::Measurement&) {
    core::Command c;
    c.position_mode = true;
    c.position_ref << 0.001, -0.002, 0.0;
    return c; }, [](hw::Status, const core::Measurement&) { return false; });
  ::usleep(200'000);
  dump.stop(SIGINT);
  drive.stop(SIGTERM);
  // candump -L lines: "(1700000000.123456) vcan0 601#4000100000000000"
  std::ifstream in(log);
  std::vector<std::string> captured;
  std::string ts, ifn, frame;
  while (in >> ts >> ifn >> frame) captured.push_back(frame);
  std::vector<std::string> sent;
  for (const auto& f : r->sent) sent.push_back(to_candump(f));
  ASSERT_GT(sent.size(), 100u);
  // every adapter frame appears in the capture, in the same order (drive frames interleave)
  std::size_t j = 0, matched = 0;
  for (const auto& s : sent) {
    while (j < captured.size() && captured[j] != s) ++j;
    if (j == captured.size()) break;
    ++matched;
    ++j;
  }
  EXPECT_EQ(matched, sent.size()) << "first unmatched: " << (matched < sent.size() ? sent[matched] : "");
  // and decode to the expected CANopen objects
  auto has = [&](const std::string& s) { return std::find(captured.begin(), captured.end(), s) != captured.end(); };
  EXPECT_TRUE(has("000#8201"));              // NMT reset communication node 1
  EXPECT_TRUE(has("601#4000100000000000"));  // SDO upload 0x1000 (device type)
  EXPECT_TRUE(has("581#4300100092010200"));  // ... answered by the drive: 0x00020192
  EXPECT_TRUE(has("602#2B17100064000000"));  // heartbeat 100 ms
  EXPECT_TRUE(has("601#2F60600008000000"));  // mode of operation 8 (CSP)
  EXPECT_TRUE(has("601#2300160220007A60"));  // RPDO1 entry 2 = 0x607A target position, 32 bit
  EXPECT_TRUE(has("000#0101"));              // NMT start node 1
  EXPECT_TRUE(has("080#"));                  // SYNC
  EXPECT_TRUE(has("201#0F0001000000"));      // RPDO1: enable operation, target 1 count
  EXPECT_TRUE(has("202#0F00FEFFFFFF"));      // RPDO1: enable operation, target -2 counts
  std::printf("candump: %zu frames captured, %zu sent by the adapter, all matched in order\n", captured.size(), sent.size());
}

TEST(SystemCan, FramesFromCansendAreAcceptedLikeADrives) {
  auto p = two_joints();
  CanDevice dev(p);
  core::Measurement m;
  for (int i = 0; i < 20; ++i) {
    dev.read(m);
    ::usleep(1000);
  }
  auto send_and_read = [&](const std::string& frame) {
    EXPECT_EQ(run("cansend " + kIf + " " + frame), 0) << frame;
    for (int i = 0; i < 50; ++i) {
      dev.read(m);
      ::usleep(2000);
    }
  };
  const CanCounters c0 = dev.counters();
  send_and_read("701#05");                  // heartbeat node 1: operational
  EXPECT_EQ(dev.node(0).counters().heartbeats, 1u);
  ASSERT_TRUE(dev.node(0).nmt_state().has_value());
  EXPECT_EQ(*dev.node(0).nmt_state(), NmtState::Operational);
  send_and_read("000#0100");                // NMT start all nodes (another master)
  EXPECT_EQ(dev.counters().rx_nmt, c0.rx_nmt + 1);
  send_and_read("181#2700E80300006400");   // TPDO1 node 1: statusword 0x0027, 1000 counts, 100 ‰
  EXPECT_DOUBLE_EQ(m.position(0), 1.0);     // 1000 counts / 1000 counts/rad
  EXPECT_DOUBLE_EQ(m.effort(0), 0.2);       // 100 ‰ of 2 N·m
  EXPECT_EQ(dev.node(0).drive_state(), cia402::State::OperationEnabled);
  send_and_read("282#30750000");            // TPDO2 node 2: 30000 counts/s
  EXPECT_DOUBLE_EQ(m.velocity(1), 30.0);
  const auto rej = dev.counters().rx_rejected;
  send_and_read("181#2700");                // truncated TPDO1: rejected, position unchanged
  EXPECT_EQ(dev.counters().rx_rejected, rej + 1);
  EXPECT_DOUBLE_EQ(m.position(0), 1.0);
  send_and_read("185#2700E8030000");        // a node the adapter does not drive: not received (filter)
  EXPECT_EQ(dev.counters().rx_unknown_node, 0u);
}

TEST(SystemCan, RandomFramesOnTheBusAreCountedAndRejected) {
  CanDevice dev(two_joints());
  SocketCan tx(kIf);
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 8), id(0, 0x7FF);
  std::uint64_t pass_filter = 0, sent = 0;
  core::Measurement m;
  const CanCounters c0 = dev.counters();
  for (int i = 0; i < 100000; ++i) {
    Frame f;
    f.id = static_cast<std::uint32_t>(id(rng));
    if (i % 2 == 0) f.id = (f.id & 0x780) | static_cast<std::uint32_t>(1 + (i / 2) % 2);  // half for our nodes
    f.len = static_cast<std::uint8_t>(len(rng));
    for (auto& b : f.data) b = static_cast<std::uint8_t>(byte(rng));
    IoStatus s;
    int tries = 0;
    while ((s = tx.send(f)) == IoStatus::WouldBlock && tries++ < 1000) dev.service();
    ASSERT_EQ(s, IoStatus::Ok);
    ++sent;
    const int node = static_cast<int>(f.id & 0x7F);
    if (node == 1 || node == 2 || f.id == 0x000 || f.id == 0x080) ++pass_filter;
    if (i % 64 == 0) dev.service();  // drain well before the socket's receive buffer fills
  }
  // Drain until every frame the kernel filter let through is accounted for (received or counted as
  // dropped by the kernel), bounded by 5 s: under TCG the last frames' softirq delivery can lag the
  // send loop by tens of ms (a fixed 50 ms drain once left 54 of 50860 unread).
  const auto seen = [&] {
    const CanCounters& k = dev.counters();
    return (k.rx - c0.rx) + (k.rx_kernel_dropped - c0.rx_kernel_dropped);
  };
  for (int i = 0; i < 5000 && seen() < pass_filter; ++i) {
    dev.service();
    ::usleep(1000);
  }
  for (int i = 0; i < 20; ++i) {  // and 20 ms more: a frame beyond the expected count would show here
    dev.service();
    ::usleep(1000);
  }
  const CanCounters& c = dev.counters();
  const auto rx = c.rx - c0.rx;
  std::printf("random frames: sent %llu, %llu pass the node filters, adapter received %llu (accepted %llu, rejected %llu)\n",
              static_cast<unsigned long long>(sent), static_cast<unsigned long long>(pass_filter),
              static_cast<unsigned long long>(rx), static_cast<unsigned long long>(c.rx_accepted - c0.rx_accepted),
              static_cast<unsigned long long>(c.rx_rejected - c0.rx_rejected));
  std::printf("random frames: kernel dropped %llu (receive queue full)\n", static_cast<unsigned long long>(c.rx_kernel_dropped - c0.rx_kernel_dropped));
  EXPECT_EQ(rx + (c.rx_kernel_dropped - c0.rx_kernel_dropped), pass_filter);  // the kernel filter let through exactly these
  EXPECT_EQ(c.rx - c0.rx, (c.rx_accepted - c0.rx_accepted) + (c.rx_rejected - c0.rx_rejected) +
                              (c.error_frames - c0.error_frames));
  EXPECT_GT(c.rx_rejected - c0.rx_rejected, pass_filter / 2);
}
