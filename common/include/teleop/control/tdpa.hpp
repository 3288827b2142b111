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
// [R] The power uses the commanded effort and the measured velocity of the same cycle (the papers'
// convention); actuator dead times (the SCARA drive's 49 ms) are outside the observed port.
// [R] E_in,remote jumps only when a new sample arrives; between arrivals it is held (a lost sample
// only delays energy, which is conservative).
// Remote invalid: no coupling (τ = 0); the observer keeps its sums.
#include <cstdint>

#include "teleop/control/controller.hpp"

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

 private:
  double alpha_max_;
  bool enabled_;
  double c_;
  double e_in_ = 0, e_out_ = 0, e_obs_ = 0, e_diss_ = 0, alpha_ = 0;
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
};

class TdpaController : public Controller {
 public:
  /// Throws ParamError naming "kp", "kd", "force_gain", "alpha_max", "output_limit", "torque_per_effort".
  TdpaController(TdpaRole role, const TdpaParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  /// position/velocity measured; force = the effort applied; energy_J = E_in (cumulative, J).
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

}  // namespace teleop::control
