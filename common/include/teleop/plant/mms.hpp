#pragma once
// Piezo-driven flexure-hinge micromanipulation system (MMS), three decoupled axes (Cahyadi &
// Yamamoto 2008, §2.1–2.2). Per axis i (eq. 7, normalised as in §2.1):
//     M ẍ + D ẋ + K x = Fs(v) + Fhs + F_ext,      K = M ω²,  D = 2 ζ ω M,   F_ext = −Fe
//     Fs(v)  = K · stroke_m_per_V · (V_amp − bias_V)        (linear in the amplifier voltage)
//     V_amp  = clamp(gain · DA16(clamp(u, 0, 10 V)), 0, 150 V)
//     Fhs    = K · x_h,  x_h from the path-length Dahl model (plant/dahl.hpp, eq. 8 corrected),
//              driven by the path of the piezo input (hysteresis_drive = input, default) or, as eq. 8
//              prints it, by ẋ_s (hysteresis_drive = output).
// Why the input by default: the piezo's strain is hysteretic in its own voltage, and quasi-statically
// (1 Hz ≪ 6 Hz) the input path and the x_s path coincide. Driven by ẋ_s, the second-order Dahl
// model with the printed a1, a2 is itself a lightly damped resonator in path (Q ≈ 12): fed back
// through the ζ = 0.01 stage it self-excites a 6 Hz limit cycle (2.6 mm/s peak velocity, ≈ ±70 µm)
// under a constant command after a kick (measured; mms_test prints it) — no real stage does that. Input drive: the input-
// equivalent displacement u = stroke·(V_amp − bias) jumps when the D/A updates, and the Dahl state
// takes that path increment at the start of the step (exact: the model is rate-independent).
// ω = 2π·6 Hz and ζ = 0.01 (§4.1, open-loop FFT). The flexure amplification (eq. 1–3) is folded into
// stroke_m_per_V: 100 µm per 75 V, i.e. the 0–150 V amplifier spans the 200 µm fine travel
// (Table I), centred on x = 0 at the 5 V (75 V) mid command. Hard stops at ±travel/2: the position is
// clamped there and the velocity into the stop zeroed (an inelastic stop).
// The paper identifies ω and ζ only: the equivalent moving mass M is our choice, 0.05 kg (a ~6 cm³
// copper-alloy output block), giving K = 71 N/m and a 14 mN force for the full stroke, so 1e-4 N
// contact forces (fig. 13–14) are ~1 % of the actuator range.
// Sensing: laser displacement sensor (LC-2400A) through the 12-bit A/D (range ±125 µm assumed,
// 61 nm LSB); no velocity sensor (Measurement.velocity = 0: use control::VelocityObserver);
// force: primary strain gauge -> Measurement.force, secondary capacitive -> Measurement.force_aux
// (plant/force_sensors.hpp), both measuring Fe = −F_ext, the force the probe exerts on the object.
// Command: Command.effort = D/A voltage per axis (V, 0–10 V); position_mode is not supported (voltage
// steering only) and ignored. Measurement.effort = the D/A voltage actually applied (after clamp
// and quantisation). Integrated by RK4 on [x, ẋ, q, q'] per axis at ≤ max_substep_s.
// Not modelled: the asymmetry of fig. 5, creep, cross-axis coupling, the coarse manual stage.
#include <cstdint>

#include "teleop/plant/dahl.hpp"
#include "teleop/plant/force_sensors.hpp"
#include "teleop/plant/plant.hpp"

namespace teleop::plant {

/// YAML: amplifier: {gain, min_V, max_V, bias_V}
struct AmplifierParams {
  double gain = 15.0;    ///< 0–10 V in -> 0–150 V out (§2.2)
  double min_V = 0.0;
  double max_V = 150.0;
  double bias_V = 75.0;  ///< amplifier voltage at which the stage rests at x = 0
};

/// YAML: position_sensor: {bits, min_m, max_m, noise_m, seed}
struct PositionSensorParams {
  int bits = 12;
  double min_m = -125e-6;
  double max_m = 125e-6;
  double noise_m = 0.0;  ///< white noise std before the A/D
  std::uint64_t seed = 13;
};

enum class HysteresisDrive { Input, Output };

/// YAML: slave.device.plant (kind: mms): the keys below, nested as the structs.
struct MmsParams {
  HysteresisDrive hysteresis_drive = HysteresisDrive::Input;  ///< YAML: input | output
  double natural_frequency_hz = 6.0;
  double damping_ratio = 0.01;
  double mass_kg = 0.05;
  double travel_m = 200e-6;
  double stroke_m_per_V = 100e-6 / 75.0;
  ConverterParams dac{16, 0.0, 10.0};
  AmplifierParams amplifier{};
  DahlParams hysteresis{};
  PositionSensorParams position_sensor{};
  ForceSensorParams primary = ForceSensorParams::strain_gauge();
  ForceSensorParams secondary = ForceSensorParams::capacitive();
  double max_substep_s = 1e-4;

  double stiffness_N_per_m() const;  ///< K = M ω²
  double damping_Ns_per_m() const;   ///< D = 2 ζ ω M
};

/// Throws core::ParamError naming the key (e.g. "damping_ratio", "dac.max_V", "amplifier.max_V").
void validate(const MmsParams& p);

/// The D/A voltage the plant actually applies for a command (clamped, 16-bit quantised).
double applied_dac_V(const MmsParams& p, double command_V);
/// Actuator force Fs (N) for an applied D/A voltage (amplifier gain, clamp, bias, stroke).
double actuator_force_N(const MmsParams& p, double dac_V);
/// Ideal inverse of actuator_force_N, clamped to the D/A range (not quantised).
double dac_command_V(const MmsParams& p, double force_N);

class MmsPlant : public Plant {
 public:
  explicit MmsPlant(const MmsParams& p);

  void step(const core::Command& u, const core::Vec3& external, double dt_s) override;
  core::Measurement measure() const override { return meas_; }
  core::Vec3 true_position() const override { return x_; }
  core::Vec3 true_velocity() const override { return v_; }
  int dof() const override { return 3; }

  /// Fe, the force the probe exerted on the object during the last step (N).
  const core::Vec3& contact_force_N() const { return fe_; }
  /// Hysteresis force Fhs now (N).
  core::Vec3 hysteresis_force_N() const;
  /// Amplifier output voltage during the last step (V).
  const core::Vec3& amplifier_V() const { return amp_V_; }
  void inject_primary_fault(const FaultSpec& f) { primary_.inject(f); }
  void inject_secondary_fault(const FaultSpec& f) { secondary_.inject(f); }
  double time_s() const { return t_; }
  const MmsParams& params() const { return p_; }

 private:
  void update_measurement(double dt_s);

  MmsParams p_;
  DahlHysteresis dahl_;
  ForceSensor primary_;
  ForceSensor secondary_;
  SensorRng pos_rng_;
  double K_ = 0.0, D_ = 0.0;
  double t_ = 0.0;
  core::Vec3 x_ = core::Vec3::Zero();
  core::Vec3 v_ = core::Vec3::Zero();
  Eigen::Matrix<double, 2, 3> w_ = Eigen::Matrix<double, 2, 3>::Zero();  ///< Dahl state per axis
  core::Vec3 fe_ = core::Vec3::Zero();
  core::Vec3 amp_V_ = core::Vec3::Zero();
  core::Vec3 u_eq_m_ = core::Vec3::Zero();  ///< input-equivalent displacement stroke·(V_amp − bias)
  core::Vec3 dac_V_ = core::Vec3::Zero();
  core::Measurement meas_{};
};

}  // namespace teleop::plant
