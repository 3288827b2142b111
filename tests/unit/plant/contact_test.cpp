// Micro-object contact (plant/contact.hpp): unilateral, 1e-4 N at 1 µm, validation.
#include "teleop/plant/contact.hpp"

#include <gtest/gtest.h>

#include "teleop/core/error.hpp"

namespace teleop::plant {
namespace {

using core::Vec3;

TEST(Contact, FreeBeforeTheSurface) {
  ContactSurface c(ContactParams{});
  EXPECT_EQ(c.effort(0, Vec3(19e-6, 0, 0), Vec3(1e-3, 0, 0)), Vec3::Zero());
}

TEST(Contact, OneMicronGivesTenToTheMinusFourNewton) {
  ContactParams p;
  p.damping_Ns_per_m = 0;
  ContactSurface c(p);
  const Vec3 e = c.effort(0, Vec3(21e-6, 5e-6, 0), Vec3::Zero());
  EXPECT_NEAR(e(0), -1e-4, 1e-12);  // pushes the probe back out (−x)
  EXPECT_EQ(e(1), 0.0);
  EXPECT_NEAR(c.penetration_m(Vec3(21e-6, 0, 0)), 1e-6, 1e-15);
}

TEST(Contact, OnlyPushesNeverPulls) {
  ContactSurface c(ContactParams{});
  // Withdrawing fast at small indentation: k δ + b δ̇ < 0 would pull; it must be clipped to 0.
  const Vec3 e = c.effort(0, Vec3(20.1e-6, 0, 0), Vec3(-1e-2, 0, 0));
  EXPECT_EQ(e(0), 0.0);
  // Pressing in adds the damper
  const Vec3 e2 = c.effort(0, Vec3(21e-6, 0, 0), Vec3(1e-3, 0, 0));
  EXPECT_NEAR(e2(0), -(1e-4 + 0.02 * 1e-3), 1e-12);
}

TEST(Contact, NegativeDirectionAndOtherAxis) {
  ContactParams p;
  p.axis = 2;
  p.direction = -1;
  p.surface_m = -10e-6;
  p.damping_Ns_per_m = 0;
  ContactSurface c(p);
  EXPECT_EQ(c.effort(0, Vec3(0, 0, -9e-6), Vec3::Zero()), Vec3::Zero());
  EXPECT_NEAR(c.effort(0, Vec3(0, 0, -12e-6), Vec3::Zero())(2), +2e-4, 1e-12);
}

TEST(Contact, ValidationNamesTheKey) {
  ContactParams p;
  p.stiffness_N_per_m = -1;
  try {
    ContactSurface c(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "stiffness_N_per_m");
  }
  p = ContactParams{};
  p.axis = 3;
  EXPECT_THROW(ContactSurface{p}, core::ParamError);
  p = ContactParams{};
  p.direction = 0;
  EXPECT_THROW(ContactSurface{p}, core::ParamError);
}

}  // namespace
}  // namespace teleop::plant
