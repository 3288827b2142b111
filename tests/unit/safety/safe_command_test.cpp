#include "param_key.hpp"
#include "teleop/safety/safe_command.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "alloc_probe.hpp"
#include "teleop/core/error.hpp"

using namespace teleop;
using namespace teleop::safety;
using core::Vec3;

namespace safe_command_test {  // this file's helpers: unity builds batch test files

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

core::Measurement meas(Vec3 x, Vec3 v = Vec3::Zero()) {
  core::Measurement m;
  m.position = x;
  m.velocity = v;
  m.force = Vec3(7.0, 7.0, 7.0);  // a sensed force must not leak into the hold command
  return m;
}
SafeHoldParams pd(double kp, double kd, double lim) {
  SafeHoldParams p;
  p.kp = Vec3::Constant(kp);
  p.kd = Vec3::Constant(kd);
  p.effort_limit = Vec3::Constant(lim);
  return p;
}
}  // namespace

TEST(SafeHold, IsAPdOnThePositionCapturedOnEntry) {
  SafeHold h(pd(10.0, 2.0, 100.0));
  h.enter(meas(Vec3(1.0, 2.0, 3.0)));
  ASSERT_TRUE(h.holding());
  EXPECT_EQ(h.hold_position(), Vec3(1.0, 2.0, 3.0));
  const core::Command c = h.step(meas(Vec3(1.1, 2.0, 2.9), Vec3(0.5, -1.0, 0.0)));
  EXPECT_FALSE(c.position_mode);
  EXPECT_NEAR(c.effort[0], 10.0 * -0.1 - 2.0 * 0.5, 1e-12);
  EXPECT_NEAR(c.effort[1], 0.0 + 2.0, 1e-12);
  EXPECT_NEAR(c.effort[2], 10.0 * 0.1, 1e-12);
  // The hold position does not follow the device.
  h.step(meas(Vec3(5.0, 5.0, 5.0)));
  EXPECT_EQ(h.hold_position(), Vec3(1.0, 2.0, 3.0));
}

TEST(SafeHold, EffortIsBoundedByItsLimit) {
  SafeHoldParams p = pd(1000.0, 0.0, 1.0);
  p.effort_limit = Vec3(1.0, 2.0, 3.0);
  SafeHold h(p);
  h.enter(meas(Vec3::Zero()));
  const core::Command c = h.step(meas(Vec3(-1.0, 1.0, -1.0)));
  EXPECT_EQ(c.effort, Vec3(1.0, -2.0, 3.0));
}

TEST(SafeHold, ZeroStiffnessIsPureDampingAndZeroGainsAreZeroForce) {
  SafeHold d(pd(0.0, 3.0, 100.0));
  const core::Command c = d.step(meas(Vec3(9.0, 9.0, 9.0), Vec3(1.0, -1.0, 0.0)));
  EXPECT_EQ(c.effort, Vec3(-3.0, 3.0, 0.0));
  SafeHold z;  // default gains are zero: a zero-force hold
  EXPECT_EQ(z.step(meas(Vec3(1, 2, 3), Vec3(4, 5, 6))).effort, Vec3::Zero());
}

TEST(SafeHold, CapturesOnFirstStepWhenNotEnteredAndAfterRelease) {
  SafeHold h(pd(10.0, 0.0, 100.0));
  EXPECT_FALSE(h.holding());
  EXPECT_EQ(h.step(meas(Vec3(0.3, 0.0, 0.0))).effort, Vec3::Zero());
  EXPECT_EQ(h.hold_position(), Vec3(0.3, 0.0, 0.0));
  h.release();
  EXPECT_FALSE(h.holding());
  h.step(meas(Vec3(0.7, 0.0, 0.0)));
  EXPECT_EQ(h.hold_position(), Vec3(0.7, 0.0, 0.0));
}

