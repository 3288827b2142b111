#pragma once
// Dahl hysteresis compensator (Cahyadi & Yamamoto 2008, §2.1 and §4.1, fig. 11–12): a copy of the
// plant's higher-order Dahl model (plant/dahl.hpp, path-length form of eq. 8) driven by a velocity —
// the OBSERVED velocity x̂₂ (control/velocity_observer.hpp) as in the paper, or the rate of the
// applied input (control::DahlDrive::Command, the default of MmsEstimator) — giving
//     F̂hs = K · x_h(ŵ)          and the actuator adds −F̂hs.
// Measured (dahl_compensator_test, 1 Hz ±60 µm voltage steering, first-order plant model): loop width
// 15.0 µm uncompensated, 0.18 µm command-driven, 9.7 µm observed-velocity-driven (which also excites
// the ζ = 0.01 stage); per stroke ±10…±100 µm in docs/schemes.md.
// Chattering (fig. 12: "chattering occur due to non-smooth Signum function"): in the path-length
// form sgn(ẋ) never switches the output (w is continuous across a reversal; the sign only sets the
// branch target), so the chattering of the printed form does not arise. What remains is the
// observer's noise: at rest x̂₂ dithers around 0 and every dither adds path length, which relaxes ŵ
// toward zero. A velocity deadband removes that: |x̂₂| < deadband_mps advances nothing. The path
// lost in the deadband at a reversal is ≈ deadband²/|ẍ| — 0.04 µm for 5 µm/s at the ±60 µm, 0.5 Hz
// stroke, against a 35 µm path-length unit — so the deadband costs no accuracy.
#include "teleop/core/types.hpp"
#include "teleop/plant/dahl.hpp"

#include <array>

namespace teleop::control {

/// YAML: dahl_compensator: {hysteresis: {...}, stiffness_N_per_m, deadband_mps, enabled}
struct DahlCompensatorParams {
  plant::DahlParams hysteresis{};
  double stiffness_N_per_m = 71.06;  ///< the plant's K (M ω²)
  double deadband_mps = 5e-6;
  bool enabled = true;
};

class DahlCompensator {
 public:
  explicit DahlCompensator(const DahlCompensatorParams& p);
  /// Advance with the observed velocity over dt; returns F̂hs (N) per axis (add −F̂hs to the drive).
  const core::Vec3& step(const core::Vec3& v_hat_mps, double dt_s);
  const core::Vec3& estimate_N() const { return f_hat_; }
  /// Exact inverse for an input-driven stage (plant::HysteresisDrive::Input): the input-equivalent
  /// displacement u (m) such that u + x_h(state advanced along u_prev -> u) = target_m, i.e. the drive
  /// that yields the target displacement once the hysteresis has moved with it. Local fixed-point
  /// refinement of the lagged inverse target − x_h(now); never throws.
  double inverse_input_m(int axis, double u_prev_m, double target_m) const;
  void reset();
  const DahlCompensatorParams& params() const { return p_; }

 private:
  DahlCompensatorParams p_;
  std::array<plant::DahlHysteresis, 3> axes_;
  core::Vec3 f_hat_ = core::Vec3::Zero();
};

}  // namespace teleop::control
