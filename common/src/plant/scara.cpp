#include "teleop/plant/scara.hpp"

#include "teleop/core/error.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <string>

namespace teleop::plant {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Table 1 of the paper: (α_{i−1}, a_{i−1}, d_i).
constexpr double kDhA0_m = 0.16, kDhD1_m = 0.27, kDhA1_m = 0.21, kDhA2_m = 0.24;
}  // namespace

Eigen::Matrix4d dh_modified(double alpha_rad, double a_m, double d_m, double theta_rad) {
  const double ca = std::cos(alpha_rad), sa = std::sin(alpha_rad);
  const double ct = std::cos(theta_rad), st = std::sin(theta_rad);
  Eigen::Matrix4d t;
  // Craig (3.6): RotX(α) TransX(a) RotZ(θ) TransZ(d).
  t << ct, -st, 0.0, a_m,
       st * ca, ct * ca, -sa, -sa * d_m,
       st * sa, ct * sa, ca, ca * d_m,
       0.0, 0.0, 0.0, 1.0;
  return t;
}

Eigen::Matrix4d scara_transform(double theta1_rad, double theta2_rad) {
  return dh_modified(0.0, kDhA0_m, kDhD1_m, theta1_rad) * dh_modified(0.0, kDhA1_m, 0.0, theta2_rad) *
         dh_modified(0.0, kDhA2_m, 0.0, 0.0);
}

core::Vec3 scara_forward_kinematics(double theta1_rad, double theta2_rad) {
  return scara_transform(theta1_rad, theta2_rad).block<3, 1>(0, 3);
}

Eigen::Matrix2d scara_jacobian(double theta1_rad, double theta2_rad) {
  const double s1 = std::sin(theta1_rad), c1 = std::cos(theta1_rad);
  const double s12 = std::sin(theta1_rad + theta2_rad), c12 = std::cos(theta1_rad + theta2_rad);
  Eigen::Matrix2d j;
  j << -kDhA1_m * s1 - kDhA2_m * s12, -kDhA2_m * s12,
        kDhA1_m * c1 + kDhA2_m * c12,  kDhA2_m * c12;
  return j;
}

ScaraInertia scara_inertia_from_links(double m1_kg, double m2_kg, double elbow_mass_kg, double a1_m, double a2_m) {
  core::require_nonnegative("m1_kg", m1_kg);
  core::require_positive("m2_kg", m2_kg);
  core::require_nonnegative("elbow_mass_kg", elbow_mass_kg);
  core::require_positive("a1_m", a1_m);
  core::require_positive("a2_m", a2_m);
  const double p2 = m2_kg * a2_m * a2_m / 3.0;
  return ScaraInertia{m1_kg * a1_m * a1_m / 3.0 + (elbow_mass_kg + m2_kg) * a1_m * a1_m + p2, p2,
                      m2_kg * a1_m * a2_m / 2.0};
}

ScaraInertia scara_default_inertia() {
  constexpr double kJr = 5.0e-5;  // must equal ScaraParams::rotor_inertia_kg_m2's default
  const double j_total = identified_inertia_kg_m2();
  const double m2 = 3.0 * (j_total - kJr) / (kDhA2_m * kDhA2_m);  // p2 + Jr = J(eq. 9)
  const double m1 = m2 * kDhA1_m / kDhA2_m;                       // same bar section
  return scara_inertia_from_links(m1, m2, 0.10, kDhA1_m, kDhA2_m);
}

void validate(const ScaraParams& p) {
  core::require_positive("p1_kg_m2", p.p1_kg_m2);
  core::require_positive("p2_kg_m2", p.p2_kg_m2);
  core::require_nonnegative("p3_kg_m2", p.p3_kg_m2);
  core::require_nonnegative("rotor_inertia_kg_m2", p.rotor_inertia_kg_m2);
  // det(M + Jr I) is concave in c2, so checking c2 = ±1 covers every θ2.
  for (double c2 : {-1.0, 1.0}) {
    const double m11 = p.p1_kg_m2 + 2.0 * p.p3_kg_m2 * c2 + p.rotor_inertia_kg_m2;
    const double m22 = p.p2_kg_m2 + p.rotor_inertia_kg_m2;
    const double m12 = p.p2_kg_m2 + p.p3_kg_m2 * c2;
    if (!(m11 > 0.0) || !(m11 * m22 - m12 * m12 > 0.0)) {
      throw core::ParamError("inertia", "p1, p2, p3 give a mass matrix that is not positive definite (need p1 > p2 + ...)");
    }
  }
  validate(p.motor, "motor.");
  core::require_positive("supply_V", p.supply_V);
  core::require_range("dac_bits", p.dac_bits, 0, 24);
  core::require_positive("pot_rad_per_V", p.pot_rad_per_V);
  core::require_positive("pot_supply_V", p.pot_supply_V);
  core::require_positive("pot_filter_hz", p.pot_filter_hz);
  core::require_nonnegative("pot_noise_V", p.pot_noise_V);
  core::require_range("adc_bits", p.adc_bits, 0, 24);
  core::require_positive("adc_range_V", p.adc_range_V);
  core::require_positive("current_sensor_V_per_A", p.current_sensor_V_per_A);
  core::require_positive("velocity_filter_hz", p.velocity_filter_hz);
  core::require_range("substep_s", p.substep_s, 1e-6, 1e-2);
  // The filter pole must be resolved by the sub-step for RK4 to be accurate.
  if (2.0 * kPi * p.pot_filter_hz * p.substep_s > 0.5) {
    throw core::ParamError("substep_s", "too large for pot_filter_hz (need 2π·fc·h <= 0.5)");
  }
  for (int j = 0; j < 2; ++j) {
    core::require_range("initial_position_rad[" + std::to_string(j) + "]", p.initial_position_rad[j], -1e3, 1e3);
  }
}

