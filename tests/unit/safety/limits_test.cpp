#include "param_key.hpp"
#include "teleop/safety/limits.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "alloc_probe.hpp"
#include "teleop/core/error.hpp"

using namespace teleop;
using namespace teleop::safety;
using core::Vec3;

namespace limits_test {  // this file's helpers: unity builds batch test files

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

core::Measurement meas(Vec3 x, Vec3 v = Vec3::Zero()) {
  core::Measurement m;
  m.position = x;
  m.velocity = v;
  return m;
}
core::Command effort(Vec3 u) {
  core::Command c;
  c.effort = u;
  return c;
}
core::Command posref(Vec3 r) {
  core::Command c;
  c.position_mode = true;
  c.position_ref = r;
  return c;
}
bool differs(double a, double b) { return std::isnan(a) != std::isnan(b) || (!std::isnan(a) && a != b); }
}  // namespace

TEST(CommandLimiter, DefaultLimiterPassesFiniteCommandsUntouched) {
  CommandLimiter l;
  const core::Command c = effort(Vec3(1e6, -3.0, 0.0));
  const core::Command o = l.apply(c, meas(Vec3::Zero(), Vec3(100, 0, 0)), 1e-3);
  EXPECT_EQ(o.effort, c.effort);
  EXPECT_EQ(l.clamped(), 0u);
  EXPECT_EQ(l.applied(), 1u);
}

TEST(CommandLimiter, EffortIsClampedToItsRange) {
  LimitsParams p;
  p.effort_min = Vec3(0.0, -10.0, -1.0);  // e.g. a unipolar 0..10 V piezo amplifier on axis 0
  p.effort_max = Vec3(10.0, 10.0, 1.0);
  CommandLimiter l(p);
  const core::Command o = l.apply(effort(Vec3(-2.0, 12.0, 0.5)), meas(Vec3::Zero()), 1e-3);
  EXPECT_EQ(o.effort, Vec3(0.0, 10.0, 0.5));
  EXPECT_EQ(l.clamped(), 1u);
  EXPECT_EQ(l.count(LimitRule::Effort), 1u);
}

TEST(CommandLimiter, NonFiniteEffortOrMeasurementGivesZeroEffort) {
  CommandLimiter l;
  core::Command o = l.apply(effort(Vec3(kNaN, std::numeric_limits<double>::infinity(), 1.0)), meas(Vec3::Zero()), 1e-3);
  EXPECT_EQ(o.effort, Vec3(0.0, 0.0, 1.0));
  o = l.apply(effort(Vec3(1.0, 1.0, 1.0)), meas(Vec3(0.0, kNaN, 0.0), Vec3(0.0, 0.0, kNaN)), 1e-3);
  EXPECT_EQ(o.effort, Vec3(1.0, 0.0, 0.0));
  EXPECT_EQ(l.count(LimitRule::NonFinite), 2u);
  EXPECT_EQ(l.clamped(), 2u);
}

TEST(CommandLimiter, VelocityRuleCutsOnlyEffortThatSpeedsUpFurther) {
  LimitsParams p;
  p.velocity_max = Vec3::Constant(1.0);
  CommandLimiter l(p);
  // Axis 0 too fast and pushed further: cut. Axis 1 too fast but braked: passes. Axis 2 slow: passes.
  const core::Command o = l.apply(effort(Vec3(2.0, 2.0, 2.0)), meas(Vec3::Zero(), Vec3(1.5, -1.5, 0.5)), 1e-3);
  EXPECT_EQ(o.effort, Vec3(0.0, 2.0, 2.0));
  EXPECT_EQ(l.count(LimitRule::Velocity), 1u);
  // Exactly at the limit is not above it.
  const core::Command q = l.apply(effort(Vec3(2.0, 0, 0)), meas(Vec3::Zero(), Vec3(1.0, 0, 0)), 1e-3);
  EXPECT_EQ(q.effort[0], 2.0);
}

TEST(CommandLimiter, WorkspaceRuleNeverPushesFurtherOutward) {
  LimitsParams p;
  p.workspace_min = Vec3::Constant(-1.0);
  p.workspace_max = Vec3::Constant(1.0);
  CommandLimiter l(p);
  const core::Command o = l.apply(effort(Vec3(3.0, -3.0, -3.0)), meas(Vec3(1.2, 1.2, -1.2)), 1e-3);
  EXPECT_EQ(o.effort, Vec3(0.0, -3.0, 0.0));  // outward cut, inward (pull back) passes
  EXPECT_EQ(l.count(LimitRule::Workspace), 1u);
  // Position mode: the reference is clamped into the box.
  const core::Command r = l.apply(posref(Vec3(5.0, 0.0, -5.0)), meas(Vec3::Zero()), 1e-3);
  EXPECT_EQ(r.position_ref, Vec3(1.0, 0.0, -1.0));
}

