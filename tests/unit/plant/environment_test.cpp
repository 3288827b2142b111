#include "param_key.hpp"
#include "teleop/plant/environment.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

using namespace teleop;
using namespace teleop::plant;

namespace {
}  // namespace

TEST(Environment, FreeSpaceIsZero) {
  FreeSpace f;
  EXPECT_EQ(f.effort(1.0, core::Vec3(1, 2, 3), core::Vec3(4, 5, 6)), core::Vec3::Zero());
}

TEST(Environment, WallPushesOutOnlyWhenPenetrated) {
  SpringDamperWallParams p;
  p.axes[0] = {true, 0.3, WallSide::Above};
  p.axes[1] = {true, -0.1, WallSide::Below};
  p.stiffness = 50.0;
  p.damping = 2.0;
  SpringDamperWall w(p);
  EXPECT_EQ(w.effort(0, core::Vec3(0.29, 0.0, 0), core::Vec3(1, -1, 0)), core::Vec3::Zero());
  const core::Vec3 f = w.effort(0, core::Vec3(0.32, -0.15, 0), core::Vec3(0.1, -0.2, 0));
  EXPECT_NEAR(f.x(), -(50.0 * 0.02 + 2.0 * 0.1), 1e-12);   // pushes toward −x
  EXPECT_NEAR(f.y(), 50.0 * 0.05 + 2.0 * 0.2, 1e-12);      // pushes toward +y
  EXPECT_EQ(f.z(), 0.0);
}

TEST(Environment, WallNeverPulls) {
  SpringDamperWallParams p;
  p.axes[2] = {true, 0.0, WallSide::Above};
  p.stiffness = 10.0;
  p.damping = 5.0;
  SpringDamperWall w(p);
  // Slightly inside but retreating fast: k δ + b δ̇ < 0 -> no force, not a pull.
  EXPECT_EQ(w.effort(0, core::Vec3(0, 0, 0.01), core::Vec3(0, 0, -1.0)).z(), 0.0);
}

TEST(Environment, StiffContactIsHuntCrossley) {
  StiffContactParams p;
  p.axes[0] = {true, 0.0, WallSide::Below};
  p.stiffness = 1e4;
  p.exponent = 1.5;
  p.dissipation = 0.3;
  StiffContact c(p);
  const double d = 1e-3, v = 0.05;
  const core::Vec3 f = c.effort(0, core::Vec3(-d, 0, 0), core::Vec3(-v, 0, 0));
  EXPECT_NEAR(f.x(), 1e4 * std::pow(d, 1.5) * (1 + 0.3 * v), 1e-12);
  // Continuous at first touch even when arriving fast.
  EXPECT_NEAR(c.effort(0, core::Vec3(-1e-9, 0, 0), core::Vec3(-1.0, 0, 0)).x(), 0.0, 1e-8);
}

TEST(Environment, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] {
              SpringDamperWallParams p;
              p.axes[0].enabled = true;
              p.stiffness = -1;
              SpringDamperWall w(p);
            }),
            "stiffness");
  EXPECT_EQ(key_of([] {
              SpringDamperWallParams p;
              p.axes[0].enabled = true;
              p.damping = NAN;
              SpringDamperWall w(p);
            }),
            "damping");
  EXPECT_EQ(key_of([] { SpringDamperWall w(SpringDamperWallParams{}); }), "axes");
  EXPECT_EQ(key_of([] {
              StiffContactParams p;
              p.axes[1].enabled = true;
              p.exponent = 5;
              StiffContact c(p);
            }),
            "exponent");
  EXPECT_EQ(key_of([] {
              StiffContactParams p;
              p.axes[1] = {true, NAN, WallSide::Above};
              StiffContact c(p);
            }),
            "axes[1].position");
}
