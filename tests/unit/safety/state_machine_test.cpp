#include "teleop/safety/state_machine.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "alloc_probe.hpp"
#include "teleop/core/error.hpp"

using namespace teleop;
using namespace teleop::safety;

namespace {

enum class Ev { RemoteValid, RemoteStale, Aligned, DeviceFault, DeviceOk, Estop, LinkLost, Reset, N };

bool fire(StateMachine& sm, Ev e, double t) {
  switch (e) {
    case Ev::RemoteValid: return sm.remote_valid(t);
    case Ev::RemoteStale: return sm.remote_stale(t);
    case Ev::Aligned: return sm.aligned(t);
    case Ev::DeviceFault: return sm.device_fault(t);
    case Ev::DeviceOk: return sm.device_ok(t);
    case Ev::Estop: return sm.estop(t);
    case Ev::LinkLost: return sm.link_lost(t, LinkLoss::DeadlineMissed);
    case Ev::Reset: return sm.reset(t);
    case Ev::N: break;
  }
  return false;
}

// A machine in state `s` (not latched), reached by legal events only.
StateMachine reach(NodeState s) {
  StateMachine sm;
  switch (s) {
    case NodeState::Idle: break;
    case NodeState::Aligning: sm.remote_valid(0.0); break;
    case NodeState::Engaged: sm.remote_valid(0.0); sm.aligned(0.0); break;
    case NodeState::Fault: sm.device_fault(0.0); break;
    case NodeState::Safe: sm.remote_valid(0.0); sm.remote_stale(0.0); break;
  }
  EXPECT_EQ(sm.state(), s);
  return sm;
}

}  // namespace

TEST(StateMachine, StartsIdleUnlatchedWithAnEmptyLog) {
  StateMachine sm;
  EXPECT_EQ(sm.state(), NodeState::Idle);
  EXPECT_FALSE(sm.estop_latched());
  EXPECT_TRUE(sm.log().empty());
  EXPECT_EQ(sm.transitions(), 0u);
  EXPECT_EQ(sm.log().capacity(), 256u);
}

TEST(StateMachine, NumberingMatchesTheWireFormat) {
  EXPECT_EQ(static_cast<std::uint32_t>(NodeState::Idle), 0u);
  EXPECT_EQ(static_cast<std::uint32_t>(NodeState::Aligning), 1u);
  EXPECT_EQ(static_cast<std::uint32_t>(NodeState::Engaged), 2u);
  EXPECT_EQ(static_cast<std::uint32_t>(NodeState::Fault), 3u);
  EXPECT_EQ(static_cast<std::uint32_t>(NodeState::Safe), 4u);
}

TEST(StateMachine, EngagesOnlyThroughAligningAndLogsEachStep) {
  StateMachine sm;
  EXPECT_FALSE(sm.aligned(0.5));  // aligned before aligning means nothing
  EXPECT_TRUE(sm.remote_valid(1.0));
  EXPECT_EQ(sm.state(), NodeState::Aligning);
  EXPECT_TRUE(sm.aligned(1.25));
  EXPECT_EQ(sm.state(), NodeState::Engaged);
  ASSERT_EQ(sm.log().size(), 2u);
  const Transition& a = sm.log()[0];
  EXPECT_EQ(a.t_s, 1.0);
  EXPECT_EQ(a.from, NodeState::Idle);
  EXPECT_EQ(a.to, NodeState::Aligning);
  EXPECT_EQ(a.cause, Cause::RemoteValid);
  EXPECT_STREQ(a.detail, "remote_valid");
  const Transition& b = sm.log()[1];
  EXPECT_EQ(b.t_s, 1.25);
  EXPECT_EQ(b.from, NodeState::Aligning);
  EXPECT_EQ(b.to, NodeState::Engaged);
  EXPECT_EQ(b.cause, Cause::Aligned);
  EXPECT_EQ(sm.transitions(), 2u);
  EXPECT_EQ(sm.since_s(), 1.25);
}

