#pragma once
// Mixed-sensitivity H∞ synthesis per axis, as in Escareno, Abadie, Rakotondrabe, Piat,
// "H∞-based Position Control of a 2DOF Piezocantilever Using Magnetic Sensors", eq. 11–18:
//
//   exogenous w = [δr, I], control u = U, measurement y = e = δr − δ, δ = G U + W3 I,
//   outputs  O1 = W1 e,  O2 = W2 U                      (fig. 9–10; eq. 13 with S = (1 + G C)⁻¹:
//   O1 = W1 S δr − W1 S W3 I,  O2 = W2 C S δr − W2 W3 C S I),  find C with ‖F_l(P, C)‖∞ < γ (eq. 11).
//
// Weights (eq. 16–18), RECONSTRUCTED from the stated specs (form = reconstructed, default):
//   1/W1      = (k s + 3 ε / tr) / (s + 3/tr)       DC gain ε: |S(0)| < γ ε (1 % static error);
//   1/(W1 W3) = (k_b s + 3 ε_b / tr_b) / (s + 3/tr_b) W3 = W1W3 / W1 (2 states);
//   W2        = δmax / Umax                          so |C S| < γ Umax/δmax: δr = δmax needs ≤ Umax.
// As printed (form = printed): the numerator constants are 3/ε and 3/ε_b (DC gain tr/ε = 3, i.e. a
// 300 % static-error bound), and 1/W2 = δmax/Umax (a bound of 3.5 V/µm on C S: 35 µm → 122 V).
// The generalized plant P has the states [W1 (1), W3 (2), G (4)] = 7, so the central controller has
// order 7, the order the paper obtained.
// Solver: SLICOT SB10FD (Glover–Doyle two-Riccati formulas) for a given γ inside a bisection on γ;
// each candidate must give a finite controller and an internally stable closed loop (eigenvalues
// of F_l(P, C)). The controller used is the one at γ_used = (1 + backoff)·γ_min (the central
// controller at γ_min itself has poles running to infinity). No stabilizing solution with
// γ <= gamma_max -> core::ParamError(prefix + "weights"); assumption failures of SB10FD (D12/D21
// rank, jω-axis zeros) -> core::ParamError with SLICOT's diagnosis. Never a NaN controller.
// Discretisation: Tustin (bilinear, no prewarp) at the slave period.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "teleop/plant/lti.hpp"

namespace teleop::control {

enum class WeightForm { Reconstructed, Printed };

/// YAML: weights: {form, tr_s, eps, k, tr_b_s, eps_b, k_b, delta_max_um, u_max_V}
struct MixedSensitivityWeights {
  WeightForm form = WeightForm::Reconstructed;
  double tr_s = 0.030;  ///< eq. 16: settling time
  double eps = 0.01;    ///< static error
  double k = 1.0;       ///< high-frequency bound of |S|
  double tr_b_s = 0.010;  ///< eq. 17
  double eps_b = 0.02;
  double k_b = 1.0;
  double delta_max_um = 35.0;  ///< eq. 18 (y: 35 µm, z: 20 µm)
  double u_max_V = 10.0;
};

/// Throws core::ParamError naming the key (with `prefix`).
void validate(const MixedSensitivityWeights& w, const std::string& prefix = "");

plant::StateSpace weight_w1(const MixedSensitivityWeights& w);  ///< W1(s), 1 state
plant::StateSpace weight_w3(const MixedSensitivityWeights& w);  ///< W3(s), 2 states
double weight_w2(const MixedSensitivityWeights& w);             ///< W2, static

/// Generalized plant P (inputs [δr, I, U], outputs [O1, O2, e]) for the plant G and the weights.
plant::StateSpace generalized_plant(const plant::StateSpace& G, const MixedSensitivityWeights& w);

/// Lower LFT F_l(P, K) with the last `nmeas` outputs of P fed to K and K's outputs to the last
/// `ncon` inputs of P (D22 ≠ 0 handled). Throws core::ParamError("K") when I − DK·D22 is singular.
plant::StateSpace lft_lower(const plant::StateSpace& P, const plant::StateSpace& K, int nmeas, int ncon);

/// Largest singular value of sys(jω) over `grid` (rad/s).
double hinf_norm_on_grid(const plant::StateSpace& sys, const std::vector<double>& grid_rad_s);
/// Log-spaced grid from w_lo to w_hi with n points.
std::vector<double> log_grid(double w_lo, double w_hi, int n);

/// YAML: synthesis: {gamma_max, rel_tol, backoff}
struct HinfOptions {
  double gamma_max = 100.0;  ///< give up above this γ (the problem is then called infeasible)
  double rel_tol = 1e-3;     ///< bisection stops when (γ_hi − γ_lo) <= rel_tol · γ_hi
  double backoff = 0.01;     ///< γ_used = (1 + backoff) γ_min
};

struct HinfDesign {
  plant::StateSpace controller;   ///< K(s): e (µm) -> U (V)
  plant::StateSpace closed_loop;  ///< F_l(P, K): [δr, I] -> [O1, O2]
  plant::StateSpace P;
  double gamma_min = 0.0;   ///< smallest feasible γ found (within rel_tol)
  double gamma_used = 0.0;  ///< γ of the returned controller
  int order = 0;
  int iterations = 0;       ///< SB10FD calls
  Eigen::VectorXcd controller_poles;
  Eigen::VectorXcd closed_loop_poles;
  double rcond[4] = {0, 0, 0, 0};  ///< SB10FD's reciprocal condition numbers at γ_used
};

/// The synthesis (header comment). `prefix` names the config path in errors (e.g. "control.y.").
HinfDesign synthesize_hinf(const plant::StateSpace& G, const MixedSensitivityWeights& w,
                           const HinfOptions& opt = {}, const std::string& prefix = "");

/// Tustin (bilinear) discretisation x[k+1] = Ad x[k] + Bd u[k], y[k] = Cd x[k] + Dd u[k].
/// Throws core::ParamError("dt_s") when I − A·dt/2 is singular (a pole at s = 2/dt).
plant::DiscreteStateSpace discretize_tustin(const plant::StateSpace& sys, double dt_s);

/// A SISO discrete controller with its state: u[k] = Cd x + Dd e[k]; x ← Ad x + Bd e[k].
/// Non-finite e is treated as 0 (the measurement layer flags it); the state never becomes NaN.
class DiscreteSiso {
 public:
  DiscreteSiso() = default;
  explicit DiscreteSiso(plant::DiscreteStateSpace d);
  double step(double e);
  void reset() { x_.setZero(); }
  const plant::DiscreteStateSpace& discrete() const { return d_; }

 private:
  plant::DiscreteStateSpace d_;
  Eigen::VectorXd x_;
};

/// Step-response figures of a sampled signal y(t_k) = y[k] for a step of the reference from y0 to
/// r at t = 0. Definitions (docs/piezo.md): settling = first time after which |y − r| stays within
/// 2 % of |r − y0|; overshoot = max over the record of (y − r)·sgn(r − y0) / |r − y0| (%, >= 0);
/// static error = |mean of y over the last 10 % of the record − r| / |r − y0| (%);
/// peak_u = max |u|.
struct StepFigures {
  double settling_s = 0.0;
  double overshoot_pct = 0.0;
  double static_error_pct = 0.0;
  double peak_u_V = 0.0;
  bool settled = false;  ///< false when the record ends outside the 2 % band
};
StepFigures step_figures(const std::vector<double>& y, const std::vector<double>& u, double dt_s, double y0, double r);

}  // namespace teleop::control
