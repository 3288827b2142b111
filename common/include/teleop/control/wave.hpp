#pragma once
// Wave-variable bilateral coupling (Niemeyer & Slotine, "Stable adaptive teleoperation", IEEE J.
// Oceanic Eng. 16(1), 1991, §III eq. 9–12; "Telemanipulation with time delays", IJRR 23(9), 2004,
// §2–4). Named by the MMS paper (seed 000, §5) as the fix for delay; docs/schemes.md (## wave).
//
// Per axis, impedance b > 0 (effort·s per position unit: V·s/rad on the SCARA, N·s/m for a force
// device). Convention (N&S 1991 eq. 9, 2004 eq. 3), power flowing into the channel P = F ẋ:
//     u = (F + b ẋ) / sqrt(2b)      forward wave (master -> slave, Outgoing.wave of the master)
//     v = (F − b ẋ) / sqrt(2b)      returning wave (slave -> master, Outgoing.wave of the slave)
//     P = F ẋ = (u² − v²) / 2                                                     (N&S 2004 eq. 4)
// MASTER (WaveMaster): velocity ẋ_m measured, v_m received; F_m = force the master applies to the
//     channel, rendered as the actuator effort −F_m:
//         F_m = b ẋ_m + sqrt(2b) v_m,    u_m = sqrt(2b) ẋ_m + v_m
// SLAVE (WaveSlave): u_s received; the channel outputs a desired velocity ẋ_sd that a local PD
//     controller tracks; F_s is that controller's effort (the force the channel pushes with):
//         F_s  = kp (x_sd − x_s) + kd (ẋ_sd − ẋ_s),  ẋ_sd = (sqrt(2b) u_s − F_s) / b
//              (solved together: F_s (1 + kd/b) = kp (x_sd − x_s) + kd (sqrt(2b) u_s / b − ẋ_s))
//         v_s  = (F_s − b ẋ_sd) / sqrt(2b) = sqrt(2/b) F_s − u_s,   x_sd += ẋ_sd dt
// Passivity (N&S 1991 §III): with u_s(t) = u_m(t − T1), v_m(t) = v_s(t − T2) the energy in the
// channel E(t) = ∫ P_m + ∫ P_s' = ∫_{t−T1}^{t} u_m²/2 + ∫_{t−T2}^{t} v_s²/2 >= 0 for any delays
// (P_s' = −F_s ẋ_sd: the power the slave side puts into the channel). Each node sends its own
// cumulative port energy in Outgoing.energy_J (master Σ P_m dt, slave Σ P_s' dt), so
// master.energy_J + slave.energy_J is E(t) (metrics.json energy.channel_J). Same rate both sides.
//
// Received waves go through a WaveReceiver (both sides): an optional first-order low-pass
// (filter_hz, N&S 2004 §4.1 "wave filtering": |H| <= 1 keeps it passive) and an energy budget: the
// wave used in a cycle may not take more energy than the received samples brought (per axis,
// R = Σ_fresh w_raw² dt/2 − Σ w_used² dt/2 >= 0). This makes a repeated sample (a cycle without a
// new arrival: jitter, loss) and the drift correction passive by construction. [R]
// Drift correction (slave, drift_gain_per_s = λ_d > 0), after N&S 2004 §4.3 (position information
// sent with the wave): the master also sends x_m; the slave adds Δu = sqrt(b/2) λ_d (x_m(t−T) −
// x_sd) to u_s (i.e. ẋ_sd += λ_d (x_m(t−T) − x_sd) in free motion), limited by the budget R: the
// correction can only spend energy that filtering, repeated samples and earlier reductions saved.
// [R] N&S 2004 bound the correction by the same kind of argument; the reservoir form is ours.
// (Re)engagement (reset): x_sd starts at the received master position. The slave follows the
// wave, not the aligner's position reference: alignment must already hold when the link comes up
// (docs/schemes.md, open problem).
// Remote invalid (lost link, safety): the received wave is taken as 0 — the master then renders a
// damper b, the slave's x_sd relaxes to the slave (ẋ_sd = −F_s/b).
#include <cstdint>

#include "teleop/control/controller.hpp"
#include "teleop/control/passivity.hpp"

namespace teleop::control {

/// Filter + energy budget for one incoming wave (3 axes). YAML: scheme.filter_hz.
class WaveReceiver {
 public:
  /// filter_hz: first-order low-pass cutoff, 0 = no filter.
  explicit WaveReceiver(double filter_hz = 0.0);
  /// raw: newest received wave (held between arrivals); fresh: it arrived since the last call.
  /// correction: what the caller wants added (drift correction). Returns the wave to use.
  core::Vec3 step(const core::Vec3& raw, bool fresh, const core::Vec3& correction, double dt_s);
  /// Energy received but not (yet) used, per axis (J in wave units): >= 0.
  const core::Vec3& reservoir() const { return reservoir_; }
  void reset();

