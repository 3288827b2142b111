// Node::cycle: sample validation by cause, RTT from the echo fields, and the safety state machine
// (idle -> engaged -> safe -> engaged), with a scripted device and a trivial controller.
#include "teleop/node/node.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/hw/sim_device.hpp"

namespace teleop::node {
namespace {

constexpr std::uint64_t kSession = 42;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 10'000 * kMs;  // monotonic stamps > 0, as on a real clock

/// effort = remote position - local position when the remote view is valid; counts resets and
/// remembers the last view, so tests see exactly what the node handed the scheme.
class Follow : public control::Controller {
 public:
  explicit Follow(int* resets, core::RemoteView* last) : resets_(resets), last_(last) {}
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double) override {
    *last_ = remote;
    core::Command c;
    if (remote.valid) c.effort = remote.position - local.position;
    return c;
  }
  void reset() override { ++*resets_; }

 private:
  int* resets_;
  core::RemoteView* last_;
};

struct Fixture {
  int resets = 0;
  core::RemoteView last_view;
  hw::MockDevice* device = nullptr;  // owned by the node
  std::unique_ptr<Node> node;

  explicit Fixture(NodeParams p = params(), std::vector<hw::Status> status_script = {}) {
    core::Measurement m;
    m.position = core::Vec3(0.1, 0.2, 0.0);
    auto dev = std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{m});
    dev->set_status_script(std::move(status_script));
    device = dev.get();
    node = std::make_unique<Node>(p, std::move(dev), std::make_unique<Follow>(&resets, &last_view));
  }
  static NodeParams params() {
    NodeParams p;
    p.role = Role::Slave;
    p.session_id = kSession;
    p.rate_hz = 1000;
    p.watchdog.stale_timeout_s = 0.05;
    p.validator.max_age_s = 2.0;
    return p;
  }
  core::StateMsg cycle(std::int64_t now, const std::vector<core::StateMsg>& in = {}) {
    return node->cycle(now, now, in, now);
  }
};

core::StateMsg sample(std::uint64_t seq, std::int64_t sent_ns, double x = 0.5) {
  core::StateMsg m;
  m.hdr.seq = seq;
  m.hdr.session_id = kSession;
  m.hdr.t_mono_ns = sent_ns;
  m.position = {x, 0.2, 0.0};  // y and z where the mock device is: only x differs
  return m;
}

TEST(Node, RejectsBadSamplesAndCountsThemByCause) {
  Fixture f;
  auto wrong_session = sample(1, kT0);
  wrong_session.hdr.session_id = kSession + 1;
  auto nan = sample(2, kT0);
  nan.velocity[1] = NAN;
  auto inf_energy = sample(3, kT0);
  inf_energy.energy_J = INFINITY;
  auto huge = sample(4, kT0, 1e6);  // above max_abs_value (1e3)
  f.cycle(kT0, {wrong_session, nan, inf_energy, huge});
  EXPECT_EQ(f.node->rejected(Reject::WrongSession), 1u);
  EXPECT_EQ(f.node->rejected(Reject::NotFinite), 2u);
  EXPECT_EQ(f.node->rejected(Reject::OutOfRange), 1u);
  EXPECT_EQ(f.node->accepted(), 0u);
  EXPECT_EQ(f.node->state(), NodeState::Idle) << "nothing valid arrived: no engagement";

  // A valid sample, then a repeat and an older sequence number.
  f.cycle(kT0 + 1 * kMs, {sample(10, kT0 + 1 * kMs)});
  f.cycle(kT0 + 2 * kMs, {sample(10, kT0 + 2 * kMs), sample(9, kT0 + 2 * kMs)});
  EXPECT_EQ(f.node->rejected(Reject::OldSequence), 2u);
  EXPECT_EQ(f.node->accepted(), 1u);
  EXPECT_EQ(f.node->last_seq(), 10u);

  // Sent 3 s before it arrives: older than max_sample_age_s (2 s) on the shared clock.
  const std::int64_t now = kT0 + 3000 * kMs;
  f.cycle(now, {sample(11, now - 3000 * kMs)});
  EXPECT_EQ(f.node->rejected(Reject::TooOld), 1u);
  EXPECT_EQ(f.node->accepted(), 1u);
  EXPECT_EQ(f.node->last_seq(), 10u) << "a rejected sample does not replace the remote view";
}

