#pragma once
// Time-domain passivity approach for a delayed bilateral coupling: a passivity observer (PO) and a
// passivity controller (PC) per port (Hannaford & Ryu, IEEE T-RA 18(1), 2002, eq. 5–12; with delay
// the time-delay power network of Ryu, Artigas & Preusche, Mechatronics 20(7), 2010, §3, eq. 6–15,
// and Artigas et al. ICRA 2010). docs/schemes.md (## tdpa).
//
// Base coupling (each node, joint space, gains per axis; x_r, ẋ_r, τ_r as received, i.e. delayed):
//   position_position: τ = kp (x_r − x) + kd (ẋ_r − ẋ)                   (both sides)
//   position_force:    slave τ_s = kp (x_r − x_s) + kd (ẋ_r − ẋ_s);  master τ_m = −force_gain τ_s,r
// τ is the effort the coupling (the "network") applies to the local device. Port power flowing INTO
// the network at this node, in watts (torque_per_effort converts the effort unit to N·m or N):
//   P(k) = −c τ(k)·ẋ(k)
// PO (Ryu et al. 2010 eq. 9–10), energies split by the sign of P:
//   E_in(k)  = Σ max(P, 0) dt     (energy the local side put into the network; SENT in energy_J)
//   E_out(k) = Σ max(−P, 0) dt    (energy the network delivered to the local side)
//   E_obs(k) = E_in,remote(k − T) − E_out(k)      with E_in,remote the newest received energy_J
// The network is passive if E_obs >= 0 at both ports for all k (eq. 12–13: what left at one port
// never exceeds what entered at the other port, as known there after the delay).
// PC (eq. 14–15, a variable damper in series with the impedance-causality port): when the coming
// output c τ·ẋ dt would make E_obs < 0,
//   α = (E_out(k−1) + c τ·ẋ dt − E_in,remote) / (c |ẋ|² dt),   clamped to [0, alpha_max]
//   τ' = τ − α ẋ,    dissipated(k) = Σ α c |ẋ|² dt
// so the observed energy stays at zero instead of going negative. passivity_controller: false runs
// the observer only (the uncompensated coupling, for comparison).
// [R] Backstop: when the damper cannot do it (α at alpha_max, or the effort clamp weakening the
// damper), the components of the clamped effort that deliver power are scaled by one factor
// β ∈ [0, 1] so the step's output is exactly what E_obs allows. Scaling never leaves the clamp, so
// E_obs ≥ 0 holds at every step by induction (tested over 10⁴ random delayed, jittered, lossy cases).
// [R] The power uses the commanded effort and the measured velocity of the same cycle (the papers'
// convention); actuator dead times (the SCARA drive's 49 ms) are outside the observed port.
// [R] E_in,remote jumps only when a new sample arrives; between arrivals it is held (a lost sample
// only delays energy, which is conservative).
// Remote invalid: no coupling (τ = 0); the observer keeps its sums.
#include <cstdint>

#include "teleop/control/controller.hpp"
#include "teleop/control/passivity.hpp"

namespace teleop::control {

enum class TdpaCoupling { PositionPosition, PositionForce };
enum class TdpaRole { Master, Slave };

/// The PO/PC of one port, usable on its own.
class TdpaPort {
 public:
  /// alpha_max: damper limit (effort·s/position), > 0; enabled = PC on; torque_per_effort > 0.
  TdpaPort(double alpha_max, bool enabled, double torque_per_effort);
  /// tau: the coupling's effort on the local device; v: its velocity; e_in_remote: the peer's E_in
  /// as last received; limit: |effort| clamp per axis, applied after the damper. Returns the effort
  /// to apply; updates E_in, E_out, dissipated.
  core::Vec3 step(const core::Vec3& tau, const core::Vec3& v, double e_in_remote_J, double dt_s, double limit);
  double energy_in_J() const { return e_in_; }
  double energy_out_J() const { return e_out_; }
  /// E_in,remote − E_out after the last step.
  double observed_J() const { return e_obs_; }
  double dissipated_J() const { return e_diss_; }
  double alpha() const { return alpha_; }
  /// Scaling factor of the backstop this step (1 = not engaged).
  double beta() const { return beta_; }