TEST(SafeHold, BrokenReadingsNeverProduceNonFiniteEffort) {
  SafeHold h(pd(10.0, 2.0, 5.0));
  // No finite position yet: damping only, nothing captured.
  core::Command c = h.step(meas(Vec3(kNaN, 0.0, 0.0), Vec3(1.0, 0.0, 0.0)));
  EXPECT_FALSE(h.holding());
  EXPECT_EQ(c.effort, Vec3(-2.0, 0.0, 0.0));
  h.enter(meas(Vec3::Zero()));
  // Velocity broken: the P term still acts.
  c = h.step(meas(Vec3(0.1, 0.0, 0.0), Vec3(kNaN, 0.0, 0.0)));
  EXPECT_NEAR(c.effort[0], -1.0, 1e-12);
  c = h.step(meas(Vec3(kNaN, kNaN, kNaN), Vec3(kNaN, kNaN, kNaN)));
  EXPECT_EQ(c.effort, Vec3::Zero());
  c = h.track(meas(Vec3::Zero()), Vec3(std::numeric_limits<double>::infinity(), 0.0, 0.0));
  EXPECT_TRUE(c.effort.allFinite());
  EXPECT_EQ(c.effort[0], 0.0);  // a non-finite term contributes nothing (garbage is not a target)
}

TEST(SafeHold, TrackFollowsAGivenReferenceWithoutMovingTheHold) {
  SafeHold h(pd(10.0, 1.0, 100.0));
  h.enter(meas(Vec3::Zero()));
  const core::Command c = h.track(meas(Vec3::Zero(), Vec3(0.2, 0, 0)), Vec3(0.5, -0.5, 0.0));
  EXPECT_NEAR(c.effort[0], 5.0 - 0.2, 1e-12);
  EXPECT_NEAR(c.effort[1], -5.0, 1e-12);
  EXPECT_EQ(h.hold_position(), Vec3::Zero());
}

TEST(SafeHold, PositionModeDevicesGetTheHeldPositionAsReference) {
  SafeHoldParams p;
  p.position_mode = true;
  SafeHold h(p);
  h.enter(meas(Vec3(0.1, 0.2, 0.3)));
  const core::Command c = h.step(meas(Vec3(1.0, 1.0, 1.0), Vec3(1.0, 1.0, 1.0)));
  EXPECT_TRUE(c.position_mode);
  EXPECT_EQ(c.position_ref, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(c.effort, Vec3::Zero());
  const core::Command t = h.track(meas(Vec3(1.0, 1.0, 1.0)), Vec3(kNaN, 0, 0));
  EXPECT_EQ(t.position_ref, Vec3(1.0, 1.0, 1.0));  // unusable reference: stay where it is
}

// What a user relies on: a slave that was moving when the link dropped comes back to (and stays at)
// the position where safe was entered. A unit mass in effort mode, semi-implicit Euler.
TEST(SafeHold, BringsAMovingMassBackToTheHoldPosition) {
  SafeHold h(pd(400.0, 40.0, 50.0));
  Vec3 x(0.2, -0.1, 0.0), v(1.0, 0.0, -0.5);
  h.enter(meas(x, v));
  const double dt = 1e-3;
  double peak = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const core::Command c = h.step(meas(x, v));
    v += c.effort * dt;  // m = 1
    x += v * dt;
    peak = std::max(peak, (x - h.hold_position()).norm());
  }
  EXPECT_LT((x - h.hold_position()).norm(), 1e-4);
  EXPECT_LT(v.norm(), 1e-3);
  EXPECT_LT(peak, 0.1);  // the excursion while stopping is bounded
}

TEST(SafeHold, StepDoesNotAllocate) {
  SafeHold h(pd(10.0, 1.0, 5.0));
  h.enter(meas(Vec3::Zero()));
  const std::uint64_t a0 = probe::allocations();
  double sum = 0.0;
  for (int k = 0; k < 1000; ++k) sum += h.step(meas(Vec3::Constant(1e-3 * k))).effort.sum();
  EXPECT_EQ(probe::allocations(), a0);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(ZeroForce, IsZeroEffortInEffortMode) {
  const core::Command c = zero_force();
  EXPECT_EQ(c.effort, Vec3::Zero());
  EXPECT_FALSE(c.position_mode);
}

TEST(SafeHold, ParamsAreValidatedByKey) {
  EXPECT_EQ(key_of([] { SafeHold h(pd(-1.0, 0.0, 1.0)); }), "kp");
  EXPECT_EQ(key_of([] { SafeHold h(pd(0.0, kNaN, 1.0)); }), "kd");
  EXPECT_EQ(key_of([] { SafeHold h(pd(0.0, 0.0, 0.0)); }), "effort_limit");
  EXPECT_EQ(key_of([] { SafeHold h; }), "<no throw>");
}

}  // namespace safe_command_test
