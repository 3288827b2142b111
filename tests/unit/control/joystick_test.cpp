// Joystick local mode (control/joystick.hpp): scaling 25e-3 and the static voltage map.
#include "teleop/control/joystick.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "teleop/core/error.hpp"
#include "teleop/plant/mms.hpp"

namespace teleop::control {
namespace {

using core::Vec3;

TEST(Joystick, ScalesTheStickBy25e3) {
  JoystickParams jp;
  jp.model.hysteresis.enabled = false;  // pure static map
  JoystickController ctl(jp);
  plant::MmsPlant mms(jp.model);
  core::RemoteView joy;
  joy.valid = true;
  joy.position = Vec3(2e-3, -1e-3, 0);  // 2 mm, −1 mm of stick
  for (int k = 0; k < 20000; ++k) mms.step(ctl.step(mms.measure(), joy, 1e-3), Vec3::Zero(), 1e-3);
  EXPECT_NEAR(ctl.reference_m()(0), 50e-6, 1e-15);
  EXPECT_NEAR(ctl.reference_m()(1), -25e-6, 1e-15);
  // ζ = 0.01 rings for a while; after 20 s the stage sits at the reference within ringing + D/A LSB.
  EXPECT_NEAR(mms.true_position()(0), 50e-6, 0.5e-6);
  EXPECT_NEAR(mms.true_position()(1), -25e-6, 0.5e-6);
}

TEST(Joystick, InvalidStickFreezesTheReference) {
  JoystickParams jp;
  JoystickController ctl(jp);
  plant::MmsPlant mms(jp.model);
  core::RemoteView joy;
  joy.valid = true;
  joy.position = Vec3(1e-3, 0, 0);
  ctl.step(mms.measure(), joy, 1e-3);
  joy.valid = false;
  joy.position = Vec3(4e-3, 0, 0);
  ctl.step(mms.measure(), joy, 1e-3);
  EXPECT_NEAR(ctl.reference_m()(0), 25e-6, 1e-15);
}

TEST(Joystick, BadScaleNamesTheKey) {
  JoystickParams jp;
  jp.scale = 0;
  try {
    JoystickController c(jp);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "scale");
  }
}

}  // namespace
}  // namespace teleop::control
