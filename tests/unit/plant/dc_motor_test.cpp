#include "teleop/plant/dc_motor.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

using namespace teleop::plant;

// The derived physical parameters must reproduce eq. 9's coefficients through eq. 8.
TEST(DcMotor, DerivedParametersReproduceEq9) {
  double j = 0.0;
  const DcMotorParams p = motor_from_identification({}, &j);
  EXPECT_NEAR(p.torque_constant_Nm_per_A, 0.131425, 1e-5);
  EXPECT_NEAR(j, 7.838e-4, 1e-6);
  EXPECT_NEAR(p.viscous_friction_Nm_s_per_rad / j, 34.08 - 2.113 / 0.115, 1e-9);  // B/J ≈ 15.7
  const double jla = j * p.inductance_H;
  EXPECT_NEAR(p.torque_constant_Nm_per_A / jla, 1458.0, 1e-6);
  EXPECT_NEAR((j * p.resistance_ohm + p.viscous_friction_Nm_s_per_rad * p.inductance_H) / jla, 34.08, 1e-9);
  EXPECT_NEAR((p.viscous_friction_Nm_s_per_rad * p.resistance_ohm +
               p.back_emf_V_s_per_rad * p.torque_constant_Nm_per_A) / jla, 480.2, 1e-6);
  EXPECT_DOUBLE_EQ(p.input_delay_s, 0.049);
  EXPECT_NEAR(p.input_delay_s + p.current_sensor_delay_s, 0.056, 1e-12);
}

TEST(DcMotor, PhysicalModelDcGainEqualsIdentified) {
  const DcMotorParams p = motor_from_identification();
  const auto phys = dc_gain(dc_motor_model(p, identified_inertia_kg_m2()));
  const auto id = dc_gain(identified_speed_model());
  EXPECT_NEAR(phys(0, 0), id(0, 0), 1e-9);                                   // ω/V
  EXPECT_NEAR(dc_gain(identified_current_model())(0, 0), 1.0 / 2.113, 1e-12);  // stalled I/V
}

TEST(DcMotor, BadParamsNameTheKey) {
  DcMotorParams p;
  p.resistance_ohm = -1.0;
  try {
    validate(p, "motor.");
    FAIL();
  } catch (const teleop::core::ParamError& e) {
    EXPECT_EQ(e.key(), "motor.resistance_ohm");
  }
}
