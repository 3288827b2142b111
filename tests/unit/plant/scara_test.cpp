#include "param_key.hpp"
#include "teleop/plant/scara.hpp"

#include "teleop/core/error.hpp"
#include "teleop/plant/environment.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <functional>
#include <string>

using namespace teleop;
using namespace teleop::plant;

namespace {
core::Command volts(double v1, double v2) {
  core::Command c;
  c.effort << v1, v2, 0.0;
  return c;
}
}  // namespace

// Hand-computed from Table 1: x = 0.16 + 0.21 c1 + 0.24 c12, y = 0.21 s1 + 0.24 s12, z = 0.27.
TEST(ScaraKinematics, ForwardKinematicsFromDhTable) {
  struct Case { double t1, t2, x, y; };
  const Case cases[] = {{0, 0, 0.61, 0.0},
                        {std::numbers::pi / 2, 0, 0.16, 0.45},
                        {0, std::numbers::pi / 2, 0.37, 0.24},
                        {std::numbers::pi / 2, -std::numbers::pi / 2, 0.40, 0.21},
                        {std::numbers::pi, 0, -0.29, 0.0},
                        {std::numbers::pi / 6, std::numbers::pi / 3, 0.16 + 0.21 * std::sqrt(3.0) / 2, 0.105 + 0.24}};
  for (const auto& c : cases) {
    const core::Vec3 p = scara_forward_kinematics(c.t1, c.t2);
    EXPECT_NEAR(p.x(), c.x, 1e-12) << c.t1 << "," << c.t2;
    EXPECT_NEAR(p.y(), c.y, 1e-12) << c.t1 << "," << c.t2;
    EXPECT_NEAR(p.z(), 0.27, 1e-12);
  }
  // Orientation: rotation about z by θ1 + θ2 (the printed eq. 1's c1c2 − s1c2 would not be).
  const Eigen::Matrix4d t = scara_transform(0.3, 0.5);
  EXPECT_NEAR(t(0, 0), std::cos(0.8), 1e-12);
  EXPECT_NEAR(t(1, 0), std::sin(0.8), 1e-12);
  EXPECT_NEAR(t(2, 2), 1.0, 1e-12);
}

TEST(ScaraKinematics, JacobianMatchesFiniteDifference) {
  const double t1 = 0.4, t2 = -1.1, h = 1e-6;
  const Eigen::Matrix2d j = scara_jacobian(t1, t2);
  const core::Vec3 d1 = (scara_forward_kinematics(t1 + h, t2) - scara_forward_kinematics(t1 - h, t2)) / (2 * h);
  const core::Vec3 d2 = (scara_forward_kinematics(t1, t2 + h) - scara_forward_kinematics(t1, t2 - h)) / (2 * h);
  EXPECT_NEAR(j(0, 0), d1.x(), 1e-8);
  EXPECT_NEAR(j(1, 0), d1.y(), 1e-8);
  EXPECT_NEAR(j(0, 1), d2.x(), 1e-8);
  EXPECT_NEAR(j(1, 1), d2.y(), 1e-8);
}

TEST(ScaraInertiaChoice, Joint2MatchesTheIdentifiedInertia) {
  const ScaraParams p;
  EXPECT_NEAR(p.p2_kg_m2 + p.rotor_inertia_kg_m2, identified_inertia_kg_m2(), 1e-12);
  EXPECT_NEAR(p.p1_kg_m2, 7.321e-3, 1e-6);
  EXPECT_NEAR(p.p3_kg_m2, 9.632e-4, 1e-7);
  const ScaraInertia bar = scara_inertia_from_links(0.0, 0.03, 0.0);
  EXPECT_NEAR(bar.p2_kg_m2, 0.03 * 0.24 * 0.24 / 3, 1e-15);
  EXPECT_NEAR(bar.p3_kg_m2, 0.03 * 0.21 * 0.12, 1e-15);
}

