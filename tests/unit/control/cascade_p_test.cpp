#include "param_key.hpp"
#include "teleop/control/cascade_p.hpp"

#include "teleop/core/error.hpp"
#include "teleop/plant/scara.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

using namespace teleop;
using namespace teleop::control;

namespace {
}  // namespace

TEST(CascadeP, LawIsPositionPThenCurrentP) {
  CascadeP c;
  c.set_reference(core::Vec3(1.0, 0.0, 0.0));
  core::Measurement m;
  m.position << 0.5, 0.1, 0.0;
  m.effort << 0.05, -0.02, 0.0;  // ACS714 current, A
  const core::Command u = c.step(m, core::RemoteView{}, 1e-3);
  EXPECT_NEAR(c.current_reference_A()(0), 0.32264 * 0.5, 1e-12);
  EXPECT_NEAR(u.effort(0), 2.3522 * (0.32264 * 0.5 - 0.05), 1e-12);
  EXPECT_NEAR(u.effort(1), 2.3522 * (0.32264 * -0.1 + 0.02), 1e-12);
  EXPECT_EQ(u.effort(2), 0.0);
}

// Section 3.3: one joint at a time, the other held. Both joints reach a 0.5 rad step without
// steady-state error (within the ADC's 9.2 mrad) and with a bounded overshoot.
TEST(CascadeP, EachJointSettlesOnTheScaraPlant) {
  for (int joint = 0; joint < 2; ++joint) {
    plant::ScaraParams p;
    p.locked = {joint == 1, joint == 0};
    plant::ScaraPlant arm(p);
    CascadeP c;
    core::Vec3 ref = core::Vec3::Zero();
    ref(joint) = 0.5;
    c.set_reference(ref);
    double peak = 0.0;
    for (int k = 0; k < 8000; ++k) {
      arm.step(c.step(arm.measure(), core::RemoteView{}, 1e-3), core::Vec3::Zero(), 1e-3);
      peak = std::max(peak, arm.true_position()(joint));
    }
    EXPECT_NEAR(arm.true_position()(joint), 0.5, 0.015) << "joint " << joint;
    EXPECT_LT(peak, 0.5 * 1.25) << "joint " << joint;
  }
}

TEST(CascadeP, FollowsRemoteWhenAskedAndHoldsOtherwise) {
  CascadePParams pp;
  pp.follow_remote = true;
  CascadeP c(pp);
  core::RemoteView r;
  r.valid = true;
  r.position << 0.3, -0.3, 0.0;
  c.step(core::Measurement{}, r, 1e-3);
  EXPECT_EQ(c.reference(), r.position);
  r.valid = false;
  r.position.setConstant(9.0);
  c.step(core::Measurement{}, r, 1e-3);
  EXPECT_NEAR(c.reference()(0), 0.3, 1e-15);
}

TEST(CascadeP, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] { CascadePParams p; p.current_gain_V_per_A = NAN; CascadeP c(p); }), "current_gain_V_per_A");
  EXPECT_EQ(key_of([] { CascadePParams p; p.position_gain_A_per_rad = -1; CascadeP c(p); }), "position_gain_A_per_rad");
}