 private:
  double filter_hz_;
  core::Vec3 y_ = core::Vec3::Zero();
  core::Vec3 reservoir_ = core::Vec3::Zero();
};

/// YAML (scheme.*): b (scalar or per axis), filter_hz, drift_gain_per_s, kp, kd (slave PD, per
/// axis), output_limit; torque_per_effort is set by the factory from the plant.
struct WaveParams {
  core::Vec3 b = core::Vec3::Constant(0.3);      ///< wave impedance, effort·s/position (> 0)
  double filter_hz = 0.0;                        ///< wave filter cutoff, 0 = off
  double drift_gain_per_s = 0.0;                 ///< λ_d of the drift correction, 0 = off
  core::Vec3 kp = core::Vec3::Constant(3.0);     ///< slave PD on x_sd − x_s, effort/position
  core::Vec3 kd = core::Vec3::Constant(0.2);     ///< slave PD on ẋ_sd − ẋ_s, effort·s/position
  double output_limit = 12.0;                    ///< |effort| clamp per axis (after the law)
  /// Physical torque (N·m or N) per unit of effort, for energy_J in joules: 1 for a force/torque
  /// device; Kt/Ra for a voltage-driven DC motor (its torque source part, back-EMF aside).
  double torque_per_effort = 1.0;
};

class WaveMaster : public Controller {
 public:
  /// Throws ParamError naming "b", "filter_hz", "drift_gain_per_s", "kp", "kd", "output_limit",
  /// "torque_per_effort".
  explicit WaveMaster(const WaveParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position/velocity = x_m, ẋ_m; wave = u_m; force = F_m; energy_J = Σ P_m dt (J).
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;

  const core::Vec3& wave_out() const { return u_; }
  const core::Vec3& wave_in_used() const { return v_used_; }
  double energy_J() const { return energy_J_; }

 private:
  WaveParams p_;
  WaveReceiver rx_;
  std::uint64_t last_seq_ = 0;
  core::Vec3 u_ = core::Vec3::Zero(), v_used_ = core::Vec3::Zero(), f_ = core::Vec3::Zero();
  double energy_J_ = 0.0;
};

class WaveSlave : public Controller {
 public:
  explicit WaveSlave(const WaveParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position = x_s, velocity = ẋ_s; wave = v_s; force = F_s; energy_J = Σ −F_s ẋ_sd dt (J).
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;

  const core::Vec3& desired_position() const { return x_sd_; }
  const core::Vec3& desired_velocity() const { return xd_sd_; }
  const core::Vec3& wave_out() const { return v_; }
  const core::Vec3& wave_in_used() const { return u_used_; }
  double energy_J() const { return energy_J_; }

 private:
  WaveParams p_;
  WaveReceiver rx_;
  std::uint64_t last_seq_ = 0;
  bool have_xsd_ = false;
  core::Vec3 x_sd_ = core::Vec3::Zero(), xd_sd_ = core::Vec3::Zero();
  core::Vec3 v_ = core::Vec3::Zero(), u_used_ = core::Vec3::Zero(), f_ = core::Vec3::Zero();
  double energy_J_ = 0.0;
};

/// Wave slave for the micromanipulation setup (PHANToM master -> piezo MMS, seed 000 §5: the case
/// that needs it; docs/schemes.md "### wave for the micromanipulation setup").
/// Convention: the channel lives in MASTER units (m, N). The slave converts its side into them:
///     x_s^m = a_x y_s,  ẋ_s^m = a_x x̂̇_s  (y_s measured, x̂̇_s from the MMS observer)
///     F_s    = F^m / a_f                     (F^m = the WaveSlave PD effort, master N)
/// so the channel sees one power variable pair (F^m, ẋ^m) on both ports, F^m ẋ^m = a_x a_f F_s ẋ_s,
/// and WaveSlave/WaveMaster run unchanged with b, kp, kd, output_limit in master units (N·s/m,
/// N/m, N·s/m, N). energy_J is the channel-side port energy (master J: the slave's physical
/// energy times a_x a_f), so master.energy_J + slave.energy_J is the channel's energy E(t).
/// The stage's local control: the actuator force is the model-based cancellation of the flexure and
/// the hysteresis (as PassivitySlave step 6) plus the PD effort,
///     Fs_act = K y_s + D x̂̇_s − F̂hs + F^m / a_f,    v = dac_command_V(Fs_act) clamped to 0–10 V,
/// so the PD acts on the stage's mass (and the object) only. [R] the cancellation is ours, reused
/// from the passivity slave; without it the 71 N/m flexure would be felt through the channel.
struct MmsWaveSlaveParams {
  WaveParams wave{};  ///< channel (master-unit) parameters; torque_per_effort stays 1 (N, m)
  double a_x = 1.2e3;  ///< master m per slave m
  double a_f = 1e4;    ///< master N per slave N
  MmsEstimatorParams estimator{};
  plant::MmsParams model{};
};

class MmsWaveSlave : public Controller {
 public:
  /// Throws ParamError naming "a_x", "a_f" or a WaveParams key.
  explicit MmsWaveSlave(const MmsWaveSlaveParams& p);
  /// local: MMS measurement (m, D/A V in effort); remote: the master's sample (x_m, u_m).
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position y_s, velocity x̂̇_s (slave SI, as PassivitySlave); force f_s (N, fused sensors);
  /// wave v_s; energy_J = channel-side port energy (master J).
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;
  const char* fault_event() const override {
    return est_.sensing().fault_detected_this_step() ? "primary force sensor fault: switched to the secondary (eq. 13)" : nullptr;
  }

  const WaveSlave& wave() const { return wave_; }
  const MmsEstimator& estimator() const { return est_; }
  /// PD effort this cycle in slave N (F^m / a_f).
  const core::Vec3& pd_force_N() const { return pd_N_; }

 private:
  MmsWaveSlaveParams p_;
  WaveSlave wave_;
  MmsEstimator est_;
  core::Vec3 pd_N_ = core::Vec3::Zero();
};

}  // namespace teleop::control
