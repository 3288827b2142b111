#pragma once
// Cascade P local position loop of the SCARA joints (Cahyadi et al., IJRA 2012, seeds 001/004,
// section 3.3, fig. 13): outer position loop P, inner armature-current loop P, per joint:
//     I_ref = K_pos (θ_ref − θ)              K_pos = 0.32264 A/rad
//     V     = K_cur (I_ref − I_meas)         K_cur = 2.3522 V/A
// (Ziegler–Nichols frequency-response tuning in MATLAB's SISO tool, as printed; the paper gives no
// units — we read them in SI: rad, A, V.) The current feedback I_meas is the ACS714 reading, which
// plant::ScaraPlant reports in Measurement.effort (A) — with its 0.056 s total dead time the inner
// loop's ultimate gain is ≈ 4.7 V/A, so 2.3522 ≈ ½ K_u, consistent with Z–N.
// Reference: set_reference(), or, with follow_remote, the remote position when it is valid (the
// last one is held otherwise) — a position-forwarding slave. Output: Command.effort in V, clamped to
// ±output_limit_V. Joints 0 and 1 only (axis 2 stays 0). No integrator: a P-P cascade on an
// integrating plant has no steady-state error without load torque.
#include "teleop/control/controller.hpp"

namespace teleop::control {

struct CascadePParams {
  double position_gain_A_per_rad = 0.32264;
  double current_gain_V_per_A = 2.3522;
  double output_limit_V = 12.0;
  double current_limit_A = 0.0;  ///< |I_ref| clamp; 0 = none
  bool follow_remote = false;
};

class CascadeP : public Controller {
 public:
  /// Keys: "position_gain_A_per_rad", "current_gain_V_per_A", "output_limit_V", "current_limit_A".
  explicit CascadeP(const CascadePParams& p = {});
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  void set_reference(const core::Vec3& theta_ref_rad) { ref_ = theta_ref_rad; }
  const core::Vec3& reference() const { return ref_; }
  /// Inner-loop current reference of the last step, A.
  const core::Vec3& current_reference_A() const { return iref_; }
  const CascadePParams& params() const { return p_; }

 private:
  CascadePParams p_;
  core::Vec3 ref_ = core::Vec3::Zero();
  core::Vec3 iref_ = core::Vec3::Zero();
};

}  // namespace teleop::control