TEST(CommandLimiter, ReferenceRateIsLimitedFromWhereTheDeviceIs) {
  LimitsParams p;
  p.ref_rate_max = Vec3(1.0, 2.0, 1.0);
  CommandLimiter l(p);
  // Effort mode first: the limiter follows the measured position ...
  l.apply(effort(Vec3::Zero()), meas(Vec3(0.5, 0.0, 0.0)), 1e-3);
  // ... so the first position-mode reference moves from there at the rate limit.
  core::Command o = l.apply(posref(Vec3(1.0, 1.0, 0.0)), meas(Vec3(0.5, 0.0, 0.0)), 0.01);
  EXPECT_NEAR(o.position_ref[0], 0.51, 1e-15);
  EXPECT_NEAR(o.position_ref[1], 0.02, 1e-15);
  EXPECT_EQ(o.position_ref[2], 0.0);
  EXPECT_EQ(l.count(LimitRule::Rate), 1u);
  o = l.apply(posref(Vec3(1.0, 1.0, 0.0)), meas(Vec3(0.5, 0.0, 0.0)), 0.01);
  EXPECT_NEAR(o.position_ref[0], 0.52, 1e-15);
  // dt = 0: the reference holds; NaN: the previous reference is kept.
  o = l.apply(posref(Vec3(1.0, 1.0, 0.0)), meas(Vec3::Zero()), 0.0);
  EXPECT_NEAR(o.position_ref[0], 0.52, 1e-15);
  o = l.apply(posref(Vec3(kNaN, 0.04, 0.0)), meas(Vec3::Zero()), 0.01);
  EXPECT_NEAR(o.position_ref[0], 0.52, 1e-15);
  EXPECT_NEAR(o.position_ref[1], 0.04, 1e-15);
  // Explicit reset.
  l.reset(Vec3(-1.0, 0.0, 0.0));
  o = l.apply(posref(Vec3::Zero()), meas(Vec3::Zero()), 0.01);
  EXPECT_NEAR(o.position_ref[0], -0.99, 1e-15);
}

TEST(CommandLimiter, EffortModeLeavesTheIgnoredReferenceAlone) {
  LimitsParams p;
  p.workspace_max = Vec3::Constant(1.0);
  CommandLimiter l(p);
  core::Command c = effort(Vec3::Zero());
  c.position_ref = Vec3(kNaN, 5.0, 0.0);
  const core::Command o = l.apply(c, meas(Vec3::Zero()), 1e-3);
  EXPECT_TRUE(std::isnan(o.position_ref[0]));
  EXPECT_EQ(o.position_ref[1], 5.0);
  EXPECT_EQ(l.clamped(), 0u);
}

