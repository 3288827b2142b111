#include "param_key.hpp"
#include "teleop/safety/aligner.hpp"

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

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

// The property the aligner exists for: whatever the targets do (jumps, NaN, fast motion), the
// reference never moves more than max_speed·dt on any axis in one cycle.
TEST(Aligner, LargestStepPerCycleNeverExceedsMaxSpeedTimesDt) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> speed(1e-3, 2.0), dt(1e-5, 2e-2), pos(-5.0, 5.0), u01(0.0, 1.0);
  double worst_ratio = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    AlignerParams p;
    p.max_speed = Vec3(speed(rng), speed(rng), speed(rng));
    p.tolerance = Vec3::Constant(1e-3);
    Aligner a(p);
    Vec3 measured(pos(rng), pos(rng), pos(rng));
    Vec3 target(pos(rng), pos(rng), pos(rng));
    a.start(measured);
    Vec3 prev = a.reference();
    for (int k = 0; k < 5000; ++k) {
      const double r = u01(rng);
      if (r < 0.01) target = Vec3(pos(rng), pos(rng), pos(rng));      // jump
      else if (r < 0.02) target[k % 3] = kNaN;                        // garbage
      else if (r < 0.03) target = Vec3(1e300, -1e300, 0.0);            // absurd but finite
      else if (!target.allFinite()) target = Vec3(pos(rng), pos(rng), pos(rng));
      else target += Vec3::Constant(0.01 * (u01(rng) - 0.5));         // wander
      measured = prev + Vec3::Constant(1e-3 * (u01(rng) - 0.5));       // imperfect tracking
      const double h = dt(rng);
      const Vec3 ref = a.step(measured, target, h);
      ASSERT_TRUE(ref.allFinite());
      for (int i = 0; i < 3; ++i) {
        const double bound = p.max_speed[i] * h;
        const double step = std::abs(ref[i] - prev[i]);
        // Round-off of one addition at |ref| <= 1e300 scale is not the question here; relative 1e-12.
        ASSERT_LE(step, bound * (1.0 + 1e-12) + 1e-12 * std::abs(prev[i])) << "trial " << trial << " k " << k;
        worst_ratio = std::max(worst_ratio, step / bound);
      }
      prev = ref;
    }
  }
  EXPECT_GT(worst_ratio, 0.99);  // the bound is actually reached (the test is not vacuous)
}

