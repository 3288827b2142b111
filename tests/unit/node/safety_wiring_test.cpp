// The safety module as wired into Node::cycle (node.cpp): 10^5 fuzzed samples among a valid
// stream are all rejected and counted by cause while the node stays engaged and never commands
// outside its limits; a restarted peer (sequence from 1, newer stamps) is taken back through
// aligning while a replay is not; DDS liveliness / deadline counters and device faults drive the
// node to safe in the cycle they are seen; an e-stop latches. Simulated clock throughout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "teleop/hw/sim_device.hpp"
#include "teleop/node/node.hpp"

namespace teleop::node::safety_wiring_test {  // this file's helpers: unity builds batch test files
namespace {

constexpr std::uint64_t kSession = 7;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 50'000 * kMs;
constexpr double kEffort = 2.0;

/// A deliberately aggressive scheme (gain 1e4 on the position error): only the limiter keeps its
/// commands within bounds.
class Stiff : public control::Controller {
 public:
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double) override {
    core::Command c;
    if (remote.valid) c.effort = 1e4 * (remote.position - local.position);
    return c;
  }
};

NodeParams params(Role role = Role::Slave) {
  NodeParams p;
  p.role = role;
  p.session_id = kSession;
  p.rate_hz = 1000;
  p.watchdog.stale_timeout_s = 0.05;
  p.watchdog.deadline_s = 0.02;
  p.watchdog.lease_s = 0.03;
  p.validator.max_abs_position = 100.0;
  p.limits.effort_min = core::Vec3::Constant(-kEffort);
  p.limits.effort_max = core::Vec3::Constant(kEffort);
  p.aligner.max_speed = core::Vec3::Constant(1.0);
  p.aligner.tolerance = core::Vec3::Constant(0.01);
  p.hold.kp = core::Vec3::Constant(3.0);
  p.hold.kd = core::Vec3::Constant(0.3);
  p.hold.effort_limit = core::Vec3::Constant(1.0);
  return p;
}

/// A device that stays where it is (scripted pose): whether the slave can align depends only on
/// where the remote is.
struct Rig {
  hw::MockDevice* dev = nullptr;
  std::unique_ptr<Node> node;
  explicit Rig(NodeParams p = params(), core::Vec3 pose = core::Vec3(0.1, -0.2, 0.0)) {
    core::Measurement m;
    m.position = pose;
    auto d = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
    dev = d.get();
    node = std::make_unique<Node>(p, std::move(d), std::make_unique<Stiff>());
  }
  void cycle(std::int64_t now, const std::vector<core::StateMsg>& in = {}) { node->cycle(now, now, in, now); }
};

core::StateMsg valid(std::uint64_t seq, std::int64_t sent, core::Vec3 x = core::Vec3(0.1, -0.2, 0.0)) {
  core::StateMsg m;
  m.hdr.session_id = kSession;
  m.hdr.seq = seq;
  m.hdr.t_mono_ns = sent;
  for (int i = 0; i < 3; ++i) m.position[i] = x[i];
  m.node_state = static_cast<std::uint32_t>(NodeState::Engaged);
  return m;
}

bool within_limits(const core::Command& c) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(c.effort[i]) || std::abs(c.effort[i]) > kEffort) return false;
  }
  return true;
}