TEST(Node, TooOldIsNotJudgedWithoutASharedClock) {
  NodeParams p = Fixture::params();
  p.same_host_clock = false;  // two hosts: the sender's stamp is on another clock
  Fixture f(p);
  f.cycle(kT0, {sample(1, kT0 - 3000 * kMs)});
  EXPECT_EQ(f.node->rejected(Reject::TooOld), 0u);
  EXPECT_EQ(f.node->accepted(), 1u);
  EXPECT_TRUE(f.node->one_way_ms().empty()) << "one-way delay needs one clock";
}

TEST(Node, EchoFieldsGiveTheRoundTripWithoutClockSync) {
  // Master's clock and slave's clock differ by an arbitrary offset: the RTT must not see it.
  NodeParams mp = Fixture::params();
  mp.role = Role::Master;
  mp.same_host_clock = false;
  NodeParams sp = mp;
  sp.role = Role::Slave;
  Fixture master(mp), slave(sp);
  const std::int64_t offset = 777 * kMs;  // slave clock = master clock + offset

  const core::StateMsg m1 = master.cycle(kT0);  // master seq 1 at T0
  EXPECT_EQ(m1.hdr.seq, 1u);
  EXPECT_EQ(m1.hdr.echo_seq, 0u) << "nothing received yet: nothing to echo";
  // Arrives at the slave 100 ms later; the slave holds it 5 ms before its next send.
  slave.node->cycle(kT0 + offset + 100 * kMs, kT0, std::vector<core::StateMsg>{m1}, kT0 + offset + 100 * kMs);
  const core::StateMsg s1 =
      slave.node->cycle(kT0 + offset + 105 * kMs, kT0, std::span<const core::StateMsg>{}, kT0 + offset + 105 * kMs);
  EXPECT_EQ(s1.hdr.echo_seq, 1u);
  EXPECT_EQ(s1.hdr.echo_t_mono_ns, kT0);
  EXPECT_EQ(s1.hdr.echo_hold_ns, 5 * kMs);
  // Back at the master 95 ms later: RTT = 100 + 95 ms, the 5 ms hold excluded.
  master.node->cycle(kT0 + 200 * kMs, kT0, std::vector<core::StateMsg>{s1}, kT0 + 200 * kMs);
  ASSERT_EQ(master.node->rtt_ms().size(), 1u);
  EXPECT_NEAR(master.node->rtt_ms()[0], 195.0, 1e-9);
  EXPECT_NEAR(master.node->last_row()[static_cast<std::size_t>(24)], 195.0, 1e-9) << Node::columns()[24];
}

TEST(Node, OneWayDelayOnASharedClock) {
  Fixture f;
  f.cycle(kT0 + 30 * kMs, {sample(1, kT0)});
  ASSERT_EQ(f.node->one_way_ms().size(), 1u);
  EXPECT_NEAR(f.node->one_way_ms()[0], 30.0, 1e-9);
}

NodeParams master_params() {
  NodeParams p = Fixture::params();
  p.role = Role::Master;  // the master has nothing to align: aligning -> engaged the next cycle
  return p;
}

