#pragma once
// Passivity-based bilateral force-feedback scheme for the PHANToM master and the MMS slave
// (Cahyadi & Yamamoto 2008, §3 and §4.2, fig. 10, eq. 28–29). Page 7 of the source (the derivation,
// eq. 15–27) is lost; what survives is fig. 10's block labels, eq. 28–29 and the gains. Every step
// below marked [R] is our reconstruction; docs/schemes.md (## passivity) repeats them with reasons.
//
// Units: SI on both sides (master m, N; slave m, N). The paper's scalings, in SI:
//   a_x = 1.2e3  position scale, x_md = x_m / a_x   (±72 mm of master -> ±60 µm of slave, fig. 13)
//   a_f = 1e3    force scale, the slave force is multiplied by a_f at the master
//   λ = 0.1 1/s, K_s = K_e = 10, R(ẋ_m) = 0.1 diag(ẋ_mx, ẋ_my, ẋ_mz)
//
// MASTER (PassivityMaster)
//   r_m = λ x_m + ẋ_m                                    fig. 10 (sent to the slave in Outgoing.wave)
//   u_m = ū_m − R(ẋ_m),   R(ẋ_m) = b_R ẋ_m, b_R = 0.1 N·s/m                    eq. 28 [R]
//   ū_m = −K_e a_f f_s                                                          eq. 29 [R]
//   [R] eq. 28: "R(ẋ_m) = 0.1 diag(ẋ_m)" is read as the vector 0.1·ẋ_m, a linear damper. The
//       alternative −0.1 diag(ẋ_m) ẋ_m = −0.1 ẋ_m² is not dissipative (its sign does not follow ẋ_m),
//       so it cannot be the passivating damping injection the text describes.
//   [R] eq. 29 prints "ū_m = −K_e f_s − F_hum" with signs and parentheses lost. The PHANToM has no
//       force sensor, so F_hum cannot enter the law; we keep ū_m = −K_e·(a_f f_s): the operator is
//       pushed back along the slave's contact force, amplified by K_e·a_f = 1e4 (1e-4 N -> 1 N).
//   Remote invalid (lost link, safety): f_s := 0, the master renders only the damping.
//
// SLAVE (PassivitySlave), per axis, model M ẍ + D ẋ + K x = Fs + Fhs − Fe (eq. 7):
//   1. f_s = redundant fusion of the primary/secondary sensors (eq. 13, control/redundant_force.hpp)
//   2. x̂̇_s = reduced-order observer (eq. 11–12, pole −10) fed with U = (Fs + F̂hs − f_s)/M of the
//      last interval (Fs from the D/A voltage actually applied, reported in Measurement.effort)
//      [R] with a force-bias state (pole −2, observer_bias_pole_rad_s; 0 = the paper's observer):
//      a constant error in U (strain-gauge drift, the zero band, K·q of the position LSB) would bias
//      x̂̇_s by ΔF/(M·pole) and the slave's position by that over λ, ≈20 µm per µN (docs/schemes.md)
//   3. F̂hs = Dahl compensator (eq. 8, control/dahl_compensator.hpp) driven by x̂̇_s (the paper) or by
//      the path of the applied input (default, see DahlDrive below and docs/schemes.md) [R]
//   4. r_md = λ x_md + ẋ_md with x_md = x_m/a_x, ẋ_md = ẋ_m/a_x    (fig. 10: 1/a_x on r_m) [R]
//      [R] we scale the received x_m, ẋ_m rather than r_m itself: identical (r is linear) and the
//          slave also needs ẋ_md for the feed-forward below.
//   5. r_s = λ y_s + x̂̇_s,   s = r_s − r_md
//      [R] λ per axis is scheduled on contact: the paper's λ (0.1 1/s) while the fused force sensing
//          sees contact on that axis, lambda_free (5 1/s) in free space, reached over lambda_ramp_s
//          after contact ends. Why: λ is both the static stiffness in contact (K_s λ = 1 N/m, the
//          force the operator feels per µm pressed) and the rate at which a position offset decays;
//          with 0.1 1/s the offset the object imposed took 1/λ = 10 s to go after release. The slave
//          tracks ẋ_md either way, so the switch moves no force at contact onset (y ≈ x_md there).
//      [R] In free space the position target is x_md clipped at the surface where the slave last
//          left contact (for surface_memory_s): when the operator retreats from a press, x_md is
//          still inside the object; pulled there at lambda_free the slave would bounce back onto
//          it (measured: 3 re-contacts in the release of mms_passivity.yaml). Clipped, it waits at
//          the surface until the master comes out, then tracks. Velocity tracking is unchanged.
//          Only after a release (the master moving out of the object when contact ends): a contact
//          the detector loses during a still hold is not clipped (the hold keeps its force).
//   6. Fs = K y_s + D x̂̇_s − F̂hs + M (ṙ_md − λ x̂̇_s) − K_s s                              [R]
//      [R] model-based sliding law ("requires the exact slave model", §5): it cancels the flexure's
//          K x and D ẋ and the modelled hysteresis, and with an exact model gives the closed loop
//          M ṡ = −K_s s + (Fhs − F̂hs) − Fe, i.e. r_s -> r_md with time constant M/K_s (5 ms), and
//          x_s -> x_md with the slow λ = 0.1 1/s once s ≈ 0 (velocity tracking does the work).
//      [R] K_s in N·s/m (a force per unit sliding error), the only unit that makes K_s = K_e = 10 a
//          passive damper on s.
//      [R] ṙ_md is not transmitted: a first-order filtered difference of r_md (feedforward_hz) is
//          used; feedforward_hz = 0 drops the term (then the tracking error grows by ≈ M ṙ_md/K_s).
//      [R] the contact force is NOT cancelled in the law (only in the observer's U): the slave stays
//          a damper/spring on s towards the object, which keeps the slave–environment port passive
//          and bounds the indentation (static δ = K_s λ Δ/(k_e + K_s λ) for a commanded overshoot Δ).
//   7. v = dac_command_V(Fs) (inverse of the amplifier/actuator map, clamped to 0–10 V).
//   Remote invalid: the reference freezes at the last valid x_md with ẋ_md = 0 (hold position).
//   Outgoing: position y_s, velocity x̂̇_s, force f_s (N, unscaled; the master applies a_f), wave r_s.
//
// Delay: the scheme, like the paper's experiments, assumes a negligible delay; nothing here
// compensates it (the paper names wave variables as the fix). See docs/schemes.md for the measured
// behaviour at 10 ms and 100 ms one-way.
#include <array>
#include <cstdint>