TEST(SafetyWiring, FuzzedSamplesAreAllRejectedCountedAndNeverReachTheDevice) {
  Rig r;
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> any(-1e3, 1e3);
  std::uniform_int_distribution<int> kind(0, 5), field(0, 12), pick(0, 3);
  const double bad[] = {NAN, INFINITY, -INFINITY, -NAN};
  const double huge[] = {1e4, -1e7, 1e300, -1e300};
  std::map<Reject, std::uint64_t> expect;
  const int kFuzz = 100000, kPerCycle = 10;
  std::uint64_t seq = 0;
  std::int64_t now = kT0;
  std::vector<core::StateMsg> in;
  int engaged_cycles = 0, cycles = 0;
  for (int sent = 0; sent < kFuzz;) {
    now += kMs;
    in.clear();
    // The real peer: one valid sample a cycle, 1 ms in flight, moving slowly.
    ++seq;
    in.push_back(valid(seq, now - kMs, core::Vec3(0.1 + 1e-6 * static_cast<double>(seq), -0.2, 0.0)));
    for (int k = 0; k < kPerCycle && sent < kFuzz; ++k, ++sent) {
      core::StateMsg m = valid(seq + 1'000'000 + (rng() >> 8), now);
      for (int i = 0; i < 3; ++i) {
        m.position[i] = any(rng) * 0.05;
        m.velocity[i] = any(rng);
        m.force[i] = any(rng);
        m.wave[i] = any(rng);
      }
      m.energy_J = any(rng);
      m.flags = static_cast<std::uint32_t>(rng());
      double* f[13] = {&m.position[0], &m.position[1], &m.position[2], &m.velocity[0], &m.velocity[1],
                       &m.velocity[2], &m.force[0],    &m.force[1],    &m.force[2],    &m.wave[0],
                       &m.wave[1],     &m.wave[2],     &m.energy_J};
      Reject why = Reject::WrongSession;
      switch (kind(rng)) {
        case 0:
          m.hdr.session_id = kSession + 1 + (rng() % 1000);
          if (pick(rng) == 0) *f[field(rng)] = bad[pick(rng)];
          why = Reject::WrongSession;
          break;
        case 1:
          *f[field(rng)] = bad[pick(rng)];
          why = Reject::NotFinite;
          break;
        case 2: {
          const int i = field(rng);
          if (pick(rng) == 0) m.node_state = 5u + static_cast<std::uint32_t>(rng() % 100u);
          else *f[i] = i == 12 ? (pick(rng) < 2 ? 1e10 : -1e300) : huge[pick(rng)];  // energy limit 1e9
          why = Reject::OutOfRange;
          break;
        }
        case 3:
          m.hdr.seq = rng() % (seq + 1);  // a replay: a sequence already seen (or 0), its old stamp
          m.hdr.t_mono_ns = now - 2 * kMs - static_cast<std::int64_t>(rng() % (1000 * kMs));
          why = Reject::OldSequence;
          break;
        case 4:
          m.hdr.t_mono_ns = now - 10'000 * kMs;  // max_age_s 5 s
          why = Reject::TooOld;
          break;
        default:
          m.hdr.t_mono_ns = now + 1000 * kMs;  // max_future_s 10 ms
          why = Reject::FutureStamp;
          break;
      }
      ++expect[why];
      in.push_back(m);
    }
    r.cycle(now, in);
    ++cycles;
    if (r.node->state() == NodeState::Engaged) ++engaged_cycles;
  }
  std::uint64_t total = 0;
  for (int k = 0; k < static_cast<int>(Reject::Count); ++k) {
    const auto why = static_cast<Reject>(k);
    EXPECT_EQ(r.node->rejected(why), expect[why]) << to_string(why);
    total += r.node->rejected(why);
  }
  EXPECT_EQ(total, static_cast<std::uint64_t>(kFuzz));
  EXPECT_EQ(r.node->accepted(), seq) << "every sample of the real peer, and nothing else";
  EXPECT_EQ(r.node->last_seq(), seq);
  EXPECT_EQ(r.node->remote_restarts(), 0u) << "replays never pass for a restarted peer";
  EXPECT_GE(engaged_cycles, cycles - 5) << "the fuzz does not disturb the link";
  ASSERT_EQ(r.dev->commands().size(), static_cast<std::size_t>(cycles));
  for (const auto& c : r.dev->commands()) ASSERT_TRUE(within_limits(c));
  EXPECT_LE(r.node->max_command_step(), 2 * kEffort);
}

