#pragma once
// Two-link planar SCARA arm of Cahyadi et al., "Design and Experiments of Low Cost Teleoperation
// System", IJRA 2012 (seeds 001/004). See docs/scara.md for the derivations.
//
// Kinematics: modified (Craig) DH table (Table 1): (α0,a0,d1) = (0, 0.16, 0.27), (α1,a1,d2) =
// (0, 0.21, 0), (α2,a2,d3) = (0, 0.24, 0):  x = 0.16 + 0.21 c1 + 0.24 c12, y = 0.21 s1 + 0.24 s12,
// z = 0.27. The printed eq. 1 has typos (c1c2 − s1c2, 0.12 s1); we compute from the table.
//
// Dynamics (eq. 10–11, Coriolis eq. 12 as corrected in docs/papers.md), plus the gearmotors' reflected
// rotor inertia Jr on the diagonal and the motors' viscous friction B:
//   (M(θ) + Jr·I) θ̈ + C(θ,θ̇) + B θ̇ = Kt I_a + τ_ext
//   M = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]],
//   C = [−p3 s2 θ̇2 (2 θ̇1 + θ̇2),  p3 s2 θ̇1²]
// τ_ext is the torque applied ON the arm by the hand/environment (= −τe of eq. 10).
// Each joint is driven by the identified DC motor (dc_motor.hpp, eq. 7/9) through its armature
// circuit La İ = V(t − 0.049 s) − Ra I − Ke θ̇.
//
// INPUT: Command.effort[j] is the MOTOR VOLTAGE V of joint j (j = 0, 1), clamped to ±supply_V
// (12 V: the Sabertooth 2×12 on a 12 V supply), quantised like the USB-6008's 12-bit analog output
// feeding the Sabertooth (dac_bits, 0 = off). position_mode commands are not interpreted by the
// plant (the cascade loop is control::CascadeP). Non-finite voltages are treated as 0 V.
//
// p1–p3 (the paper gives none): chosen so that joint 2 with joint 1 held — the paper's
// identification setting (section 3.3: "only one joint is considered and the other joints are kept
// fixed") — has total inertia p2 + Jr = J = 7.838e−4 kg·m², the inertia eq. 9 implies with
// Kt = Ke. Then the plant's ω2/V2 IS eq. 9. Links: 0.24 m uniform aluminium flat bar for link 2,
// mass m2 = 3 (J − Jr)/a2² = 38.2 g (≈ 20 × 3 mm section); link 1 a bar of the same section
// (0.21 m, 33.4 g) carrying the elbow gearmotor (0.10 kg) at a1; Jr = 5e−5 kg·m². Hence
//   p2 = m2 a2²/3                                   = 7.338e−4 kg·m²
//   p1 = m1 a1²/3 + (m_elbow + m2) a1² + p2          = 7.321e−3 kg·m²
//   p3 = m2 a1 (a2/2)                                = 9.632e−4 kg·m²
// (scara_inertia_from_links()). Joint 1 moves ~10× more inertia, so its response is slower than
// eq. 9 — physics, not a fit; see docs/scara.md.
//
// SENSORS (measure(), sampled at the end of each step()):
//  - position: multi-turn potentiometer, 3 turns over 0–5 V (6π rad / 5 V = 3.770 rad/V, 2.5 V at
//    θ = 0, range ±3π rad; the wiper saturates beyond), buffered and low-passed by the 1st-order
//    15.9 Hz anti-aliasing filter (RC = 10 ms), read by the NI USB-6008 in differential mode:
//    12-bit over ±5 V → 2.44 mV = 9.2 mrad per LSB. (Single-ended the 6008 is 11-bit on ±10 V:
//    set adc_bits = 11, adc_range_V = 10.) Optional white noise on the wiper (pot_noise_V, seeded).
//  - velocity: no tachometer; the backward difference of the quantised angle over the step,
//    low-passed by a 1st-order filter at velocity_filter_hz (10 Hz).
//  - Measurement.effort[j]: the ACS714 current reading of motor j in A (the torque-producing
//    actuator effort; the paper uses this sensor for torque measurement and as the cascade's inner
//    feedback), ±20 A part: 2.5 V + 0.1 V/A, same ADC, 0.007 s extra dead time (see dc_motor.hpp).
//  - Measurement.force: the external torque applied during the last step (truth; hw::SimDevice
//    overwrites it with what it senses).
// Integration: RK4 at a fixed sub-step (substep_s = 0.1 ms) over the 8 states [θ, θ̇, I, filter];
// step(dt) advances a whole number of sub-steps and carries the remainder (the plant lags the
// requested time by < one sub-step), so the dead-time rings stay exact.
#include "teleop/plant/dc_motor.hpp"
#include "teleop/plant/lti.hpp"
#include "teleop/plant/plant.hpp"

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <random>