#include "teleop/control/controller.hpp"
#include "teleop/control/dahl_compensator.hpp"
#include "teleop/control/redundant_force.hpp"
#include "teleop/control/velocity_observer.hpp"
#include "teleop/plant/mms.hpp"

namespace teleop::control {

/// YAML: scheme.master: {lambda, a_f, K_e, damping_Ns_per_m, force_limit_N}
struct PassivityMasterParams {
  double lambda = 0.1;
  double a_f = 1e3;
  double K_e = 10.0;
  double damping_Ns_per_m = 0.1;  ///< R(ẋ_m) = 0.1 ẋ_m
  double force_limit_N = 0.0;     ///< 0 = leave the limit to the device
};

class PassivityMaster : public Controller {
 public:
  explicit PassivityMaster(const PassivityMasterParams& p);
  /// local: PHANToM measurement (m, m/s); remote: slave sample (remote.force = f_s in N).
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position/velocity = x_m, ẋ_m; wave = r_m; force = the force rendered this cycle.
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override { last_force_.setZero(); }
  const PassivityMasterParams& params() const { return p_; }

 private:
  PassivityMasterParams p_;
  core::Vec3 last_force_ = core::Vec3::Zero();
};

/// Slave-side estimation shared by PassivitySlave and JoystickController: redundant force fusion,
/// velocity observer, Dahl compensator, all built from the slave model.
/// YAML: {observer_pole_rad_s, observer_substeps, hysteresis_compensation, deadband_mps,
///        redundant_sensing, redundant_force: {...}}; the passivity scheme's YAML exposes
///        observer_pole_rad_s and observer_bias_pole_rad_s
/// What drives the compensator's Dahl copy (docs/schemes.md, dahl_compensator.hpp):
/// ObservedVelocity — the paper's way: the path of x̂̇_s. A feedback of the measured motion through a
///   resonant (in path) model: with the printed a1, a2 it self-excites the ζ = 0.01 stage in open-loop
///   voltage steering (measured in dahl_compensator_test), like the output-driven plant does.
/// Command — the path of the input-equivalent displacement stroke·(V_amp − bias) of the voltage
///   actually applied (Measurement.effort): a feed-forward replica of the piezo's own hysteresis
///   state, exact for the input-driven plant (one-sample lag), no feedback loop. Default.
enum class DahlDrive { ObservedVelocity, Command };

struct MmsEstimatorParams {
  DahlDrive compensator_drive = DahlDrive::Command;  ///< YAML: command | observed_velocity
  /// Command drive only: solve u + x_h(u) = target along the coming step instead of subtracting the
  /// present F̂hs (one-sample lag). Measured: in open-loop joystick steering it shrinks the loop a
  /// further ×8.6 (0.031 µm vs 0.265 µm), but inside the passivity slave's loop it makes the command
  /// jump between solutions at reversals (tracking rms 17 µm vs 1 µm), so it is off by default.
  bool invert_along_step = false;
  double observer_pole_rad_s = 10.0;
  /// Force-bias state of the observer (velocity_observer.hpp): 0 = the paper's observer. Default on:
  /// without it a 1e-6 N model error (drift, zero band, position LSB) is ≈20 µm of slave offset at rest.
  double observer_bias_pole_rad_s = 2.0;
  int observer_substeps = 4;
  bool hysteresis_compensation = true;
  double deadband_mps = 5e-6;
  bool redundant_sensing = true;  ///< false: use Measurement.force (primary) alone
  RedundantForceParams redundant_force{};
};

class MmsEstimator {
 public:
  MmsEstimator(const plant::MmsParams& model, const MmsEstimatorParams& p);
  /// Steps 1–3 above. Call once per cycle with the newest measurement.
  void update(const core::Measurement& local, double dt_s);
  /// D/A voltage for a desired actuator force with the hysteresis compensated: Command drive inverts
  /// the input-driven model along the step (DahlCompensator::inverse_input_m); ObservedVelocity adds −F̂hs.
  double command_V(int axis, double force_N) const;
  /// Input-equivalent displacement stroke·(V_amp − bias) of a D/A voltage (m).
  double input_m(double dac_V) const;
  const core::Vec3& force_N() const { return f_s_; }
  /// Contact on axis i per the force sensing (redundant: the zero band's detector; primary only:
  /// |f| above the fixed zero_band_N, or any nonzero force if that is 0).
  bool in_contact(int i) const;
  const core::Vec3& velocity() const { return obs_.estimate(); }
  const core::Vec3& hysteresis_N() const { return comp_.estimate_N(); }
  const RedundantForce& sensing() const { return rf_; }
  const VelocityObserver& observer() const { return obs_; }
  const plant::MmsParams& model() const { return model_; }
  double K() const { return K_; }
  double D() const { return D_; }
  void reset();
  /// Re-engagement: restart the velocity observer only. The Dahl copy, the last applied input and
  /// the force sensing keep their state: they replicate the stage's own hysteresis state and the
  /// sensors, which persist physically while the node holds (zeroing the copy after a hold left a
  /// 1e-5 N hysteresis mismatch, ≈10 µm of slave offset, measured through `teleop run`).
  void restart();

