// Reduced-order velocity observer (control/velocity_observer.hpp, eq. 11–12): pole at −10 verified
// from the decay of the estimation error; accuracy against the true MMS velocity.
#include "teleop/control/velocity_observer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "teleop/core/error.hpp"
#include "teleop/plant/mms.hpp"

namespace teleop::control {
namespace {

using core::Vec3;
constexpr double kPi = std::numbers::pi;

VelocityObserverParams from(const plant::MmsParams& m) {
  VelocityObserverParams o;
  o.mass_kg = m.mass_kg;
  o.damping_Ns_per_m = m.damping_Ns_per_m();
  o.stiffness_N_per_m = m.stiffness_N_per_m();
  return o;
}

core::Command volts(const Vec3& v) {
  core::Command c;
  c.effort = v;
  return c;
}

TEST(VelocityObserver, GainPlacesThePoleAtMinusTen) {
  plant::MmsParams m;
  VelocityObserver obs(from(m));
  EXPECT_NEAR(obs.pole(), -10.0, 1e-12);
  EXPECT_NEAR(obs.gain_L(), 10.0 - 2 * 0.01 * 2 * kPi * 6.0, 1e-12);
}

TEST(VelocityObserver, ErrorDecaysAsExpMinusTenT) {
  plant::MmsParams m;
  m.hysteresis.enabled = false;   // the observer's model is then exact
  m.position_sensor.bits = 24;    // fine sensor: isolate the pole from quantisation
  plant::MmsPlant mms(m);
  VelocityObserver obs(from(m));
  const double dt = 1e-3;
  // Get the stage moving (1 Hz sine), then start the observer with v̂ = 0: e(0) = true velocity.
  auto cmd_at = [](double t) { return Vec3::Constant(5.0 + 2.0 * std::sin(2 * kPi * t)); };
  int k = 0;
  for (; k < 250; ++k) mms.step(volts(cmd_at(k * dt)), Vec3::Zero(), dt);
  obs.reset(mms.measure().position, Vec3::Zero());
  const double e0 = mms.true_velocity()(0);
  double worst = 0;
  for (int j = 1; j <= 500; ++j, ++k) {
    const core::Command c = volts(cmd_at(k * dt));
    mms.step(c, Vec3::Zero(), dt);
    Vec3 U;
    for (int i = 0; i < 3; ++i) U(i) = plant::actuator_force_N(m, mms.measure().effort(i)) / m.mass_kg;
    obs.update(mms.measure().position, U, dt);
    const double e = mms.true_velocity()(0) - obs.estimate()(0);
    const double pred = e0 * std::exp(-10.0 * j * dt);
    worst = std::max(worst, std::abs(e - pred));
    if (j % 100 == 0) std::printf("[observer] t=%.1f s  e=%.4e  e0*exp(-10t)=%.4e m/s\n", j * dt, e, pred);
  }
  std::printf("[observer] max |e - e0 exp(-10t)| = %.2e m/s (e0 = %.3e m/s)\n", worst, e0);
  EXPECT_GT(std::abs(e0), 1e-4);
  EXPECT_LT(worst, 0.01 * std::abs(e0));
}

TEST(VelocityObserver, SteadyAccuracyWithTwelveBitSensor) {
  plant::MmsParams m;
  m.hysteresis.enabled = false;
  plant::MmsPlant mms(m);
  VelocityObserver obs(from(m));
  const double dt = 1e-3;
  double se = 0, sv = 0;
  int n = 0;
  for (int k = 0; k < 5000; ++k) {
    mms.step(volts(Vec3::Constant(5.0 + 2.0 * std::sin(2 * kPi * k * dt))), Vec3::Zero(), dt);
    Vec3 U;
    for (int i = 0; i < 3; ++i) U(i) = plant::actuator_force_N(m, mms.measure().effort(i)) / m.mass_kg;
    obs.update(mms.measure().position, U, dt);
    if (k > 1000) {
      const double e = mms.true_velocity()(0) - obs.estimate()(0);
      se += e * e;
      sv += mms.true_velocity()(0) * mms.true_velocity()(0);
      ++n;
    }
  }
  const double rms_e = std::sqrt(se / n), rms_v = std::sqrt(sv / n);
  std::printf("[observer] 12-bit sensor (61 nm LSB), 1 Hz ±40 um: rms error %.3e m/s vs rms velocity %.3e m/s (%.2f %%)\n",
              rms_e, rms_v, 100 * rms_e / rms_v);
  // Quantisation noise passes with gain L ≈ 9.2: 9.2 · 61 nm/√12 per sample-bandwidth, ≈ 0.2 µm/s.
  EXPECT_LT(rms_e, 0.01 * rms_v);
}

TEST(VelocityObserver, BiasStateRemovesTheVelocityBiasOfAConstantForceError) {
  // An unmodelled constant force (here 1e-5 N pushing the stage: a strain-gauge drift or a contact
  // force hidden in eq. 13's zero band) biases the paper's observer by ΔF/(M·pole) = 2e-5 m/s; with
  // the bias state (bias_pole_rad_s = 2) the estimate is unbiased and bias_N() recovers ΔF.
  plant::MmsParams m;
  m.hysteresis.enabled = false;
  m.position_sensor.bits = 24;
  const double dF = 1e-5, dt = 1e-3;
  double bias[2] = {0, 0};
  Vec3 est_N = Vec3::Zero();
  for (int with = 0; with < 2; ++with) {
    plant::MmsPlant mms(m);
    VelocityObserverParams op = from(m);
    op.bias_pole_rad_s = with ? 2.0 : 0.0;
    VelocityObserver obs(op);
    double se = 0;
    int n = 0;
    for (int k = 0; k < 8000; ++k) {
      const Vec3 v = Vec3::Constant(5.0 + 1.0 * std::sin(2 * kPi * 0.5 * k * dt));
      mms.step(volts(v), Vec3::Constant(dF), dt);  // the external force the model does not know
      Vec3 U;
      for (int i = 0; i < 3; ++i) U(i) = plant::actuator_force_N(m, mms.measure().effort(i)) / m.mass_kg;
      obs.update(mms.measure().position, U, dt);
      if (k >= 6000) {
        se += mms.true_velocity()(0) - obs.estimate()(0);
        ++n;
      }
    }
    bias[with] = se / n;
    if (with) est_N = obs.bias_N();
  }
  std::printf("[observer] constant 1e-5 N model error: mean velocity error %.3e m/s (paper's observer, "
              "ΔF/(M·pole) = %.3e), %.3e m/s with the bias state (bias estimate %.3e N)\n",
              bias[0], dF / (m.mass_kg * 10.0), bias[1], est_N(0));
  EXPECT_NEAR(bias[0], dF / (m.mass_kg * 10.0), 0.05 * dF / (m.mass_kg * 10.0));
  EXPECT_LT(std::abs(bias[1]), 0.01 * std::abs(bias[0]));
  EXPECT_NEAR(est_N(0), dF, 0.05 * dF);
}

TEST(VelocityObserver, PoleBelowDOverMIsRejected) {
  VelocityObserverParams p;
  p.mass_kg = 1;
  p.damping_Ns_per_m = 20;
  p.pole_rad_s = 10;  // L would be −10
  try {
    VelocityObserver o(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "pole_rad_s");
  }
}

}  // namespace
}  // namespace teleop::control
