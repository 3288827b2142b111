#include "teleop/plant/dc_motor.hpp"

#include "teleop/core/error.hpp"

namespace teleop::plant {

void validate(const DcMotorParams& p, const std::string& prefix) {
  core::require_positive(prefix + "resistance_ohm", p.resistance_ohm);
  core::require_positive(prefix + "inductance_H", p.inductance_H);
  core::require_positive(prefix + "torque_constant_Nm_per_A", p.torque_constant_Nm_per_A);
  core::require_nonnegative(prefix + "back_emf_V_s_per_rad", p.back_emf_V_s_per_rad);
  core::require_nonnegative(prefix + "viscous_friction_Nm_s_per_rad", p.viscous_friction_Nm_s_per_rad);
  core::require_range(prefix + "input_delay_s", p.input_delay_s, 0.0, 1.0);
  core::require_range(prefix + "current_sensor_delay_s", p.current_sensor_delay_s, 0.0, 1.0);
}

namespace {
void validate_id(const DcMotorIdentification& id) {
  core::require_positive("resistance_ohm", id.resistance_ohm);
  core::require_positive("inductance_H", id.inductance_H);
  core::require_nonnegative("current_delay_s", id.current_delay_s);
  core::require_positive("speed_gain", id.speed_gain);
  core::require_positive("speed_a1_per_s", id.speed_a1_per_s);
  core::require_positive("speed_a0_per_s2", id.speed_a0_per_s2);
  core::require_nonnegative("speed_delay_s", id.speed_delay_s);
}
}  // namespace

DcMotorParams motor_from_identification(const DcMotorIdentification& id, double* inertia) {
  validate_id(id);
  const double ra_la = id.resistance_ohm / id.inductance_H;
  const double b_over_j = id.speed_a1_per_s - ra_la;             // from the s¹ coefficient
  if (!(b_over_j >= 0.0)) throw core::ParamError("speed_a1_per_s", "implies negative friction (a1 < Ra/La)");
  const double kek_over_jla = id.speed_a0_per_s2 - b_over_j * ra_la;  // from the s⁰ coefficient
  if (!(kek_over_jla > 0.0)) throw core::ParamError("speed_a0_per_s2", "implies Ke·Kt <= 0");
  const double ke = kek_over_jla / id.speed_gain;  // Ke = (Ke Kt/(J La)) / (Kt/(J La))
  const double j = ke / (id.speed_gain * id.inductance_H);  // with Kt = Ke
  DcMotorParams p;
  p.resistance_ohm = id.resistance_ohm;
  p.inductance_H = id.inductance_H;
  p.torque_constant_Nm_per_A = ke;
  p.back_emf_V_s_per_rad = ke;
  p.viscous_friction_Nm_s_per_rad = b_over_j * j;
  p.input_delay_s = id.speed_delay_s;
  p.current_sensor_delay_s = id.current_delay_s > id.speed_delay_s ? id.current_delay_s - id.speed_delay_s : 0.0;
  if (inertia != nullptr) *inertia = j;
  return p;
}

double identified_inertia_kg_m2(const DcMotorIdentification& id) {
  double j = 0.0;
  motor_from_identification(id, &j);
  return j;
}

StateSpace identified_speed_model(const DcMotorIdentification& id) {
  validate_id(id);
  return tf_to_ss({id.speed_gain}, {1.0, id.speed_a1_per_s, id.speed_a0_per_s2});
}

StateSpace identified_current_model(const DcMotorIdentification& id) {
  validate_id(id);
  return tf_to_ss({1.0}, {id.inductance_H, id.resistance_ohm});
}

StateSpace dc_motor_model(const DcMotorParams& p, double inertia_kg_m2) {
  validate(p);
  core::require_positive("inertia_kg_m2", inertia_kg_m2);
  StateSpace s;
  s.A.resize(2, 2);
  s.A << -p.viscous_friction_Nm_s_per_rad / inertia_kg_m2, p.torque_constant_Nm_per_A / inertia_kg_m2,
      -p.back_emf_V_s_per_rad / p.inductance_H, -p.resistance_ohm / p.inductance_H;
  s.B.resize(2, 1);
  s.B << 0.0, 1.0 / p.inductance_H;
  s.C = Eigen::MatrixXd::Identity(2, 2);
  s.D = Eigen::MatrixXd::Zero(2, 1);
  return s;
}

}  // namespace teleop::plant