namespace teleop::plant {

// ---- kinematics (free functions, Table 1) ----

/// One modified-DH link transform: RotX(α_{i−1}) · TransX(a_{i−1}) · RotZ(θ_i) · TransZ(d_i).
Eigen::Matrix4d dh_modified(double alpha_rad, double a_m, double d_m, double theta_rad);
/// ⁰₃T from Table 1 (the corrected eq. 1).
Eigen::Matrix4d scara_transform(double theta1_rad, double theta2_rad);
/// Tool position (x, y, z) in m from Table 1.
core::Vec3 scara_forward_kinematics(double theta1_rad, double theta2_rad);
/// ∂(x, y)/∂(θ1, θ2) (z is constant).
Eigen::Matrix2d scara_jacobian(double theta1_rad, double theta2_rad);

// ---- inertia parameters ----

struct ScaraInertia {
  double p1_kg_m2;
  double p2_kg_m2;
  double p3_kg_m2;
};
/// Links as uniform bars (masses m1, m2, lengths a1, a2 about their joints) plus a point mass at
/// the elbow: p1 = m1 a1²/3 + (m_e + m2) a1² + m2 a2²/3, p2 = m2 a2²/3, p3 = m2 a1 a2/2.
ScaraInertia scara_inertia_from_links(double m1_kg, double m2_kg, double elbow_mass_kg, double a1_m = 0.21,
                                      double a2_m = 0.24);
/// The project's choice (see header comment): J(eq. 9) − Jr on joint 2, hobby aluminium links.
ScaraInertia scara_default_inertia();

struct ScaraParams {
  double p1_kg_m2 = scara_default_inertia().p1_kg_m2;
  double p2_kg_m2 = scara_default_inertia().p2_kg_m2;
  double p3_kg_m2 = scara_default_inertia().p3_kg_m2;
  double rotor_inertia_kg_m2 = 5.0e-5;   ///< Jr, gearmotor reflected inertia per joint
  DcMotorParams motor = motor_from_identification();  ///< same motor type on both joints
  double supply_V = 12.0;                 ///< Sabertooth supply: |V| clamp
  int dac_bits = 12;                      ///< command quantisation over ±supply_V; 0 = off
  // potentiometer + filter + ADC
  double pot_rad_per_V = 6.0 * 3.14159265358979323846 / 5.0;  ///< 3 turns over 5 V
  double pot_supply_V = 5.0;
  double pot_filter_hz = 15.9;            ///< anti-aliasing RC, 1st order
  double pot_noise_V = 0.0;               ///< white noise on the wiper (per sub-step), RMS
  int adc_bits = 12;                      ///< USB-6008 differential; 0 = no quantisation
  double adc_range_V = 5.0;               ///< bipolar ±range
  double current_sensor_V_per_A = 0.1;    ///< ACS714 ±20 A (2.5 V at 0 A)
  double velocity_filter_hz = 10.0;       ///< velocity estimate low-pass
  double substep_s = 1.0e-4;              ///< RK4 sub-step
  std::array<bool, 2> locked = {false, false};  ///< joint held fixed (identification experiments)
  std::array<double, 2> initial_position_rad = {0.0, 0.0};
  std::uint64_t seed = 1;                 ///< noise RNG
};

/// Validates every field (ParamError key = field name, e.g. "p2_kg_m2", "motor.resistance_ohm";
/// also "inertia" if M(θ) + Jr I is not positive definite for every θ2).
void validate(const ScaraParams& p);

class ScaraPlant : public Plant {
 public:
  explicit ScaraPlant(const ScaraParams& p = {});

  void step(const core::Command& u, const core::Vec3& external, double dt_s) override;
  core::Measurement measure() const override { return meas_; }
  core::Vec3 true_position() const override;
  core::Vec3 true_velocity() const override;
  int dof() const override { return 2; }

  /// Motor currents (truth), A.
  Eigen::Vector2d motor_current_A() const { return x_.segment<2>(4); }
  /// ACS714 reading as in measure().effort, A.
  Eigen::Vector2d measured_current_A() const { return meas_.effort.head<2>(); }
  /// Voltage the drive is commanded now (after clamp and DAC), before the input dead time.
  Eigen::Vector2d applied_voltage_V() const { return v_cmd_; }
  /// Mechanical kinetic energy ½ θ̇ᵀ (M(θ) + Jr I) θ̇, J.
  double kinetic_energy_J() const;
  /// M(θ) + Jr I at the current configuration.
  Eigen::Matrix2d mass_matrix() const;
  double time_s() const { return static_cast<double>(substeps_) * p_.substep_s; }
  const ScaraParams& params() const { return p_; }

  /// Puts the arm at rest at `position_rad` (filters and estimators settled there).
  void reset(const std::array<double, 2>& position_rad);

 private:
  using State = Eigen::Matrix<double, 8, 1>;  // θ1 θ2 ω1 ω2 I1 I2 vf1 vf2
  State deriv(const State& x, const Eigen::Vector2d& v, const Eigen::Vector2d& tau_ext,
              const Eigen::Vector2d& wiper_noise) const;
  Eigen::Matrix2d mass(double theta2) const;
  double pot_voltage(double theta) const;
  double adc(double volts) const;
  void sample_sensors(double dt_s);

  ScaraParams p_;
  State x_ = State::Zero();
  Eigen::Vector2d v_cmd_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d ext_ = Eigen::Vector2d::Zero();
  DeadTime input_delay_;
  DeadTime current_delay_;
  Eigen::Vector2d current_delayed_ = Eigen::Vector2d::Zero();
  std::int64_t substeps_ = 0;
  double requested_s_ = 0.0;
  double dac_lsb_V_ = 0.0;
  double adc_lsb_V_ = 0.0;
  double filter_rate_ = 0.0;  // 1/RC
  Eigen::Vector2d angle_prev_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d vel_est_ = Eigen::Vector2d::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  core::Measurement meas_;
};

/// Lets a Cartesian environment (a wall in x–y, an operator hand moving in metres) act on the
/// joint-space SCARA: x = FK(θ), ẋ = J θ̇, F = inner.effort(t, x, ẋ), τ = Jᵀ F (x, y only).
class ScaraCartesianEnvironment : public Environment {
 public:
  explicit ScaraCartesianEnvironment(std::unique_ptr<Environment> inner);
  core::Vec3 effort(double t_s, const core::Vec3& joint_position, const core::Vec3& joint_velocity) override;
  /// Last Cartesian force (N) the inner environment produced.
  const core::Vec3& last_force_N() const { return last_force_; }

 private:
  std::unique_ptr<Environment> inner_;
  core::Vec3 last_force_ = core::Vec3::Zero();
};

}  // namespace teleop::plant
