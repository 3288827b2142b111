#include "teleop/plant/dahl.hpp"

#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

DahlParams DahlParams::second_order_path() {
  DahlParams p;
  p.form = DahlForm::SecondOrderPath;
  p.length_scale_m = 20e-6;
  p.output_scale_m = 2.5e-6;
  return p;
}

void validate(const DahlParams& p, const char* prefix) {
  const std::string pre = prefix;
  core::require_nonnegative(pre + "a1", p.a1);
  core::require_positive(pre + "a2", p.a2);  // a2 > 0: the branch equilibrium 1/a2 must exist
  core::require_nonnegative(pre + "b0", p.b0);
  core::require_nonnegative(pre + "b1", p.b1);
  core::require_positive(pre + "length_scale_m", p.length_scale_m);
  core::require_nonnegative(pre + "output_scale_m", p.output_scale_m);
  if (p.form == DahlForm::FirstOrder && p.enabled && !(2.0 * p.output_scale_m < p.length_scale_m)) {
    // After a reversal from saturation dx_h/du = −2H/ℓ: at 2H >= ℓ the stage would move against its input.
    throw core::ParamError(pre + "output_scale_m", "value " + core::fmt_value(p.output_scale_m) +
                                                       " must be < length_scale_m / 2 = " +
                                                       core::fmt_value(0.5 * p.length_scale_m) +
                                                       " (else the displacement moves against the input after a reversal)");
  }
  if (p.form == DahlForm::SecondOrderPath && p.a1 == 0.0) {
    // a1 = 0 leaves the path-length dynamics undamped: the loop would ring forever.
    throw core::ParamError(pre + "a1", "must be > 0 (a1 = 0 gives an undamped, ringing loop)");
  }
}

DahlHysteresis::DahlHysteresis(const DahlParams& p) : p_(p) { validate(p_); }

Eigen::Vector2d DahlHysteresis::rate(const Eigen::Vector2d& w, double v_mps) const {
  if (!p_.enabled) return Eigen::Vector2d::Zero();
  const double s = std::abs(v_mps) / p_.length_scale_m;
  if (p_.form == DahlForm::FirstOrder) return {-s * w(0) + v_mps / p_.length_scale_m, 0.0};
  return {s * w(1), s * (-p_.a2 * w(0) - p_.a1 * w(1)) + v_mps / p_.length_scale_m};
}

double DahlHysteresis::output_m(const Eigen::Vector2d& w) const {
  if (!p_.enabled) return 0.0;
  if (p_.form == DahlForm::FirstOrder) return -p_.output_scale_m * w(0);
  return -p_.output_scale_m * (p_.b1 * w(0) + p_.b0 * w(1));
}

Eigen::Vector2d DahlHysteresis::advance(const Eigen::Vector2d& w, double v_mps, double dt_s) const {
  if (!p_.enabled || v_mps == 0.0 || !(dt_s > 0.0) || !std::isfinite(v_mps)) return w;
  // In σ the model is dw/dσ = A w + B sgn: w(σ) = w* + e^{Aσ}(w0 − w*), w* = [sgn/a2, 0].
  const double sg = v_mps > 0.0 ? 1.0 : -1.0;
  const double sigma = std::abs(v_mps) * dt_s / p_.length_scale_m;
  if (p_.form == DahlForm::FirstOrder) return {sg + std::exp(-sigma) * (w(0) - sg), 0.0};
  const Eigen::Vector2d ws(sg / p_.a2, 0.0);
  Eigen::Matrix2d A;
  A << 0.0, 1.0, -p_.a2, -p_.a1;
  // e^{Aσ} by Cayley–Hamilton for a 2×2 with eigenvalues α ± β (β real or imaginary).
  const double alpha = -0.5 * p_.a1;
  const double disc = p_.a2 - 0.25 * p_.a1 * p_.a1;
  const Eigen::Matrix2d N = A - alpha * Eigen::Matrix2d::Identity();
  double c = 1.0, sdiv = sigma;  // cos-like and sin(βσ)/β-like terms
  if (disc > 1e-12) {
    const double beta = std::sqrt(disc);
    c = std::cos(beta * sigma);
    sdiv = std::sin(beta * sigma) / beta;
  } else if (disc < -1e-12) {
    const double beta = std::sqrt(-disc);
    c = std::cosh(beta * sigma);
    sdiv = std::sinh(beta * sigma) / beta;
  }
  const Eigen::Matrix2d E = std::exp(alpha * sigma) * (c * Eigen::Matrix2d::Identity() + sdiv * N);
  return ws + E * (w - ws);
}

double DahlHysteresis::saturated_half_height_m() const {
  if (!p_.enabled) return 0.0;
  return p_.form == DahlForm::FirstOrder ? p_.output_scale_m : p_.output_scale_m * p_.b1 / p_.a2;
}

}  // namespace teleop::plant