ScaraPlant::ScaraPlant(const ScaraParams& p)
    : p_((validate(p), p)),
      input_delay_(p.motor.input_delay_s, p.substep_s, 2),
      current_delay_(p.motor.current_sensor_delay_s, p.substep_s, 2),
      rng_(p.seed) {
  dac_lsb_V_ = p_.dac_bits > 0 ? 2.0 * p_.supply_V / std::ldexp(1.0, p_.dac_bits) : 0.0;
  adc_lsb_V_ = p_.adc_bits > 0 ? 2.0 * p_.adc_range_V / std::ldexp(1.0, p_.adc_bits) : 0.0;
  filter_rate_ = 2.0 * kPi * p_.pot_filter_hz;
  reset(p_.initial_position_rad);
}

void ScaraPlant::reset(const std::array<double, 2>& position_rad) {
  x_.setZero();
  x_(0) = position_rad[0];
  x_(1) = position_rad[1];
  x_(6) = pot_voltage(x_(0));
  x_(7) = pot_voltage(x_(1));
  input_delay_.reset(0.0);
  current_delay_.reset(0.0);
  current_delayed_.setZero();
  v_cmd_.setZero();
  ext_.setZero();
  substeps_ = 0;
  requested_s_ = 0.0;
  vel_est_.setZero();
  sample_sensors(0.0);
}

double ScaraPlant::pot_voltage(double theta) const {
  // Wiper voltage; the ends of the track clamp it (a 3-turn pot cannot report beyond ±3π).
  return std::clamp(0.5 * p_.pot_supply_V + theta / p_.pot_rad_per_V, 0.0, p_.pot_supply_V);
}

double ScaraPlant::adc(double volts) const {
  const double v = std::clamp(volts, -p_.adc_range_V, p_.adc_range_V);
  if (adc_lsb_V_ <= 0.0) return v;
  return std::min(std::round(v / adc_lsb_V_) * adc_lsb_V_, p_.adc_range_V - adc_lsb_V_);
}

Eigen::Matrix2d ScaraPlant::mass(double theta2) const {
  const double c2 = std::cos(theta2);
  Eigen::Matrix2d m;
  m << p_.p1_kg_m2 + 2.0 * p_.p3_kg_m2 * c2 + p_.rotor_inertia_kg_m2, p_.p2_kg_m2 + p_.p3_kg_m2 * c2,
       p_.p2_kg_m2 + p_.p3_kg_m2 * c2, p_.p2_kg_m2 + p_.rotor_inertia_kg_m2;
  return m;
}

Eigen::Matrix2d ScaraPlant::mass_matrix() const { return mass(x_(1)); }

double ScaraPlant::kinetic_energy_J() const {
  const Eigen::Vector2d w = x_.segment<2>(2);
  return 0.5 * w.dot(mass(x_(1)) * w);
}

ScaraPlant::State ScaraPlant::deriv(const State& x, const Eigen::Vector2d& v, const Eigen::Vector2d& tau_ext,
                                    const Eigen::Vector2d& wiper_noise) const {
  const auto& m = p_.motor;
  const double s2 = std::sin(x(1));
  const double w1 = x(2), w2 = x(3);
  const Eigen::Vector2d w = x.segment<2>(2);
  const Eigen::Vector2d cur = x.segment<2>(4);
  const Eigen::Vector2d coriolis(-p_.p3_kg_m2 * s2 * w2 * (2.0 * w1 + w2), p_.p3_kg_m2 * s2 * w1 * w1);
  const Eigen::Vector2d rhs =
      m.torque_constant_Nm_per_A * cur - m.viscous_friction_Nm_s_per_rad * w + tau_ext - coriolis;
  const Eigen::Matrix2d mm = mass(x(1));
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  if (!p_.locked[0] && !p_.locked[1]) {
    acc = mm.inverse() * rhs;  // 2×2 closed form, positive definite by validation
  } else if (!p_.locked[0]) {
    acc(0) = rhs(0) / mm(0, 0);
  } else if (!p_.locked[1]) {
    acc(1) = rhs(1) / mm(1, 1);
  }
  State d;
  d(0) = p_.locked[0] ? 0.0 : w1;
  d(1) = p_.locked[1] ? 0.0 : w2;
  d.segment<2>(2) = acc;
  d.segment<2>(4) = (v - m.resistance_ohm * cur - m.back_emf_V_s_per_rad * w) / m.inductance_H;
  d(6) = filter_rate_ * (pot_voltage(x(0)) + wiper_noise(0) - x(6));
  d(7) = filter_rate_ * (pot_voltage(x(1)) + wiper_noise(1) - x(7));
  return d;
}