TEST(StateMachine, LinkLossCarriesItsReason) {
  const std::pair<LinkLoss, Cause> cases[] = {{LinkLoss::DeadlineMissed, Cause::DeadlineMissed},
                                              {LinkLoss::LivelinessLost, Cause::LivelinessLost},
                                              {LinkLoss::Stale, Cause::StaleTimeout}};
  for (auto [loss, cause] : cases) {
    StateMachine sm = reach(NodeState::Engaged);
    EXPECT_TRUE(sm.link_lost(2.0, loss));
    EXPECT_EQ(sm.state(), NodeState::Safe);
    EXPECT_EQ(sm.log().back().cause, cause);
    EXPECT_EQ(sm.log().back().from, NodeState::Engaged);
    EXPECT_STREQ(sm.log().back().detail, to_string(cause));
  }
  StateMachine sm = reach(NodeState::Engaged);
  EXPECT_FALSE(sm.link_lost(2.0, LinkLoss::None));
  EXPECT_EQ(sm.state(), NodeState::Engaged);
}

TEST(StateMachine, RecoveryReentersAligningNeverEngagedDirectly) {
  StateMachine sm = reach(NodeState::Engaged);
  sm.link_lost(1.0, LinkLoss::Stale);
  ASSERT_EQ(sm.state(), NodeState::Safe);
  EXPECT_FALSE(sm.aligned(1.1));  // no shortcut from safe to engaged
  EXPECT_EQ(sm.state(), NodeState::Safe);
  EXPECT_TRUE(sm.remote_valid(1.2));
  EXPECT_EQ(sm.state(), NodeState::Aligning);
  EXPECT_EQ(sm.log().back().from, NodeState::Safe);
}

TEST(StateMachine, DeviceFaultFromEveryStateAndRecoveryThroughSafe) {
  for (NodeState s : {NodeState::Idle, NodeState::Aligning, NodeState::Engaged, NodeState::Safe}) {
    StateMachine sm = reach(s);
    EXPECT_TRUE(sm.device_fault(3.0, "timeout"));
    EXPECT_EQ(sm.state(), NodeState::Fault);
    EXPECT_EQ(sm.log().back().from, s);
    EXPECT_EQ(sm.log().back().cause, Cause::DeviceFault);
    EXPECT_STREQ(sm.log().back().detail, "timeout");
    // Nothing but device_ok (or estop's latch) leaves fault.
    EXPECT_FALSE(sm.remote_valid(3.1));
    EXPECT_FALSE(sm.link_lost(3.1, LinkLoss::Stale));
    EXPECT_FALSE(sm.device_fault(3.1));
    EXPECT_EQ(sm.state(), NodeState::Fault);
    EXPECT_TRUE(sm.device_ok(3.2));
    EXPECT_EQ(sm.state(), NodeState::Safe);
    EXPECT_EQ(sm.log().back().cause, Cause::DeviceOk);
  }
}

TEST(StateMachine, EstopLatchesSafeUntilReset) {
  StateMachine sm = reach(NodeState::Engaged);
  EXPECT_TRUE(sm.estop(1.0, "button"));
  EXPECT_EQ(sm.state(), NodeState::Safe);
  EXPECT_TRUE(sm.estop_latched());
  EXPECT_STREQ(sm.log().back().detail, "button");
  EXPECT_FALSE(sm.estop(1.05));  // already latched: no new entry
  const auto n = sm.log().total();
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(sm.remote_valid(1.1 + k));
  EXPECT_EQ(sm.state(), NodeState::Safe);
  EXPECT_EQ(sm.log().total(), n);
  EXPECT_TRUE(sm.reset(20.0));
  EXPECT_FALSE(sm.estop_latched());
  EXPECT_EQ(sm.state(), NodeState::Safe);  // reset only unlatches ...
  EXPECT_EQ(sm.log().back().cause, Cause::Reset);
  EXPECT_EQ(sm.log().back().from, NodeState::Safe);
  EXPECT_EQ(sm.log().back().to, NodeState::Safe);
  EXPECT_FALSE(sm.reset(20.5));  // nothing to unlatch
  EXPECT_TRUE(sm.remote_valid(21.0));  // ... the link then re-aligns as usual
  EXPECT_EQ(sm.state(), NodeState::Aligning);
}