 private:
  double alpha_max_;
  bool enabled_;
  double c_;
  double e_in_ = 0, e_out_ = 0, e_obs_ = 0, e_diss_ = 0, alpha_ = 0, beta_ = 1;
};

/// YAML (scheme.*): coupling (position_position | position_force), kp, kd (per axis), force_gain,
/// passivity_controller (bool), alpha_max, output_limit; torque_per_effort from the plant.
struct TdpaParams {
  TdpaCoupling coupling = TdpaCoupling::PositionPosition;
  core::Vec3 kp = core::Vec3::Constant(3.0);  ///< effort/position
  core::Vec3 kd = core::Vec3::Constant(0.2);  ///< effort·s/position
  double force_gain = 1.0;                    ///< position_force: master renders −force_gain τ_s
  bool passivity_controller = true;
  double alpha_max = 50.0;                    ///< effort·s/position
  double output_limit = 12.0;                 ///< |effort| clamp per axis
  double torque_per_effort = 1.0;             ///< see WaveParams
  /// Multiplies the received position and velocity: a_x on the MMS master, whose slave sends
  /// slave metres (the channel works in master units, see MmsTdpaSlave).
  double remote_scale = 1.0;
};

class TdpaController : public Controller {
 public:
  /// Throws ParamError naming "kp", "kd", "force_gain", "alpha_max", "output_limit", "torque_per_effort".
  TdpaController(TdpaRole role, const TdpaParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position/velocity measured; force = the effort applied; energy_J = E_in, energy_out_J = E_out
  /// (cumulative, J).
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override {}  // energies are cumulative over the run: the peer relies on them

  const TdpaPort& port() const { return port_; }
  const TdpaParams& params() const { return p_; }

 private:
  TdpaRole role_;
  TdpaParams p_;
  TdpaPort port_;
  double e_in_remote_J_ = 0.0;
  core::Vec3 tau_ = core::Vec3::Zero();
};

/// TDPA for the micromanipulator: PHANToM master (a TdpaController with remote_scale = a_x, effort
/// in N) and this MMS slave. The channel lives in master units, as for MmsWaveSlave: the slave's
/// port is x^m = a_x y_s, ẋ^m = a_x x̂̇_s, F^m = a_f F_s, so both ports exchange one power pair and
/// E_in, E_out of both nodes are master-side joules. The slave's coupling effort F^m (the PD of
/// TdpaParams on x_m − x^m, through its own PO/PC) becomes F_s = F^m / a_f on the stage, added to the
/// model-based cancellation of the flexure and the hysteresis (MmsEstimator, as the passivity and
/// wave slaves): actuator force = K y_s + D x̂̇_s − F̂hs + F_s. At rest in contact the PD balances the
/// contact force, the master's PD reflects it: the operator feels −a_f Fe.
/// YAML: scheme: {kind: tdpa, a_x, a_f, kp, kd, alpha_max, passivity_controller, output_limit, ...}
struct MmsTdpaSlaveParams {
  TdpaParams tdpa{};  ///< master-unit gains (N/m, N·s/m), output_limit in master N
  double a_x = 1.2e3;
  double a_f = 1e4;
  MmsEstimatorParams estimator{};
  plant::MmsParams model{};
};

/// Master-unit defaults for the MMS pair: kp 300 N/m, kd 10 N·s/m (36 N/m, 1.2 N·s/m on the stage:
/// 4.3 Hz, ζ 0.45 with its 0.05 kg; on the Omni with a 0.3 kg hand ζ 0.49), damper ≤ 200 N·s/m,
/// |F| ≤ 1.9 N per axis (the Omni's 3.3 N norm). remote_scale = a_x for the master, 1 for the slave.
TdpaParams mms_tdpa_params(TdpaRole role, double a_x = 1.2e3);

class MmsTdpaSlave : public Controller {
 public:
  explicit MmsTdpaSlave(const MmsTdpaSlaveParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position y_s, velocity x̂̇_s (slave SI); force f_s (N, fused sensors); energy_J = E_in,
  /// energy_out_J = E_out (master J).
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override { est_.restart(); }  // the energies are cumulative: the peer relies on them
  const char* fault_event() const override {
    return est_.sensing().fault_detected_this_step() ? "primary force sensor fault: switched to the secondary (eq. 13)" : nullptr;
  }
  const TdpaController& tdpa() const { return tdpa_; }
  const MmsEstimator& estimator() const { return est_; }

 private:
  MmsTdpaSlaveParams p_;
  TdpaController tdpa_;
  MmsEstimator est_;
};

}  // namespace teleop::control