// Joint 1 held (the paper's identification setting): ω2/V2 is eq. 9 including its dead time.
TEST(ScaraPlant, Joint2VoltageStepReproducesEq9) {
  ScaraParams p;
  p.locked = {true, false};
  p.dac_bits = 0;
  ScaraPlant arm(p);
  LtiSystem eq9(identified_speed_model(), p.substep_s);
  DeadTime dead(0.049, p.substep_s);
  const double v = 2.0;
  double max_err = 0.0;
  for (int k = 0; k < 1000; ++k) {  // 1 s at 1 kHz; the reference at the 0.1 ms sub-step
    arm.step(volts(0.0, v), core::Vec3::Zero(), 1e-3);
    double w_ref = 0.0;
    for (int s = 0; s < 10; ++s) w_ref = eq9.step(dead.push(v));
    max_err = std::max(max_err, std::abs(arm.true_velocity()(1) - w_ref));
    if (k == 47) {
      EXPECT_EQ(arm.true_velocity()(1), 0.0) << "dead time: no motion before 0.049 s";
    }
    if (k == 59) {
      EXPECT_GT(arm.true_velocity()(1), 0.05) << "moving 10 ms after the dead time";
    }
  }
  EXPECT_LT(max_err, 1e-3 * v * 1458.0 / 480.2);
  EXPECT_NEAR(arm.true_velocity()(1), v * 1458.0 / 480.2, 1e-3);  // DC gain 3.036 rad/s/V
  EXPECT_EQ(arm.true_velocity()(0), 0.0);
  // The velocity estimate (quantised pot, 10 Hz filter) agrees at steady state.
  EXPECT_NEAR(arm.measure().velocity(1), v * 1458.0 / 480.2, 0.05);
}

// Both joints held (stalled rotor, eq. 7): the ACS714 reading follows 1/(0.115 s + 2.113) with
// the 0.056 s total dead time.
TEST(ScaraPlant, StalledCurrentReproducesEq7) {
  ScaraParams p;
  p.locked = {true, true};
  p.dac_bits = 0;
  ScaraPlant arm(p);
  const double v = 3.0, lsb_A = 10.0 / 4096 / 0.1;
  for (int k = 1; k <= 400; ++k) {
    arm.step(volts(v, 0.0), core::Vec3::Zero(), 1e-3);
    const double t = k * 1e-3;
    const double ideal = t <= 0.056 ? 0.0 : v / 2.113 * (1.0 - std::exp(-(t - 0.056) * 2.113 / 0.115));
    EXPECT_NEAR(arm.measured_current_A()(0), ideal, 0.6 * lsb_A + 1e-3) << "t=" << t;
  }
}

// Unforced, frictionless, motors open-circuited (Ke = 0, B = 0): kinetic energy is conserved.
TEST(ScaraPlant, UnforcedFrictionlessArmConservesEnergy) {
  ScaraParams p;
  p.motor.viscous_friction_Nm_s_per_rad = 0.0;
  p.motor.back_emf_V_s_per_rad = 0.0;
  ScaraPlant arm(p);
  for (int k = 0; k < 50; ++k) arm.step(volts(0, 0), core::Vec3(0.02, -0.01, 0.0), 1e-3);  // kick
  const double e0 = arm.kinetic_energy_J();
  ASSERT_GT(e0, 1e-4);
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    arm.step(volts(0, 0), core::Vec3::Zero(), 1e-3);
    worst = std::max(worst, std::abs(arm.kinetic_energy_J() - e0) / e0);
  }
  EXPECT_LT(worst, 1e-7);
  EXPECT_GT(std::abs(arm.true_velocity()(1)), 0.1) << "the elbow swings (Coriolis coupling active)";
}

TEST(ScaraPlant, VoltageIsClampedToTheSupply) {
  ScaraPlant arm;
  arm.step(volts(100.0, -100.0), core::Vec3::Zero(), 1e-3);
  EXPECT_DOUBLE_EQ(arm.applied_voltage_V()(0), 12.0);
  EXPECT_DOUBLE_EQ(arm.applied_voltage_V()(1), -12.0);
  arm.step(volts(NAN, 1.0), core::Vec3::Zero(), 1e-3);
  EXPECT_DOUBLE_EQ(arm.applied_voltage_V()(0), 0.0);
}

