#pragma once
// Permanent-magnet DC gearmotor of the low-cost SCARA (Cahyadi et al., IJRA 2012 = seeds 001/004,
// section 3.1, fig. 7, eq. 2–9), in JOINT coordinates (gearbox folded in):
//   La dI/dt = V(t − τ_in) − Ra I − Ke ω          (armature circuit)
//   J  dω/dt = Kt I − B ω − τ_load                 (rotor + load, J = everything the joint moves)
// giving the paper's eq. 8:  ω/V = Kt / (J La s² + (J Ra + B La) s + (B Ra + Ke Kt)).
// Identified (the ground truth, eq. 7 and eq. 9):
//   Ia/Va = e^{−0.056 s} / (0.115 s + 2.113)      → Ra = 2.113 Ω, La = 0.115 H
//   ω/Va  = e^{−0.049 s} · 1458 / (s² + 34.08 s + 480.2)
// Matching eq. 8 to eq. 9 gives three ratios (Kt/(J La) = 1458, Ra/La + B/J = 34.08,
// (B Ra + Ke Kt)/(J La) = 480.2) for four unknowns; the fourth relation is SI power balance,
// Kt = Ke (the paper's Kt = 153.846, J = 0.918, B = 14.418 are in unstated units but have the same
// ratios Kt/J = 167.6, B/J = 15.7). Result (motor_from_identification()):
//   Ke = Kt = 0.13143 V·s/rad = N·m/A, J = 7.838e−4 kg·m², B = 0.012311 N·m·s/rad.
// Dead times: the paper's two fits give 0.049 s (speed) and 0.056 s (current). We model ONE input
// dead time of 0.049 s on the drive voltage (USB-6008 + LabVIEW + Sabertooth path, seen by every
// output) plus 0.007 s more on the current-sensor reading, which reproduces both fits.
#include "teleop/plant/lti.hpp"

#include <string>

namespace teleop::plant {

/// The paper's identified numbers (eq. 7 and eq. 9).
struct DcMotorIdentification {
  double resistance_ohm = 2.113;     ///< eq. 7
  double inductance_H = 0.115;       ///< eq. 7
  double current_delay_s = 0.056;    ///< eq. 7 dead time
  double speed_gain = 1458.0;        ///< eq. 9 numerator, rad/s/V · s²
  double speed_a1_per_s = 34.08;     ///< eq. 9 denominator s¹ coefficient
  double speed_a0_per_s2 = 480.2;    ///< eq. 9 denominator s⁰ coefficient
  double speed_delay_s = 0.049;      ///< eq. 9 dead time
};

/// Physical motor parameters in joint coordinates, as used by ScaraPlant.
struct DcMotorParams {
  double resistance_ohm = 2.113;
  double inductance_H = 0.115;
  double torque_constant_Nm_per_A = 0.131425;   ///< Kt (= Ke, derived from eq. 9)
  double back_emf_V_s_per_rad = 0.131425;       ///< Ke (0 allowed: an open-circuit test motor)
  double viscous_friction_Nm_s_per_rad = 0.0123109;  ///< B (gearbox + bearings; 0 = frictionless)
  double input_delay_s = 0.049;                 ///< dead time on the applied voltage (eq. 9)
  double current_sensor_delay_s = 0.007;        ///< extra dead time on the current reading (eq. 7 − eq. 9)
};

/// Throws core::ParamError with key `prefix + "<field>"` on a bad value.
void validate(const DcMotorParams& p, const std::string& prefix = "");

/// Solves eq. 8 = eq. 9 with Kt = Ke (see header comment). Also returns the total joint inertia J
/// the identification implies through `identified_inertia_kg_m2`.
DcMotorParams motor_from_identification(const DcMotorIdentification& id = {},
                                        double* identified_inertia_kg_m2 = nullptr);

/// Total joint inertia implied by eq. 9 (7.838e−4 kg·m² for the paper's numbers).
double identified_inertia_kg_m2(const DcMotorIdentification& id = {});

/// eq. 9 without its dead time: ω/V = k / (s² + a1 s + a0), 1 input (V), 1 output (rad/s).
StateSpace identified_speed_model(const DcMotorIdentification& id = {});
/// eq. 7 without its dead time: I/V = 1 / (La s + Ra).
StateSpace identified_current_model(const DcMotorIdentification& id = {});

/// The physical model (eq. 8) for a rigid load of inertia J: states [ω, I], input V,
/// outputs [ω, I]. No dead time.
StateSpace dc_motor_model(const DcMotorParams& p, double inertia_kg_m2);

}  // namespace teleop::plant