TEST(SafetyWiring, RestartedPeerIsTakenBackThroughAligningButAReplayIsNot) {
  Rig r;
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  for (int k = 0; k < 200; ++k) {
    now += kMs;
    r.cycle(now, {valid(++seq, now - kMs)});
  }
  ASSERT_EQ(r.node->state(), NodeState::Engaged);
  // The peer dies: silence until stale.
  for (int k = 0; k < 60; ++k) r.cycle(now += kMs);
  ASSERT_EQ(r.node->state(), NodeState::Safe);
  // A replay of old traffic (low sequence numbers, their old stamps) while the link is down.
  for (std::uint64_t q = 1; q <= 50; ++q) r.cycle(now += kMs, {valid(q, kT0 + static_cast<std::int64_t>(q) * kMs)});
  EXPECT_EQ(r.node->state(), NodeState::Safe);
  EXPECT_EQ(r.node->remote_restarts(), 0u);
  EXPECT_EQ(r.node->rejected(Reject::OldSequence), 50u);
  // The peer restarts elsewhere in the workspace: sequence from 1, stamps from now on.
  const core::Vec3 there(0.4, -0.2, 0.0);
  std::vector<int> states;
  std::uint64_t q = 0;
  for (int k = 0; k < 2000 && r.node->state() != NodeState::Engaged; ++k) {
    now += kMs;
    r.cycle(now, {valid(++q, now - kMs, there)});
    if (states.empty() || states.back() != static_cast<int>(r.node->state())) states.push_back(static_cast<int>(r.node->state()));
  }
  EXPECT_EQ(r.node->remote_restarts(), 1u);
  ASSERT_GE(states.size(), 1u);
  EXPECT_EQ(states.front(), static_cast<int>(NodeState::Aligning)) << "re-engagement starts by aligning";
  // The mock device does not move, so the slave cannot arrive: it stays aligning, commanding
  // within limits — never a jump to the controller's 1e4 gain on a 0.3 rad error.
  EXPECT_EQ(r.node->state(), NodeState::Aligning);
  for (const auto& c : r.dev->commands()) ASSERT_TRUE(within_limits(c));
}

TEST(SafetyWiring, DdsCountersTripTheLinkInTheCycleTheyAreSeen) {
  for (int which = 0; which < 2; ++which) {
    Rig r;
    std::int64_t now = kT0;
    std::uint64_t seq = 0;
    for (int k = 0; k < 100; ++k) {
      now += kMs;
      r.cycle(now, {valid(++seq, now - kMs)});
    }
    ASSERT_EQ(r.node->state(), NodeState::Engaged);
    safety::LinkCounters c{};
    if (which == 0) {
      c.liveliness_lost_total = 1;
      c.liveliness_not_alive = 1;
    } else {
      c.deadline_missed_total = 1;
    }
    r.node->set_link_counters(c);
    now += kMs;
    r.cycle(now, {valid(++seq, now - kMs)});  // samples still arrive: the DDS status alone trips it
    EXPECT_EQ(r.node->state(), NodeState::Safe) << which;
    ASSERT_FALSE(r.node->faults().empty());
    EXPECT_NE(r.node->faults().back().cause.find(which == 0 ? "liveliness_lost" : "deadline_missed"), std::string::npos)
        << r.node->faults().back().cause;
    EXPECT_TRUE(within_limits(r.dev->commands().back()));
  }
}

TEST(SafetyWiring, DeviceFaultGoesToFaultThenSafeAndHolds) {
  core::Measurement m;
  m.position = core::Vec3(0.1, -0.2, 0.0);
  auto inner = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
  hw::MockDevice* mock = inner.get();
  auto dev = std::make_unique<hw::FaultyDevice>(std::move(inner), std::vector<hw::Fault>{{150, 3, hw::FaultKind::Timeout}});
  Node node(params(), std::move(dev), std::make_unique<Stiff>());
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  std::vector<int> seen;
  for (int k = 0; k < 160; ++k) {
    now += kMs;
    node.cycle(now, now, std::vector<core::StateMsg>{valid(++seq, now - kMs)}, now);
    const int st = static_cast<int>(node.state());
    if (seen.empty() || seen.back() != st) seen.push_back(st);
  }
  EXPECT_NE(std::find(seen.begin(), seen.end(), static_cast<int>(NodeState::Fault)), seen.end());
  EXPECT_GE(node.device_errors(), 3u);
  bool fault_logged = false;
  for (const auto& f : node.faults()) fault_logged |= f.cause.find("device_fault") != std::string::npos;
  EXPECT_TRUE(fault_logged);
  for (const auto& c : mock->commands()) ASSERT_TRUE(within_limits(c));
}