// Property test: random limits and random (often absurd) commands and measurements. Nothing out of
// limits ever leaves the limiter, and clamped() counts exactly the commands it changed.
TEST(CommandLimiter, NothingOutOfLimitsEverLeavesAndTheClampCountIsExact) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto chance = [&](double q) { return u01(rng) < q; };
  auto sym = [&](double a) { return a * (2.0 * u01(rng) - 1.0); };
  const double inf = std::numeric_limits<double>::infinity();
  std::uint64_t allocs = 0;
  for (int trial = 0; trial < 50; ++trial) {
    LimitsParams p;
    for (int i = 0; i < 3; ++i) {
      p.effort_min[i] = chance(0.1) ? -inf : -20.0 * u01(rng);  // 0 within range: "cut to 0" is legal
      p.effort_max[i] = chance(0.1) ? inf : 20.0 * u01(rng);
      p.velocity_max[i] = chance(0.1) ? inf : 0.1 + 2.0 * u01(rng);
      p.workspace_min[i] = -0.1 - u01(rng);
      p.workspace_max[i] = 0.1 + u01(rng);
      p.ref_rate_max[i] = chance(0.1) ? inf : 0.1 + 10.0 * u01(rng);
    }
    CommandLimiter l(p);
    std::uint64_t changed = 0;
    bool have_prev = false;
    Vec3 prev = Vec3::Zero();
    bool position_mode = false;
    for (int k = 0; k < 4000; ++k) {
      if (chance(0.01)) position_mode = !position_mode;
      core::Command c;
      c.position_mode = position_mode;
      core::Measurement m;
      for (int i = 0; i < 3; ++i) {
        c.effort[i] = chance(0.01) ? (chance(0.5) ? kNaN : -inf) : sym(50.0);
        c.position_ref[i] = chance(0.01) ? kNaN : sym(2.0);
        m.position[i] = chance(0.002) ? kNaN : sym(1.5);
        m.velocity[i] = chance(0.002) ? inf : sym(3.0);
      }
      const double dt = chance(0.01) ? 0.0 : 1e-4 + 5e-3 * u01(rng);
      const std::uint64_t a0 = probe::allocations();
      const core::Command o = l.apply(c, m, dt);
      allocs += probe::allocations() - a0;

      bool diff = false;
      for (int i = 0; i < 3; ++i) {
        const double u = o.effort[i];
        ASSERT_TRUE(std::isfinite(u));
        ASSERT_GE(u, p.effort_min[i]);
        ASSERT_LE(u, p.effort_max[i]);
        const double x = m.position[i], v = m.velocity[i];
        if (!std::isfinite(x) || !std::isfinite(v)) {
          ASSERT_EQ(u, 0.0);
        }
        if (x > p.workspace_max[i]) {
          ASSERT_LE(u, 0.0) << "pushes outward past the upper bound";
        }
        if (x < p.workspace_min[i]) {
          ASSERT_GE(u, 0.0) << "pushes outward past the lower bound";
        }
        if (std::isfinite(v) && std::abs(v) > p.velocity_max[i]) {
          ASSERT_LE(u * v, 0.0) << "speeds up an axis over its limit";
        }
        diff = diff || differs(u, c.effort[i]);
      }
      if (position_mode) {
        const bool prev_inside = have_prev && ((prev.array() >= p.workspace_min.array()) &&
                                               (prev.array() <= p.workspace_max.array())).all();
        for (int i = 0; i < 3; ++i) {
          const double r = o.position_ref[i];
          ASSERT_TRUE(std::isfinite(r));
          ASSERT_GE(r, p.workspace_min[i]);
          ASSERT_LE(r, p.workspace_max[i]);
          if (prev_inside) {
            const double bound = dt > 0.0 ? p.ref_rate_max[i] * dt : 0.0;  // inf·0 is no bound
            ASSERT_LE(std::abs(r - prev[i]), bound * (1 + 1e-12) + 1e-15) << "trial " << trial << " k " << k;
          }
          diff = diff || differs(r, c.position_ref[i]);
        }
        prev = o.position_ref;
        have_prev = true;
      } else {
        ASSERT_EQ(o.position_ref.hasNaN(), c.position_ref.hasNaN());  // passed through
        if (m.position.allFinite()) {
          prev = m.position;
          have_prev = true;
        }
      }
      if (diff) ++changed;
    }
    ASSERT_EQ(l.clamped(), changed) << "trial " << trial;
    ASSERT_EQ(l.applied(), 4000u);
    for (std::size_t r = 0; r < kLimitRuleCount; ++r) ASSERT_LE(l.counts()[r], l.clamped());
  }
  EXPECT_EQ(allocs, 0u);
}

TEST(CommandLimiter, ParamsAreValidatedByKey) {
  auto with = [](auto f) {
    LimitsParams p;
    f(p);
    return key_of([&] { CommandLimiter l(p); });
  };
  EXPECT_EQ(with([](LimitsParams& p) { p.effort_min[1] = 2.0, p.effort_max[1] = 1.0; }), "effort_min");
  EXPECT_EQ(with([](LimitsParams& p) { p.effort_max[0] = kNaN; }), "effort_max");
  EXPECT_EQ(with([](LimitsParams& p) { p.workspace_min[2] = 0.5, p.workspace_max[2] = -0.5; }), "workspace_min");
  EXPECT_EQ(with([](LimitsParams& p) { p.velocity_max[0] = 0.0; }), "velocity_max");
  EXPECT_EQ(with([](LimitsParams& p) { p.ref_rate_max[2] = -1.0; }), "ref_rate_max");
  EXPECT_EQ(with([](LimitsParams&) {}), "<no throw>");
  EXPECT_STREQ(to_string(LimitRule::Workspace), "workspace");
}

}  // namespace limits_test
