// Dahl compensator (control/dahl_compensator.hpp): under a 1 Hz sine in the joystick mode of
// §4.1 (voltage steering, fig. 11–12) the width of the slave's input–output loop shrinks with the
// observer-driven compensation; the deadband keeps the estimate from wandering at rest.
#include "teleop/control/dahl_compensator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "teleop/control/joystick.hpp"
#include "teleop/plant/mms.hpp"

namespace teleop::control {
namespace {

using core::Vec3;
constexpr double kPi = std::numbers::pi;

struct LoopResult {
  double width_m = 0;      ///< displacement difference at the mid input, up vs down, last cycles
  double max_dev_m = 0;    ///< max |x − x_ref| over the last cycles
};

// Joystick sine of ±2.4 mm (-> ±60 µm reference) at 1 Hz for `cycles`; loop measured on the last 3.
LoopResult run_loop(bool compensate, DahlDrive drive = DahlDrive::Command, int cycles = 10,
                    double stroke_m = 60e-6) {
  JoystickParams jp;
  jp.estimator.hysteresis_compensation = compensate;
  jp.estimator.compensator_drive = drive;
  JoystickController ctl(jp);
  plant::MmsPlant mms(jp.model);
  const double dt = 1e-3;
  const int n = cycles * 1000;
  LoopResult r;
  double up_sum = 0, down_sum = 0, prev_ref = 0, prev_x = 0;
  int ups = 0, downs = 0;
  for (int k = 1; k <= n; ++k) {
    const double t = k * dt;
    core::RemoteView joy;
    joy.valid = true;
    joy.position = Vec3(stroke_m / jp.scale * std::sin(2 * kPi * t), 0, 0);
    const core::Command c = ctl.step(mms.measure(), joy, dt);
    mms.step(c, Vec3::Zero(), dt);
    const double ref = ctl.reference_m()(0);
    const double x = mms.true_position()(0);
    if (k > n - 3000) {
      if (prev_ref < 0 && ref >= 0) {
        up_sum += prev_x + (x - prev_x) * (-prev_ref) / (ref - prev_ref);
        ++ups;
      }
      if (prev_ref > 0 && ref <= 0) {
        down_sum += prev_x + (x - prev_x) * prev_ref / (prev_ref - ref);
        ++downs;
      }
      r.max_dev_m = std::max(r.max_dev_m, std::abs(x - ref));
    }
    prev_ref = ref;
    prev_x = x;
  }
  r.width_m = std::abs(up_sum / std::max(ups, 1) - down_sum / std::max(downs, 1));
  return r;
}

TEST(DahlCompensator, ShrinksTheLoopUnderOneHertzSine) {
  const LoopResult off = run_loop(false);
  const LoopResult on = run_loop(true, DahlDrive::Command);
  const LoopResult obs = run_loop(true, DahlDrive::ObservedVelocity);
  std::printf("[dahl-comp] 1 Hz, ±60 um joystick steering: loop width at mid input: none %.3f um, "
              "command-driven %.3f um (factor %.1f), observed-velocity-driven %.3f um (factor %.1f)\n",
              off.width_m * 1e6, on.width_m * 1e6, off.width_m / on.width_m, obs.width_m * 1e6,
              off.width_m / obs.width_m);
  std::printf("[dahl-comp] max |x - x_ref|: none %.3f um, command-driven %.3f um, observed-velocity-driven %.3f um\n",
              off.max_dev_m * 1e6, on.max_dev_m * 1e6, obs.max_dev_m * 1e6);
  EXPECT_GT(off.width_m, 10e-6);
  EXPECT_LT(on.width_m, off.width_m / 5.0);
  EXPECT_LT(on.max_dev_m, off.max_dev_m);
  // Observed-velocity drive is reported, not asserted: in open-loop steering it is a feedback of the
  // measured motion through a model that is resonant in path, and it excites the ζ = 0.01 stage.
}

TEST(DahlCompensator, ShrinksTheLoopAtEveryStroke) {
  // Re-check against the first-order plant model at the strokes of plant/mms_test (1 Hz, open loop).
  std::printf("[dahl-comp] stroke | loop width uncompensated | command-driven | observed-velocity-driven | "
              "max |x - x_ref| uncompensated | command-driven (um)\n");
  for (double X : {10e-6, 20e-6, 40e-6, 60e-6, 80e-6, 100e-6}) {
    const LoopResult off = run_loop(false, DahlDrive::Command, 10, X);
    const LoopResult on = run_loop(true, DahlDrive::Command, 10, X);
    const LoopResult obs = run_loop(true, DahlDrive::ObservedVelocity, 10, X);
    std::printf("[dahl-comp] ±%3.0f | %.3f | %.3f | %.3f | %.3f | %.3f\n", X * 1e6, off.width_m * 1e6,
                on.width_m * 1e6, obs.width_m * 1e6, off.max_dev_m * 1e6, on.max_dev_m * 1e6);
    EXPECT_LT(on.width_m, off.width_m / 5.0) << "stroke " << X;
    // At ±100 µm the compensated drive would need the stroke plus the loop's half-height, beyond the
    // 0–10 V D/A: the command clips at the reversals and the deviation is not smaller there.
    if (X < 100e-6) {
      EXPECT_LT(on.max_dev_m, off.max_dev_m) << "stroke " << X;
    }
  }
}

TEST(DahlCompensator, DeadbandStopsNoiseFromWanderingTheEstimate) {
  DahlCompensatorParams p;
  DahlCompensator with_db(p);
  p.deadband_mps = 0;
  DahlCompensator without_db(p);
  // Saturate the branch, then dither ±2 µm/s (observer noise level) for 10 s.
  for (int k = 0; k < 2000; ++k) {
    with_db.step(Vec3::Constant(2e-4), 1e-3);
    without_db.step(Vec3::Constant(2e-4), 1e-3);
  }
  const double start = with_db.estimate_N()(0);
  for (int k = 0; k < 10000; ++k) {
    const Vec3 v = Vec3::Constant((k % 2 ? 2e-6 : -2e-6));
    with_db.step(v, 1e-3);
    without_db.step(v, 1e-3);
  }
  std::printf("[dahl-comp] after 10 s of ±2 um/s dither: with deadband %.3e N, without %.3e N (start %.3e N)\n",
              with_db.estimate_N()(0), without_db.estimate_N()(0), start);
  EXPECT_DOUBLE_EQ(with_db.estimate_N()(0), start);
  EXPECT_LT(std::abs(without_db.estimate_N()(0)), 0.9 * std::abs(start));
}

TEST(DahlCompensator, DisabledEstimatesZero) {
  DahlCompensatorParams p;
  p.enabled = false;
  DahlCompensator c(p);
  EXPECT_EQ(c.step(Vec3::Constant(1e-3), 1.0), Vec3::Zero());
}

}  // namespace
}  // namespace teleop::control