TEST(Aligner, ReachesAFixedTargetAtMaxSpeedThenReportsAligned) {
  AlignerParams p;
  p.max_speed = Vec3(0.1, 0.2, 0.05);
  p.tolerance = Vec3::Constant(1e-6);
  Aligner a(p);
  const Vec3 start(0.0, 1.0, -1.0);
  const Vec3 target(0.05, 0.9, -1.0);  // 0.5 s on axis 0, 0.5 s on axis 1, none on axis 2
  const double dt = 1e-3;
  Vec3 x = start;
  int steps = 0;
  for (; steps < 2000 && !a.aligned(); ++steps) {
    x = a.step(x, target, dt);  // ideal tracking: the slave is where the reference is
  }
  EXPECT_TRUE(a.aligned());
  EXPECT_NEAR(steps, 500, 2);
  EXPECT_LT((a.reference() - target).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(a.elapsed_s(), steps * dt, 1e-9);
}

TEST(Aligner, StartsFromTheMeasuredPositionAfterReset) {
  Aligner a;
  a.step(Vec3(1.0, 2.0, 3.0), Vec3(1.0, 2.0, 3.0), 1e-3);
  EXPECT_TRUE(a.aligned());
  a.reset();
  EXPECT_FALSE(a.aligned());
  EXPECT_FALSE(a.started());
  const Vec3 ref = a.step(Vec3(-1.0, 0.0, 0.0), Vec3(10.0, 0.0, 0.0), 1e-3);
  EXPECT_NEAR(ref[0], -1.0 + 0.05 * 1e-3, 1e-15);  // one step from the measurement, not from the old ref
  EXPECT_FALSE(a.aligned());
}

TEST(Aligner, NotAlignedUntilTheSlaveItselfIsWithinTolerance) {
  AlignerParams p;
  p.tolerance = Vec3::Constant(1e-3);
  Aligner a(p);
  a.start(Vec3::Zero());
  const Vec3 target(4e-5, 0.0, 0.0);  // within one step (0.05 units/s x 1 ms)
  a.step(Vec3(0.5, 0.0, 0.0), target, 1e-3);  // reference reached, slave lags far behind
  EXPECT_EQ(a.reference(), target);
  EXPECT_FALSE(a.aligned());
  a.step(Vec3(5e-4, 0.0, 0.0), target, 1e-3);
  EXPECT_TRUE(a.aligned());
}

TEST(Aligner, SettleTimeRequiresStayingWithinTolerance) {
  AlignerParams p;
  p.settle_s = 0.005;
  Aligner a(p);
  const Vec3 t = Vec3::Zero();
  a.start(t);
  for (int k = 0; k < 4; ++k) {
    a.step(t, t, 1e-3);
    EXPECT_FALSE(a.aligned()) << k;
  }
  a.step(Vec3(0.01, 0, 0), t, 1e-3);  // drifts out: the settle clock restarts
  for (int k = 0; k < 4; ++k) {
    a.step(t, t, 1e-3);
    EXPECT_FALSE(a.aligned()) << k;
  }
  a.step(t, t, 1e-3);
  EXPECT_TRUE(a.aligned());
}

TEST(Aligner, AMasterFasterThanMaxSpeedIsNeverCaught) {
  AlignerParams p;
  p.max_speed = Vec3::Constant(0.01);
  Aligner a(p);
  a.start(Vec3::Zero());
  Vec3 target = Vec3::Constant(0.1);
  for (int k = 0; k < 10000; ++k) {
    target[0] += 0.02 * 1e-3;  // 0.02 units/s, twice the aligner's speed
    a.step(a.reference(), target, 1e-3);
    ASSERT_FALSE(a.aligned());
  }
}

TEST(Aligner, NonFiniteTargetOrBadDtHoldsTheReference) {
  Aligner a;
  a.start(Vec3(1.0, 1.0, 1.0));
  EXPECT_EQ(a.step(Vec3(1.0, 1.0, 1.0), Vec3(kNaN, 0.0, 0.0), 1e-3), Vec3(1.0, 1.0, 1.0));
  EXPECT_FALSE(a.aligned());
  EXPECT_EQ(a.step(Vec3(1.0, 1.0, 1.0), Vec3::Zero(), 0.0), Vec3(1.0, 1.0, 1.0));
  EXPECT_EQ(a.step(Vec3(1.0, 1.0, 1.0), Vec3::Zero(), -1.0), Vec3(1.0, 1.0, 1.0));
  EXPECT_EQ(a.step(Vec3(1.0, 1.0, 1.0), Vec3::Zero(), kNaN), Vec3(1.0, 1.0, 1.0));
  // A non-finite measurement cannot start the reference.
  Aligner b;
  b.step(Vec3(kNaN, 0.0, 0.0), Vec3::Zero(), 1e-3);
  EXPECT_FALSE(b.started());
  b.start(Vec3(kNaN, 0.0, 0.0));
  EXPECT_FALSE(b.started());
}

TEST(Aligner, ParamsAreValidatedByKey) {
  AlignerParams p;
  p.max_speed[1] = 0.0;
  EXPECT_EQ(key_of([&] { Aligner a(p); }), "max_speed");
  p = {};
  p.tolerance[2] = kNaN;
  EXPECT_EQ(key_of([&] { Aligner a(p); }), "tolerance");
  p = {};
  p.settle_s = -1.0;
  EXPECT_EQ(key_of([&] { Aligner a(p); }), "settle_s");
  EXPECT_EQ(key_of([] { Aligner a; }), "<no throw>");
}

TEST(Reanchor, MapsTheMastersCurrentPoseOntoTheSlaves) {
  Reanchor r;
  EXPECT_FALSE(r.anchored());
  const Vec3 master(0.1, 0.2, 0.3), slave(-1.0, 0.5, 2.0);
  ASSERT_TRUE(r.anchor(master, slave));
  EXPECT_TRUE(r.anchored());
  EXPECT_TRUE(r.to_remote(master).isApprox(slave));
  EXPECT_TRUE(r.from_remote(slave).isApprox(master));
  // Relative motion is kept: moving the master by d moves its image by d.
  const Vec3 d(0.01, -0.02, 0.0);
  EXPECT_TRUE((r.to_remote(master + d) - slave).isApprox(d));
  EXPECT_FALSE(r.anchor(Vec3(kNaN, 0, 0), slave));  // garbage never replaces a good anchor
  EXPECT_TRUE(r.to_remote(master).isApprox(slave));
  r.clear();
  EXPECT_FALSE(r.anchored());
  EXPECT_EQ(r.to_remote(master), master);
}

TEST(Reanchor, WithReanchoringTheSlaveIsAlignedAtOnce) {
  Reanchor r;
  const Vec3 master(0.3, 0.0, 0.0), slave(0.0, 0.1, 0.0);
  r.anchor(master, slave);
  Aligner a;
  const Vec3 ref = a.step(slave, r.to_remote(master), 1e-3);
  EXPECT_TRUE(a.aligned());
  EXPECT_TRUE(ref.isApprox(slave));
}

TEST(Aligner, StepDoesNotAllocate) {
  Aligner a;
  Reanchor r;
  const std::uint64_t a0 = probe::allocations();
  Vec3 x = Vec3::Zero();
  for (int k = 0; k < 5000; ++k) {
    r.anchor(x, Vec3::Constant(0.1));
    x = a.step(x, r.to_remote(Vec3::Constant(1e-4 * k)), 1e-3);
  }
  EXPECT_EQ(probe::allocations(), a0);
  EXPECT_TRUE(x.allFinite());
}