TEST(StateMachine, EstopInFaultStaysFaultAndLatchesThroughRecovery) {
  StateMachine sm = reach(NodeState::Fault);
  EXPECT_TRUE(sm.estop(1.0));
  EXPECT_EQ(sm.state(), NodeState::Fault);
  EXPECT_TRUE(sm.estop_latched());
  EXPECT_EQ(sm.log().back().from, NodeState::Fault);
  EXPECT_EQ(sm.log().back().to, NodeState::Fault);
  EXPECT_EQ(sm.log().back().cause, Cause::Estop);
  sm.device_ok(2.0);
  EXPECT_EQ(sm.state(), NodeState::Safe);
  EXPECT_FALSE(sm.remote_valid(3.0));
  EXPECT_EQ(sm.state(), NodeState::Safe);
}

// The whole table of the header, cell by cell.
TEST(StateMachine, TransitionTableIsExactlyAsDocumented) {
  using S = NodeState;
  constexpr int kE = static_cast<int>(Ev::N);
  // Rows: Idle, Aligning, Engaged, Fault, Safe. Columns: Ev order.
  const S table[5][kE] = {
      /* Idle     */ {S::Aligning, S::Idle, S::Idle, S::Fault, S::Idle, S::Safe, S::Idle, S::Idle},
      /* Aligning */ {S::Aligning, S::Safe, S::Engaged, S::Fault, S::Aligning, S::Safe, S::Safe, S::Aligning},
      /* Engaged  */ {S::Engaged, S::Safe, S::Engaged, S::Fault, S::Engaged, S::Safe, S::Safe, S::Engaged},
      /* Fault    */ {S::Fault, S::Fault, S::Fault, S::Fault, S::Safe, S::Fault, S::Fault, S::Fault},
      /* Safe     */ {S::Aligning, S::Safe, S::Safe, S::Fault, S::Safe, S::Safe, S::Safe, S::Safe},
  };
  for (int s = 0; s < 5; ++s) {
    for (int e = 0; e < kE; ++e) {
      StateMachine sm = reach(static_cast<S>(s));
      const auto before = sm.log().total();
      const bool changed = fire(sm, static_cast<Ev>(e), 9.0);
      const S want = table[s][e];
      EXPECT_EQ(sm.state(), want) << "from " << to_string(static_cast<S>(s)) << " event " << e;
      const bool latch_change = static_cast<Ev>(e) == Ev::Estop;  // reset on an unlatched machine: no-op
      EXPECT_EQ(changed, want != static_cast<S>(s) || latch_change) << s << "," << e;
      EXPECT_EQ(sm.log().total() - before, changed ? 1u : 0u);
    }
  }
}

TEST(StateMachine, StepAppliesEventsInTheDocumentedOrder) {
  // Device fault beats link loss and remote_valid.
  {
    StateMachine sm = reach(NodeState::Engaged);
    CycleInputs in;
    in.t_s = 1.0;
    in.device_ok = false;
    in.device_detail = "comm_error";
    in.link = LinkLoss::Stale;
    EXPECT_EQ(sm.step(in), NodeState::Fault);
    EXPECT_STREQ(sm.log().back().detail, "comm_error");
  }
  // E-stop beats everything, and reset in the same cycle does not undo it.
  {
    StateMachine sm = reach(NodeState::Engaged);
    CycleInputs in;
    in.estop = true;
    in.reset = true;
    in.remote_valid = true;
    in.aligned = true;
    EXPECT_EQ(sm.step(in), NodeState::Safe);
    EXPECT_TRUE(sm.estop_latched());
  }
  // Without a valid remote and without a link verdict, aligning/engaged fall back to safe.
  {
    StateMachine sm = reach(NodeState::Aligning);
    CycleInputs in;
    EXPECT_EQ(sm.step(in), NodeState::Safe);
    EXPECT_EQ(sm.log().back().cause, Cause::RemoteStale);
  }
  // A leftover `aligned` cannot skip alignment: safe -> aligning only, engaged one step later.
  {
    StateMachine sm = reach(NodeState::Safe);
    CycleInputs in;
    in.remote_valid = true;
    in.aligned = true;
    EXPECT_EQ(sm.step(in), NodeState::Aligning);
    EXPECT_EQ(sm.step(in), NodeState::Engaged);
  }
  // Fault -> safe -> aligning in one cycle, both logged.
  {
    StateMachine sm = reach(NodeState::Fault);
    CycleInputs in;
    in.t_s = 4.0;
    in.remote_valid = true;
    const auto before = sm.log().total();
    EXPECT_EQ(sm.step(in), NodeState::Aligning);
    ASSERT_EQ(sm.log().total() - before, 2u);
    EXPECT_EQ(sm.log().at(before)->cause, Cause::DeviceOk);
    EXPECT_EQ(sm.log().at(before + 1)->cause, Cause::RemoteValid);
  }
  // Idle stays idle with nothing going on.
  {
    StateMachine sm;
    EXPECT_EQ(sm.step(CycleInputs{}), NodeState::Idle);
    EXPECT_TRUE(sm.log().empty());
  }
}