 private:
  plant::MmsParams model_;
  MmsEstimatorParams p_;
  double K_, D_;
  RedundantForce rf_;
  VelocityObserver obs_;
  DahlCompensator comp_;
  core::Vec3 f_s_ = core::Vec3::Zero();
  core::Vec3 fhat_prev_ = core::Vec3::Zero();
  core::Vec3 u_prev_m_ = core::Vec3::Zero();
  bool have_u_ = false;
};

/// YAML: scheme.slave: {lambda, a_x, K_s, feedforward_hz, estimator: {...}}; the model is the
/// slave plant's own parameters (the scheme needs the exact model).
struct PassivitySlaveParams {
  double lambda = 0.1;         ///< in contact (paper)
  double lambda_free = 5.0;    ///< 1/s, free space [R]; 0 = λ everywhere (the paper's law)
  double lambda_ramp_s = 0.2;  ///< from λ to lambda_free after contact ends
  double surface_memory_s = 2.0;  ///< how long the free-space target stays clipped at the last surface
  double a_x = 1.2e3;
  double K_s = 10.0;           ///< N·s/m
  double feedforward_hz = 20.0;///< cutoff of the ṙ_md differentiator; 0 = no feed-forward
  MmsEstimatorParams estimator{};
  plant::MmsParams model{};
};

class PassivitySlave : public Controller {
 public:
  explicit PassivitySlave(const PassivitySlaveParams& p);
  /// local: MMS measurement; remote: master sample (position x_m, velocity ẋ_m in SI).
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;

