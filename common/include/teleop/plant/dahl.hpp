#pragma once
// Dahl hysteresis in path-length form (Cahyadi & Yamamoto 2008, eq. 8, after Helmick & Messner 2003),
// shared by the MMS plant (the "true" hysteresis) and the compensator (its copy). Two forms:
//   DahlForm::FirstOrder (default): Dahl's model with exponent 1, in path length σ = ∫|dx|/ℓ:
//       dw/dσ = sgn(ẋ) − w,     x_h = −output_scale_m · w,     |w| ≤ 1.
//     Its loop keeps one direction at every amplitude and grows monotonically with it up to the
//     saturated height: at x = 0 the width is 2·H·[1 − (1 + tanh r)·e^{−r}], r = X/ℓ, H = output_scale
//     (≈ H r²/2 for small strokes, Rayleigh's law; → 2H). With ℓ = 35 µm, H = 12 µm:
//     ±10/20/40/60/80/100 µm give 0.95/3.5/10.1/15.6/19.2/21.3 µm (saturation 24 µm), as fig. 5/11.
//     Right after a reversal from saturation dx_h/du = −2H/ℓ: with 2H/ℓ ≥ 1 the stage would move
//     AGAINST its input for a moment (no piezo does; and a compensator inverting that map chatters),
//     so validate() requires 2H < ℓ; here 2H/ℓ = 0.69.
//   DahlForm::SecondOrderPath: the paper's higher-order form with the printed a1, a2, b0, b1 (below).
//     Kept for comparison: with a1 = 0.082 it is a Q ≈ 12 resonator in path, so its loop rings: the
//     width at x = 0 changes sign and size with the stroke (ℓ = 20 µm: −1.2/−10/+46/+25/+28/−28 µm at
//     ±10…±100 µm; plant/dahl_test). A second-order path model keeps its direction at every stroke
//     only if its poles are real and its zero b1/b0 lies between them (then it is two first-order
//     Dahl elements in parallel with positive weights); no assignment of the printed numbers does that.
//
// The second-order form:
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

enum class DahlForm { FirstOrder, SecondOrderPath };

/// YAML: hysteresis: {enabled, a1, a2, b0, b1, length_scale_m, output_scale_m}
struct DahlParams {
  bool enabled = true;
  DahlForm form = DahlForm::FirstOrder;
  /// a1, a2, b0, b1: the printed coefficients, used by DahlForm::SecondOrderPath only.
  double a1 = 0.082;  ///< paper §4.1
  double a2 = 0.95;
  double b0 = 0.80;
  double b1 = 2.32;
  /// Path-length unit ℓ (the paper gives none). FirstOrder: the path over which the loop saturates
  /// (1 − e^{−1} of the way per ℓ); 35 µm brings the loop near saturation (89 %) at the ±100 µm travel.
  /// SecondOrderPath: 20 µm was its value (SecondOrderPath with ℓ = 2 µm rings ×2.9 at every reversal).
  double length_scale_m = 35e-6;
  /// Equivalent displacement per unit Dahl output. FirstOrder: the saturated half-height H, 12 µm —
  /// a 15.6 µm loop at ±60 µm (13 % of the stroke; fig. 5's loop is of that order), 24 µm saturated;
  /// must be < ℓ/2 (header).
  /// SecondOrderPath: 2.5 µm was its value (25 µm loop at ±60 µm).
  double output_scale_m = 12e-6;

  /// The paper's second-order form with its earlier scales (ℓ = 20 µm, 2.5 µm per unit).
  static DahlParams second_order_path();
};

/// Validates (throws core::ParamError naming `prefix + key`).
void validate(const DahlParams& p, const char* prefix = "hysteresis.");

/// One axis of the path-length Dahl model: state w = [q, q'] (SecondOrderPath) or [w, 0]
/// (FirstOrder), stepped exactly for a constant ẋ.
class DahlHysteresis {
 public:
  explicit DahlHysteresis(const DahlParams& p);

  /// dw/dt for state w at velocity v (m/s); used inside a plant's RK4.
  Eigen::Vector2d rate(const Eigen::Vector2d& w, double v_mps) const;
  /// Equivalent displacement in m for state w: −output_scale·(b1 q + b0 q') (SecondOrderPath),
  /// −output_scale·w (FirstOrder).
  double output_m(const Eigen::Vector2d& w) const;

  /// State w advanced over dt at constant velocity v (exact: the model is LTI in σ).
  Eigen::Vector2d advance(const Eigen::Vector2d& w, double v_mps, double dt_s) const;
  /// Advance the internal state over dt at constant velocity v.
  void step(double v_mps, double dt_s) { w_ = advance(w_, v_mps, dt_s); }
  double output_m() const { return output_m(w_); }
  const Eigen::Vector2d& state() const { return w_; }
  void set_state(const Eigen::Vector2d& w) { w_ = w; }
  void reset() { w_.setZero(); }
  /// Half-height of the saturated loop (m): output_scale·b1/a2 (SecondOrderPath), output_scale.
  double saturated_half_height_m() const;
  const DahlParams& params() const { return p_; }

 private:
  DahlParams p_;
  Eigen::Vector2d w_ = Eigen::Vector2d::Zero();
};

}  // namespace teleop::plant