void ScaraPlant::step(const core::Command& u, const core::Vec3& external, double dt_s) {
  for (int j = 0; j < 2; ++j) {
    double v = std::isfinite(u.effort(j)) ? u.effort(j) : 0.0;
    v = std::clamp(v, -p_.supply_V, p_.supply_V);
    if (dac_lsb_V_ > 0.0) v = std::clamp(std::round(v / dac_lsb_V_) * dac_lsb_V_, -p_.supply_V, p_.supply_V);
    v_cmd_(j) = v;
    ext_(j) = std::isfinite(external(j)) ? external(j) : 0.0;
  }
  if (std::isfinite(dt_s) && dt_s > 0.0) requested_s_ += dt_s;
  const double h = p_.substep_s;
  Eigen::Vector2d noise = Eigen::Vector2d::Zero();
  // Whole sub-steps only; the remainder is carried so delays stay exact (tolerance 1e-6 h).
  while (static_cast<double>(substeps_ + 1) * h <= requested_s_ + 1e-6 * h) {
    const Eigen::Vector2d vd = input_delay_.push(v_cmd_);
    if (p_.pot_noise_V > 0.0) {
      noise(0) = p_.pot_noise_V * noise_(rng_);
      noise(1) = p_.pot_noise_V * noise_(rng_);
    }
    const State k1 = deriv(x_, vd, ext_, noise);
    const State k2 = deriv(x_ + 0.5 * h * k1, vd, ext_, noise);
    const State k3 = deriv(x_ + 0.5 * h * k2, vd, ext_, noise);
    const State k4 = deriv(x_ + h * k3, vd, ext_, noise);
    x_ += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    current_delayed_ = current_delay_.push(x_.segment<2>(4));
    ++substeps_;
  }
  sample_sensors(dt_s);
}

void ScaraPlant::sample_sensors(double dt_s) {
  const double centre = 0.5 * p_.pot_supply_V;
  Eigen::Vector2d angle;
  for (int j = 0; j < 2; ++j) {
    angle(j) = (adc(x_(6 + j)) - centre) * p_.pot_rad_per_V;
    const double vi = std::clamp(2.5 + p_.current_sensor_V_per_A * current_delayed_(j), 0.0, 5.0);
    meas_.effort(j) = (adc(vi) - 2.5) / p_.current_sensor_V_per_A;
  }
  if (std::isfinite(dt_s) && dt_s > 0.0) {
    const double alpha = 1.0 - std::exp(-2.0 * kPi * p_.velocity_filter_hz * dt_s);
    vel_est_ += alpha * ((angle - angle_prev_) / dt_s - vel_est_);
  }
  angle_prev_ = angle;
  meas_.t_s = time_s();
  meas_.position << angle(0), angle(1), 0.0;
  meas_.velocity << vel_est_(0), vel_est_(1), 0.0;
  meas_.force << ext_(0), ext_(1), 0.0;
  meas_.effort(2) = 0.0;
}

core::Vec3 ScaraPlant::true_position() const { return {x_(0), x_(1), 0.0}; }
core::Vec3 ScaraPlant::true_velocity() const { return {x_(2), x_(3), 0.0}; }

ScaraCartesianEnvironment::ScaraCartesianEnvironment(std::unique_ptr<Environment> inner) : inner_(std::move(inner)) {
  if (!inner_) throw core::ParamError("inner", "a Cartesian environment is required");
}

core::Vec3 ScaraCartesianEnvironment::effort(double t_s, const core::Vec3& q, const core::Vec3& qd) {
  const Eigen::Matrix2d j = scara_jacobian(q(0), q(1));
  const core::Vec3 x = scara_forward_kinematics(q(0), q(1));
  core::Vec3 xd = core::Vec3::Zero();
  xd.head<2>() = j * qd.head<2>();
  last_force_ = inner_->effort(t_s, x, xd);
  core::Vec3 tau = core::Vec3::Zero();
  tau.head<2>() = j.transpose() * last_force_.head<2>();
  return tau;
}

}  // namespace teleop::plant