TEST(StateMachine, LogIsARingThatKeepsTheNewest) {
  StateMachineParams p;
  p.log_capacity = 4;
  StateMachine sm(p);
  // 10 transitions: aligning/safe alternating.
  for (int k = 0; k < 5; ++k) {
    sm.remote_valid(2.0 * k);
    sm.remote_stale(2.0 * k + 1.0);
  }
  const TransitionLog& log = sm.log();
  EXPECT_EQ(log.total(), 10u);
  EXPECT_EQ(log.size(), 4u);
  EXPECT_EQ(log.overwritten(), 6u);
  for (std::size_t i = 0; i < log.size(); ++i) EXPECT_EQ(log[i].t_s, 6.0 + static_cast<double>(i));
  EXPECT_EQ(log.at(5), nullptr);
  ASSERT_NE(log.at(6), nullptr);
  EXPECT_EQ(log.at(6)->t_s, 6.0);
  EXPECT_EQ(log.at(10), nullptr);
  EXPECT_EQ(log.back().t_s, 9.0);
  EXPECT_EQ(log.back().to, NodeState::Safe);
}

TEST(StateMachine, ZeroLogCapacityIsAParamError) {
  StateMachineParams p;
  p.log_capacity = 0;
  try {
    StateMachine sm(p);
    FAIL() << "no throw";
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "log_capacity");
  }
}

TEST(StateMachine, NamesAndSafeCommandStates) {
  EXPECT_STREQ(to_string(NodeState::Aligning), "aligning");
  EXPECT_STREQ(to_string(LinkLoss::LivelinessLost), "liveliness_lost");
  EXPECT_STREQ(to_string(Cause::Estop), "estop");
  for (int c = 0; c < static_cast<int>(Cause::Count); ++c) {
    EXPECT_STRNE(to_string(static_cast<Cause>(c)), "?");
  }
  EXPECT_TRUE(commands_safe(NodeState::Idle));
  EXPECT_TRUE(commands_safe(NodeState::Fault));
  EXPECT_TRUE(commands_safe(NodeState::Safe));
  EXPECT_FALSE(commands_safe(NodeState::Aligning));
  EXPECT_FALSE(commands_safe(NodeState::Engaged));
}

TEST(StateMachine, EventsAndStepDoNotAllocate) {
  StateMachine sm;
  const std::uint64_t a0 = probe::allocations();
  for (int k = 0; k < 2000; ++k) {
    CycleInputs in;
    in.t_s = 1e-3 * k;
    in.remote_valid = k % 7 != 0;
    in.aligned = k % 3 == 0;
    in.device_ok = k % 50 != 0;
    in.estop = k % 500 == 0;
    in.reset = k % 500 == 250;
    in.link = k % 91 == 0 ? LinkLoss::DeadlineMissed : LinkLoss::None;
    sm.step(in);
  }
  EXPECT_EQ(probe::allocations(), a0);
  EXPECT_GT(sm.log().total(), sm.log().capacity());  // the ring wrapped, still no allocation
}