TEST(Node, MasterEngagesOnFirstValidSampleGoesSafeWhenStaleAndReEngages) {
  Fixture f(master_params());
  // Idle: no remote yet, controller not stepped, zero command.
  f.cycle(kT0);
  EXPECT_EQ(f.node->state(), NodeState::Idle);
  EXPECT_EQ(f.device->commands().back().effort, core::Vec3::Zero());

  // First valid sample: idle -> aligning, then engaged on the next cycle with a valid link; the
  // controller is reset on the way (no integrator state from before) and fed the sample.
  f.cycle(kT0 + 1 * kMs, {sample(1, kT0 + 1 * kMs, 0.5)});
  EXPECT_EQ(f.node->state(), NodeState::Aligning);
  f.cycle(kT0 + 2 * kMs, {sample(2, kT0 + 2 * kMs, 0.5)});
  ASSERT_EQ(f.node->state(), NodeState::Engaged);
  const int resets_engaged = f.resets;
  EXPECT_GE(resets_engaged, 1);
  EXPECT_TRUE(f.last_view.valid);
  EXPECT_DOUBLE_EQ(f.last_view.position[0], 0.5);
  EXPECT_NEAR(f.device->commands().back().effort[0], 0.5 - 0.1, 1e-12);
  EXPECT_TRUE(f.node->faults().empty());

  // No valid sample for up to stale_timeout_s (50 ms): still engaged; just beyond it: safe.
  const std::int64_t t = kT0 + 2 * kMs;
  for (int i = 1; i <= 50; ++i) f.cycle(t + i * kMs);
  EXPECT_EQ(f.node->state(), NodeState::Engaged);
  f.cycle(t + 51 * kMs);
  EXPECT_EQ(f.node->state(), NodeState::Safe);
  EXPECT_EQ(f.device->commands().back().effort, core::Vec3::Zero()) << "master in safe: zero force";
  ASSERT_EQ(f.node->faults().size(), 1u);
  EXPECT_NE(f.node->faults()[0].cause.find("engaged->safe"), std::string::npos) << f.node->faults()[0].cause;
  EXPECT_NEAR(f.node->faults()[0].t_s, 0.053, 1e-9) << "time since the node's first cycle";

  // Fresh samples: re-aligned and re-engaged, the controller reset again (no integrator kick).
  f.cycle(t + 60 * kMs, {sample(3, t + 60 * kMs, 0.3)});
  f.cycle(t + 61 * kMs, {sample(4, t + 61 * kMs, 0.3)});
  EXPECT_EQ(f.node->state(), NodeState::Engaged);
  EXPECT_GT(f.resets, resets_engaged);
  EXPECT_NEAR(f.device->commands().back().effort[0], 0.3 - 0.1, 1e-12);
  EXPECT_EQ(f.node->faults().size(), 1u) << "re-engagement is not a fault";

  // The outgoing sample says engaged.
  const core::StateMsg out = f.cycle(t + 62 * kMs, {sample(5, t + 62 * kMs)});
  EXPECT_EQ(out.node_state, static_cast<std::uint32_t>(NodeState::Engaged));
  EXPECT_EQ(out.flags & core::kFlagEngaged, core::kFlagEngaged);
  EXPECT_EQ(out.hdr.session_id, kSession);
}

TEST(Node, SlaveAlignsWithoutAJumpBeforeEngaging) {
  // Slave at 0.1, master at 0.5: while aligning the controller sees a reference that starts at
  // the slave's own position and moves at the aligner's bounded speed, not the master's 0.5.
  NodeParams p = Fixture::params();
  p.aligner.max_speed = core::Vec3::Constant(1.0);  // 1 mm per 1 ms cycle
  Fixture f(p);
  f.cycle(kT0, {sample(1, kT0, 0.5)});
  EXPECT_EQ(f.node->state(), NodeState::Aligning);
  for (int k = 1; k <= 5; ++k) f.cycle(kT0 + k * kMs, {sample(1 + static_cast<std::uint64_t>(k), kT0 + k * kMs, 0.5)});
  EXPECT_EQ(f.node->state(), NodeState::Aligning) << "the mock slave never moves: never aligned with 0.5";
  EXPECT_LT(f.last_view.position[0], 0.1 + 0.0075) << "reference moved at most ~1 mm/cycle";
  EXPECT_LT(std::abs(f.device->commands().back().effort[0]), 0.0075) << "no jump to the master's position";
  // A master where the slave is: aligned, then engaged.
  for (int k = 6; k <= 500 && f.node->state() != NodeState::Engaged; ++k) {
    f.cycle(kT0 + k * kMs, {sample(1 + static_cast<std::uint64_t>(k), kT0 + k * kMs, 0.1)});
  }
  EXPECT_EQ(f.node->state(), NodeState::Engaged);
}

TEST(Node, DeviceErrorFaultsThenRecoversThroughSafe) {
  // read() number 3 times out.
  Fixture f(master_params(), {hw::Status::Ok, hw::Status::Ok, hw::Status::Ok, hw::Status::Timeout});
  for (int k = 0; k < 3; ++k) f.cycle(kT0 + k * kMs, {sample(1 + static_cast<std::uint64_t>(k), kT0 + k * kMs)});
  EXPECT_EQ(f.node->state(), NodeState::Engaged);
  f.cycle(kT0 + 3 * kMs, {sample(4, kT0 + 3 * kMs)});
  EXPECT_EQ(f.node->state(), NodeState::Fault);
  EXPECT_EQ(f.node->device_errors(), 1u);
  EXPECT_EQ(f.device->commands().back().effort, core::Vec3::Zero());
  // Device back: fault -> safe -> aligning, then engaged.
  for (int k = 4; k < 7; ++k) f.cycle(kT0 + k * kMs, {sample(1 + static_cast<std::uint64_t>(k), kT0 + k * kMs)});
  EXPECT_EQ(f.node->state(), NodeState::Engaged);
  ASSERT_GE(f.node->faults().size(), 2u);
  EXPECT_NE(f.node->faults()[0].cause.find("fault"), std::string::npos) << f.node->faults()[0].cause;
  EXPECT_NE(f.node->faults()[1].cause.find("fault->safe"), std::string::npos) << f.node->faults()[1].cause;
}