TEST(ScaraPlant, PotentiometerAdcQuantisesTheAngle) {
  ScaraParams p;
  p.initial_position_rad = {0.7, -1.3};
  ScaraPlant arm(p);
  const double lsb_rad = 10.0 / 4096 * (6 * std::numbers::pi / 5);  // 9.2 mrad
  for (int k = 0; k < 100; ++k) arm.step(volts(0, 0), core::Vec3::Zero(), 1e-3);
  for (int j = 0; j < 2; ++j) {
    const double m = arm.measure().position(j);
    EXPECT_NEAR(m, arm.true_position()(j), 0.5 * lsb_rad + 1e-9);
    EXPECT_NEAR(std::remainder(m / lsb_rad, 1.0), 0.0, 1e-6) << "on the ADC grid";
  }
  EXPECT_EQ(arm.measure().position(2), 0.0);
}

TEST(ScaraPlant, AntiAliasingFilterLagsTheAngle) {
  // A sudden 0.5 rad jump (via reset of the truth would be unphysical) — use a fast constant
  // velocity and check the 10 ms RC lag: measured ≈ true − ω·RC.
  ScaraParams p;
  p.locked = {true, false};
  p.adc_bits = 0;
  ScaraPlant arm(p);
  for (int k = 0; k < 500; ++k) arm.step(volts(0.0, 1.0), core::Vec3::Zero(), 1e-3);
  const double w = arm.true_velocity()(1);
  const double rc = 1.0 / (2 * std::numbers::pi * 15.9);
  EXPECT_NEAR(arm.true_position()(1) - arm.measure().position(1), w * rc, 0.02 * w * rc);
}

TEST(ScaraPlant, StepIsSubstepExactForNonMultipleDt) {
  ScaraPlant a, b;
  for (int k = 0; k < 100; ++k) a.step(volts(2, 1), core::Vec3::Zero(), 1e-3);
  for (int k = 0; k < 40; ++k) b.step(volts(2, 1), core::Vec3::Zero(), 2.5e-3);
  EXPECT_NEAR(a.time_s(), b.time_s(), 1e-12);
  EXPECT_NEAR(a.true_position()(0), b.true_position()(0), 1e-12);
}

TEST(ScaraPlant, CartesianWallActsThroughJacobianTranspose) {
  SpringDamperWallParams wp;
  wp.axes[0] = {true, 0.55, WallSide::Above};  // a wall at x = 0.55 m; the arm reaches 0.61
  wp.stiffness = 100.0;
  wp.damping = 0.0;
  ScaraCartesianEnvironment env(std::make_unique<SpringDamperWall>(wp));
  const core::Vec3 tau = env.effort(0.0, core::Vec3(0.0, 0.3, 0.0), core::Vec3::Zero());
  const core::Vec3 x = scara_forward_kinematics(0.0, 0.3);
  const double fx = -100.0 * (x.x() - 0.55);
  EXPECT_NEAR(env.last_force_N().x(), fx, 1e-12);
  const Eigen::Matrix2d j = scara_jacobian(0.0, 0.3);
  EXPECT_NEAR(tau(0), j(0, 0) * fx, 1e-12);
  EXPECT_NEAR(tau(1), j(0, 1) * fx, 1e-12);
}

TEST(ScaraPlant, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] { ScaraParams p; p.p2_kg_m2 = -1; ScaraPlant a(p); }), "p2_kg_m2");
  EXPECT_EQ(key_of([] { ScaraParams p; p.motor.resistance_ohm = NAN; ScaraPlant a(p); }), "motor.resistance_ohm");
  EXPECT_EQ(key_of([] { ScaraParams p; p.p3_kg_m2 = 1.0; ScaraPlant a(p); }), "inertia");
  EXPECT_EQ(key_of([] { ScaraParams p; p.pot_filter_hz = 0; ScaraPlant a(p); }), "pot_filter_hz");
  EXPECT_EQ(key_of([] { ScaraParams p; p.substep_s = 0.008; ScaraPlant a(p); }), "substep_s");
  EXPECT_EQ(key_of([] { ScaraCartesianEnvironment e(nullptr); }), "inner");
}
