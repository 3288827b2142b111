// PHANToM master (plant/phantom.hpp): mass–damper response, force limit, workspace, encoder.
#include "teleop/plant/phantom.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::plant {
namespace {

using core::Vec3;

core::Command force(const Vec3& f) {
  core::Command c;
  c.effort = f;
  return c;
}

TEST(Phantom, MassDamperResponseIsExact) {
  PhantomParams p;
  p.encoder_resolution_m = 0;
  PhantomPlant m(p);
  for (int k = 0; k < 100; ++k) m.step(force(Vec3(0.1, 0, 0)), Vec3::Zero(), 1e-3);
  const double a = p.damping_Ns_per_m / p.mass_kg, t = 0.1, vinf = 0.1 / p.damping_Ns_per_m;
  EXPECT_NEAR(m.true_velocity()(0), vinf * (1 - std::exp(-a * t)), 1e-12);
  EXPECT_NEAR(m.true_position()(0), vinf * t - vinf * (1 - std::exp(-a * t)) / a, 1e-12);
}

TEST(Phantom, ForceLimitKeepsDirection) {
  PhantomPlant m(PhantomParams::omni());
  m.step(force(Vec3(3, 4, 0)), Vec3::Zero(), 1e-3);
  EXPECT_NEAR(m.applied_force_N().norm(), 3.3, 1e-12);
  EXPECT_NEAR(m.applied_force_N()(0) / m.applied_force_N()(1), 0.75, 1e-12);
  PhantomPlant d(PhantomParams::desktop());
  d.step(force(Vec3(0, 0, 10)), Vec3::Zero(), 1e-3);
  EXPECT_NEAR(d.applied_force_N().norm(), 7.9, 1e-12);
}

TEST(Phantom, WorkspaceStops) {
  PhantomPlant m(PhantomParams::omni());
  for (int k = 0; k < 2000; ++k) m.step(force(Vec3(0, 0, 0)), Vec3(0, 0, 2.0), 1e-3);  // the hand pushes
  EXPECT_DOUBLE_EQ(m.true_position()(2), 0.035);
  EXPECT_DOUBLE_EQ(m.true_velocity()(2), 0.0);
}

TEST(Phantom, EncoderQuantisesAndVelocityIsFiltered) {
  PhantomPlant m(PhantomParams::omni());
  const double res = 0.0254 / 450;
  for (int k = 0; k < 500; ++k) m.step(force(Vec3(0.02, 0, 0)), Vec3::Zero(), 1e-3);
  const auto y = m.measure();
  EXPECT_NEAR(std::fmod(std::abs(y.position(0)) / res + 1e-9, 1.0), 0.0, 1e-6);
  EXPECT_LE(std::abs(y.position(0) - m.true_position()(0)), 0.5 * res + 1e-15);
  EXPECT_NEAR(y.velocity(0), m.true_velocity()(0), 0.15 * m.true_velocity()(0));
  EXPECT_EQ(y.force, Vec3::Zero());  // no force sensor on the PHANToM
}

TEST(Phantom, ValidationNamesTheKey) {
  PhantomParams p;
  p.force_limit_N = 0;
  try {
    PhantomPlant m(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "force_limit_N");
  }
  p = PhantomParams{};
  p.workspace_max_m(1) = -1;
  EXPECT_THROW(PhantomPlant{p}, core::ParamError);
}

}  // namespace
}  // namespace teleop::plant
