#pragma once
// PHANToM Omni / Desktop master (Cahyadi & Yamamoto 2008, §2.3, eq. 14):
//     M_m(x) ẍ_m + C_m(x, ẋ) ẋ_m + N_m(x, ẋ) = F_hum + u_m
// reduced to a Cartesian-equivalent, decoupled 3-DOF model at the stylus tip:
//     m ẍ_m + b ẋ_m = F_hum + sat(u_m)
// Why: the paper omits M_m, C_m, N_m; around the workspace centre the apparent tip mass is nearly
// constant, gravity is balanced by the device (counterweight + firmware), and Coriolis terms are
// second order at hand speeds (< 0.3 m/s). sat() limits |u_m| (the vector norm, direction kept) to
// the peak force. Workspace: a box; at its faces the position is clamped and the velocity into the
// face zeroed (the mechanical stops). Discretised exactly per axis (ZOH of a mass–damper).
// Sensing: encoder-resolution quantisation of the position; the velocity is a first-order
// low-passed finite difference of the quantised position (how OpenHaptics-style drivers report
// it); no force sensor (Measurement.force = 0; F_hum is unknown to the controller).
// Axes: x right, y up, z toward the user (OpenHaptics convention). Units m, m/s, N.
// Numbers (SensAble data sheets, as commonly quoted — not re-verified here):
//   Omni:    apparent tip mass 45 g, peak force 3.3 N, workspace 160 W × 120 H × 70 D mm,
//            position resolution > 450 dpi (≈ 0.055 mm)
//   Desktop: apparent tip mass 75 g (spec: "< 75 g"), peak force 7.9 N, workspace 160 × 130 × 130 mm,
//            resolution > 1100 dpi (≈ 0.023 mm)
// Viscous damping is not published: 0.05 N·s/m is assumed (backdrive friction is small).
#include "teleop/plant/plant.hpp"

namespace teleop::plant {

/// YAML: master.device.plant (kind: phantom): {model, mass_kg, damping_Ns_per_m, force_limit_N,
/// workspace_min_m, workspace_max_m, encoder_resolution_m, velocity_cutoff_hz}
struct PhantomParams {
  double mass_kg = 0.045;
  double damping_Ns_per_m = 0.05;
  double force_limit_N = 3.3;
  core::Vec3 workspace_min_m = core::Vec3(-0.080, -0.060, -0.035);
  core::Vec3 workspace_max_m = core::Vec3(0.080, 0.060, 0.035);
  double encoder_resolution_m = 0.0254 / 450.0;  ///< 0 = no quantisation
  double velocity_cutoff_hz = 50.0;  ///< τ = 3.2 ms: the slave tracks this velocity, so its lag is tracking error

  static PhantomParams omni();
  static PhantomParams desktop();
};

/// Throws core::ParamError naming the key.
void validate(const PhantomParams& p);

class PhantomPlant : public Plant {
 public:
  explicit PhantomPlant(const PhantomParams& p, const core::Vec3& x0 = core::Vec3::Zero());

  /// u.effort = actuator force (N), external = F_hum (N).
  void step(const core::Command& u, const core::Vec3& external, double dt_s) override;
  core::Measurement measure() const override { return meas_; }
  core::Vec3 true_position() const override { return x_; }
  core::Vec3 true_velocity() const override { return v_; }
  int dof() const override { return 3; }
  /// The force actually applied after the limit (N).
  const core::Vec3& applied_force_N() const { return u_applied_; }
  const PhantomParams& params() const { return p_; }

 private:
  void sense(double dt_s);

  PhantomParams p_;
  double t_ = 0.0;
  core::Vec3 x_ = core::Vec3::Zero();
  core::Vec3 v_ = core::Vec3::Zero();
  core::Vec3 u_applied_ = core::Vec3::Zero();
  core::Vec3 last_q_ = core::Vec3::Zero();
  core::Measurement meas_{};
};

}  // namespace teleop::plant