TEST(Node, ForceSafeIsLoggedWithItsCause) {
  Fixture f;
  f.cycle(kT0, {sample(1, kT0)});
  f.node->estop(kT0 + 1 * kMs, "e-stop button");
  EXPECT_EQ(f.node->state(), NodeState::Safe);
  ASSERT_EQ(f.node->faults().size(), 1u);
  EXPECT_NE(f.node->faults()[0].cause.find("e-stop button"), std::string::npos) << f.node->faults()[0].cause;
}

TEST(Node, LogRowMatchesColumnsAndSequenceCounts) {
  Fixture f;
  const auto o1 = f.cycle(kT0);
  const auto o2 = f.cycle(kT0 + kMs);
  EXPECT_EQ(o1.hdr.seq + 1, o2.hdr.seq);
  EXPECT_EQ(f.node->last_row().size(), Node::columns().size());
  EXPECT_DOUBLE_EQ(f.node->last_row()[0], 0.001) << "t_s from the first cycle";
  EXPECT_EQ(f.node->cycles(), 2u);
  EXPECT_NEAR(f.device->advanced_s(), 0.002, 1e-12) << "the device advances one period per cycle";
}

TEST(Node, ConstructorValidatesParams) {
  NodeParams p = Fixture::params();
  p.watchdog.stale_timeout_s = 0;
  auto mk = [&] {
    int r = 0;
    core::RemoteView v;
    return Node(p, std::make_unique<hw::MockDevice>(std::vector<core::Measurement>{core::Measurement{}}),
                std::make_unique<Follow>(&r, &v));
  };
  EXPECT_THROW(mk(), core::ParamError);
  p = Fixture::params();
  p.rate_hz = -1;
  EXPECT_THROW(mk(), core::ParamError);
}

}  // namespace
}  // namespace teleop::node

namespace teleop::node {
namespace {

// dds.phase_lock's master: publish() sends before the step; the cycle() after it uses the same
// device reading, returns the same sample and numbers it once, and steps with the reply that
// arrived in between.
TEST(Node, PublishThenCycleIsOneCycleWithTheSampleSentFirst) {
  Fixture f;
  f.cycle(kT0);  // a plain cycle first: seq 1
  const std::int64_t reads_before = f.device->reads();
  const core::StateMsg sent = f.node->publish(kT0 + kMs, kT0 + kMs);
  EXPECT_EQ(sent.hdr.seq, 2U);
  EXPECT_EQ(sent.hdr.t_mono_ns, kT0 + kMs);
  EXPECT_EQ(f.device->reads(), reads_before + 1);
  auto reply = sample(1, kT0 + kMs + 100'000);
  reply.hdr.echo_seq = sent.hdr.seq;
  reply.hdr.echo_t_mono_ns = sent.hdr.t_mono_ns;
  const core::StateMsg out = f.node->cycle(kT0 + kMs + 200'000, kT0 + kMs + 200'000, {&reply, 1}, kT0 + kMs + 200'000);
  EXPECT_EQ(f.device->reads(), reads_before + 1) << "the cycle reuses publish()'s reading";
  EXPECT_EQ(out.hdr.seq, sent.hdr.seq);
  EXPECT_EQ(out.hdr.t_mono_ns, sent.hdr.t_mono_ns);
  EXPECT_EQ(f.node->cycles(), 2U);
  EXPECT_EQ(f.node->last_seq(), 1U);  // the reply was accepted in this cycle
  ASSERT_FALSE(f.node->rtt_ms().empty());
  EXPECT_NEAR(f.node->rtt_ms().back(), 0.2, 1e-9);  // used 0.2 ms after its own sample was stamped
  const core::StateMsg next = f.cycle(kT0 + 2 * kMs);  // back to plain cycles: numbered on
  EXPECT_EQ(next.hdr.seq, 3U);
}

}  // namespace
}  // namespace teleop::node