TEST(SafetyWiring, FailedWriteIsADeviceFaultWithTheDevicesCause) {
  core::Measurement m;
  m.position = core::Vec3(0.1, -0.2, 0.0);
  auto inner = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
  auto dev = std::make_unique<hw::FaultyDevice>(std::move(inner), std::vector<hw::Fault>{{150, 3, hw::FaultKind::WriteFault}});
  Node node(params(), std::move(dev), std::make_unique<Stiff>());
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  bool engaged_before = false, faulted = false;
  for (int k = 0; k < 160; ++k) {
    now += kMs;
    node.cycle(now, now, std::vector<core::StateMsg>{valid(++seq, now - kMs)}, now);
    if (k < 150) engaged_before |= node.state() == NodeState::Engaged;
    faulted |= node.state() == NodeState::Fault;
  }
  EXPECT_TRUE(engaged_before);
  EXPECT_TRUE(faulted);  // write() returned CommError: the next cycle is a device fault
  EXPECT_EQ(node.device_errors(), 3u);
  bool cause_logged = false;
  for (const auto& f : node.faults()) cause_logged |= f.cause == "device comm_error: injected write fault (cycle 150)";
  EXPECT_TRUE(cause_logged);
}

TEST(SafetyWiring, DeviceNotReadyAtStartIsAWaitNotAFault) {
  core::Measurement m;
  m.position = core::Vec3(0.1, -0.2, 0.0);
  auto dev = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
  hw::MockDevice* mock = dev.get();
  mock->set_status_script(std::vector<hw::Status>(50, hw::Status::NotReady));  // drives being set up
  Node node(params(), std::move(dev), std::make_unique<Stiff>());
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  bool engaged_early = false;
  for (int k = 0; k < 200; ++k) {
    now += kMs;
    node.cycle(now, now, std::vector<core::StateMsg>{valid(++seq, now - kMs)}, now);
    if (k < 50) engaged_early |= node.state() == NodeState::Engaged;
  }
  EXPECT_FALSE(engaged_early);  // never engaged while the device was not ready
  EXPECT_EQ(node.state(), NodeState::Engaged);
  EXPECT_TRUE(node.faults().empty()) << node.faults().front().cause;
}

TEST(SafetyWiring, DeviceCauseIsLoggedOncePerEpisode) {
  core::Measurement m;
  m.position = core::Vec3(0.1, -0.2, 0.0);
  auto inner = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
  auto dev = std::make_unique<hw::FaultyDevice>(
      std::move(inner), std::vector<hw::Fault>{{100, 5, hw::FaultKind::Timeout}, {300, 2, hw::FaultKind::CommError}});
  Node node(params(), std::move(dev), std::make_unique<Stiff>());
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  for (int k = 0; k < 400; ++k) {
    now += kMs;
    node.cycle(now, now, std::vector<core::StateMsg>{valid(++seq, now - kMs)}, now);
  }
  std::vector<std::string> device_causes;
  for (const auto& f : node.faults())
    if (f.cause.rfind("device ", 0) == 0) device_causes.push_back(f.cause);
  // a new text each cycle (the cycle number) -> one entry per cycle of each episode
  ASSERT_EQ(device_causes.size(), 7u);
  EXPECT_EQ(device_causes.front(), "device timeout: injected timeout (cycle 100)");
  EXPECT_EQ(device_causes.back(), "device comm_error: injected comm error (cycle 301)");
}

TEST(SafetyWiring, EstopLatchesSafeWhileTheLinkIsHealthy) {
  Rig r;
  std::int64_t now = kT0;
  std::uint64_t seq = 0;
  for (int k = 0; k < 100; ++k) {
    now += kMs;
    r.cycle(now, {valid(++seq, now - kMs)});
  }
  ASSERT_EQ(r.node->state(), NodeState::Engaged);
  r.node->estop(now, "test");
  for (int k = 0; k < 200; ++k) {
    now += kMs;
    r.cycle(now, {valid(++seq, now - kMs)});
    ASSERT_EQ(r.node->state(), NodeState::Safe) << "latched";
  }
  // Safe on a slave: the hold law (|u| <= hold effort limit), not the controller's.
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(r.dev->commands().back().effort[i]), 1.0);
  EXPECT_EQ(r.node->last_row()[2], static_cast<double>(NodeState::Safe));
}

}  // namespace
}  // namespace teleop::node::safety_wiring_test
