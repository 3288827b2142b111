#pragma once
// Reduced-order Luenberger velocity observer, per axis (Cahyadi & Yamamoto 2008, eq. 11–12):
//     ż  = −(K/M) y − (D/M)(z + L y) + U − L (z + L y)
//     x̂₂ = z + L y                                     (velocity estimate)
//     U  = (Fs(v) + F̂hs − Fe)/M                          (known input, as an acceleration)
// Estimation error e = ẋ − x̂₂ obeys ė = −(D/M + L) e: the pole is −(D/M + L); the paper places it at
// −10 (§4.1), so L = 10 − D/M (> 0 required). Integrated with RK4 (§4.1) over the last sample
// interval [t_{k−1}, t_k]: y is interpolated linearly between the two newest samples and U is the
// input applied during that interval (a D/A holds its value, so U is constant there). Why not
// integrate forward from t_k with y held: that biases the estimate by ≈ (K/M)·ẏ·dt/(2·pole), 7 % of
// the velocity at 1 kHz for this plant; interpolating the two known samples removes it.
//
// Optional force-bias state (bias_pole_rad_s > 0; 0 = the paper's observer above). A constant
// error ΔF in the model force (strain-gauge drift, a contact force hidden in eq. 13's zero band,
// the K·q of the 12-bit position LSB q) biases the reduced-order estimate by ΔF/(M·pole) — 2 m/s
// per N here — and the passivity slave turns a velocity bias b into a position error b/λ (λ = 0.1):
// 1e-6 N -> ≈20 µm at rest (measured through `teleop run`: the slave stuck on the object while the
// master retreated; docs/schemes.md). With the bias state d (an acceleration, ḋ = 0) the unknowns
// are w = [ẋ, d], z = w − [L1, L2] y, and
//     ż1 = −(D/M + L1) z1 + z2 + (−K/M − (D/M) L1 + L2 − L1²) y + U,    ż2 = −L2 z1 − L2 L1 y
// with error polynomial s² + (D/M + L1) s + L2 = (s + pole)(s + bias_pole):
//     L1 = pole + bias_pole − D/M,  L2 = pole·bias_pole.  A constant ΔF then leaves no velocity bias.
#include "teleop/core/types.hpp"

namespace teleop::control {

/// YAML: observer: {mass_kg, damping_Ns_per_m, stiffness_N_per_m, pole_rad_s, substeps}
struct VelocityObserverParams {
  double mass_kg = 0.05;
  double damping_Ns_per_m = 0.0;
  double stiffness_N_per_m = 0.0;
  double pole_rad_s = 10.0;  ///< magnitude of the observer pole (placed at −pole_rad_s)
  int substeps = 4;          ///< RK4 sub-steps per sample interval
  double bias_pole_rad_s = 0.0;  ///< > 0: estimate a constant force bias with this pole; 0 = off
};

class VelocityObserver {
 public:
  /// Throws core::ParamError("pole_rad_s") unless pole_rad_s > D/M (L must be positive).
  explicit VelocityObserver(const VelocityObserverParams& p);

  /// Start from position y and velocity guess v0.
  void reset(const core::Vec3& y, const core::Vec3& v0 = core::Vec3::Zero());
  /// New sample y_now (m); u_prev_mps2 = U applied since the previous sample (m/s²); dt_s the
  /// sample interval. The first call only initialises (estimate 0). Returns the velocity estimate.
  const core::Vec3& update(const core::Vec3& y_now, const core::Vec3& u_prev_mps2, double dt_s);
  const core::Vec3& estimate() const { return v_hat_; }
  double gain_L() const { return L_; }
  /// The observer pole −(D/M + L), rad/s (without the bias state; with it: −pole_rad_s).
  double pole() const { return p_.bias_pole_rad_s > 0.0 ? -p_.pole_rad_s : -(p_.damping_Ns_per_m / p_.mass_kg + L_); }
  /// Estimated force bias d̂·M (N) per axis; zero without the bias state.
  core::Vec3 bias_N() const { return p_.mass_kg * (z2_ + L2_ * y_prev_); }
  bool initialised() const { return init_; }
  const VelocityObserverParams& params() const { return p_; }

 private:
  VelocityObserverParams p_;
  double L_ = 0.0;
  double L2_ = 0.0;  ///< bias-state gain (0 without it)
  bool init_ = false;
  core::Vec3 z_ = core::Vec3::Zero();
  core::Vec3 z2_ = core::Vec3::Zero();
  core::Vec3 y_prev_ = core::Vec3::Zero();
  core::Vec3 v_hat_ = core::Vec3::Zero();
};

}  // namespace teleop::control
