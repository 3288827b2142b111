#pragma once
// Higher-order Dahl hysteresis in path-length form (Cahyadi & Yamamoto 2008, eq. 8, after Helmick &
// Messner 2003), shared by the MMS plant (the "true" hysteresis) and the compensator (its copy).
//
// The paper prints (per axis, y = [q, q']ᵀ, u_p = 1):
//     ẏ = A_h(sgn ẋ) y ẋ + B_h u_p ẋ,   F_hs = C_h(sgn ẋ) y,
//     A_h = [[0, 1], [−a2, −a1 sgn ẋ]],  B_h = [0, 1]ᵀ,  C_h = [b1, b0 sgn ẋ].
// Integrated literally, the equilibrium of dy/dx = A_h y + B_h is y* = [1/a2, 0] on BOTH branches, so
// the loop shrinks to nothing after a few cycles (docs/papers.md flags it). Helmick & Messner write the model
// in the path length σ = ∫|dx| / ℓ, with the direction on the input:
//     q'' + a1 q' + a2 q = sgn(ẋ)            (primes: d/dσ)
//     h = b1 q + b0 q'                         (dimensionless Dahl output)
// Substituting dσ = sgn(ẋ) dx/ℓ on a branch gives back exactly the printed A_h(sgn), C_h(sgn) with
// y2 = dq/dx — but with B_h u_p = B_h sgn(ẋ), i.e. u_p = sgn(ẋ), not 1. That lost sign is why the
// printed form loses its loop. The form implemented here, in time, with w = [q, q'] (continuous
// across reversals, unlike dq/dx which flips sign there):
//     dw/dt = (|ẋ|/ℓ) (A w + B sgn ẋ) = (|ẋ|/ℓ) A w + B ẋ/ℓ,   A = [[0, 1], [−a2, −a1]], B = [0, 1]ᵀ
// Branch equilibria w* = ±[1/a2, 0], h* = ±b1/a2: a steady loop of half-height b1/a2 (tested).
// Rate-independent: time enters only through ẋ. Chattering: the output is continuous in w, so the
// sgn() of eq. 8 never switches the output; only the noise of an estimated ẋ can wander the state
// (handled by the compensator's deadband, control/dahl_compensator.hpp).
//
// Units (the paper gives none): σ is measured in units of `length_scale_m` and the hysteresis acts
// as an equivalent displacement  x_h = −output_scale_m · h  (force F_hs = K x_h on a stage of
// stiffness K). The minus sign makes the displacement lag the drive: counter-clockwise loop in
// (voltage, displacement), as the voltage-steered piezo of fig. 5.
#include <Eigen/Core>

namespace teleop::plant {

/// YAML: hysteresis: {enabled, a1, a2, b0, b1, length_scale_m, output_scale_m}
struct DahlParams {
  bool enabled = true;
  double a1 = 0.082;  ///< paper §4.1
  double a2 = 0.95;
  double b0 = 0.80;
  double b1 = 2.32;
  /// Path-length unit ℓ (the paper gives none). With the printed a1, a2 the model is a lightly damped
  /// resonator in path (poles −0.041 ± 0.97j per unit, Q ≈ 12), driven by the square wave sgn(ẋ).
  /// ℓ = 20 µm keeps that square wave's fundamental (π ℓ / 2X = 0.52 rad/unit for a ±60 µm stroke)
  /// below the resonance: a smooth loop whose width grows with amplitude (±20/60/100 µm strokes give
  /// 9/25/28 µm widths at x = 0), as fig. 5. With ℓ = 2 µm every reversal rings in path (overshoot
  /// ×2.9) and the force steps excite the stage's own 6 Hz, ζ 0.01 resonance.
  double length_scale_m = 20e-6;
  /// Equivalent displacement per unit Dahl output: 2.5 µm gives a 25 µm wide loop at ±60 µm
  /// (≈ 20 % of the stroke, the proportion of fig. 5).
  double output_scale_m = 2.5e-6;
};

/// Validates (throws core::ParamError naming `prefix + key`).
void validate(const DahlParams& p, const char* prefix = "hysteresis.");

/// One axis of the path-length Dahl model: state w = [q, q'], stepped exactly for a constant ẋ.
class DahlHysteresis {
 public:
  explicit DahlHysteresis(const DahlParams& p);

  /// dw/dt for state w at velocity v (m/s); used inside a plant's RK4.
  Eigen::Vector2d rate(const Eigen::Vector2d& w, double v_mps) const;
  /// Equivalent displacement x_h = −output_scale·(b1 q + b0 q') in m for state w.
  double output_m(const Eigen::Vector2d& w) const;

  /// State w advanced over dt at constant velocity v (exact: the model is LTI in σ).
  Eigen::Vector2d advance(const Eigen::Vector2d& w, double v_mps, double dt_s) const;
  /// Advance the internal state over dt at constant velocity v.
  void step(double v_mps, double dt_s) { w_ = advance(w_, v_mps, dt_s); }
  double output_m() const { return output_m(w_); }
  const Eigen::Vector2d& state() const { return w_; }
  void set_state(const Eigen::Vector2d& w) { w_ = w; }
  void reset() { w_.setZero(); }
  /// Half-height of the saturated loop, output_scale·b1/a2 (m).
  double saturated_half_height_m() const;
  const DahlParams& params() const { return p_; }

 private:
  DahlParams p_;
  Eigen::Vector2d w_ = Eigen::Vector2d::Zero();
};

}  // namespace teleop::plant