  const MmsEstimator& estimator() const { return est_; }
  /// Fault of the redundant force sensing this cycle (the node logs it as a fault event).
  bool sensor_fault_detected_this_step() const { return est_.sensing().fault_detected_this_step(); }
  const char* fault_event() const override {
    return sensor_fault_detected_this_step() ? "primary force sensor fault: switched to the secondary (eq. 13)" : nullptr;
  }
  const core::Vec3& reference_m() const { return x_md_; }
  const core::Vec3& sliding_error() const { return s_; }
  const PassivitySlaveParams& params() const { return p_; }

 private:
  /// x_md, v_md from a valid master sample (else hold, zero velocity); returns whether it was valid.
  bool take_reference(const core::RemoteView& remote, const core::Vec3& y_m);
  /// Axis i's contact memory and λ (step 5); limits x_t(i) to the surface just left.
  double schedule_axis(int i, double y_m, double dt_s, double& x_t_m);
  /// The low-passed derivative of r_md (the feed-forward term), zero across gaps.
  void update_feedforward(const core::Vec3& lam, const core::Vec3& x_t_m, const core::Vec3& r_md, bool valid,
                          double dt_s);

  PassivitySlaveParams p_;
  MmsEstimator est_;
  bool have_ref_ = false;
  bool prev_valid_ = false;
  core::Vec3 x_md_ = core::Vec3::Zero(), v_md_ = core::Vec3::Zero();
  core::Vec3 x_t_prev_ = core::Vec3::Zero(), v_md_prev_ = core::Vec3::Zero(), rdot_md_ = core::Vec3::Zero();
  core::Vec3 surface_hi_ = core::Vec3::Zero();   ///< max / min slave position over the last contact
  core::Vec3 surface_lo_ = core::Vec3::Zero();
  core::Vec3 contact_dir_ = core::Vec3::Zero();  ///< sign of the last contact force (0 = none yet)
  std::array<bool, 3> retreat_{false, false, false};  ///< the last contact ended with the master retreating
  core::Vec3 s_ = core::Vec3::Zero();
  core::Vec3 r_s_ = core::Vec3::Zero();
  core::Vec3 free_s_ = core::Vec3::Constant(1e9);  ///< time since contact ended per axis
};

}  // namespace teleop::control
