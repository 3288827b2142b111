#include "teleop/plant/cantilever.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

namespace {

StateSpace static_gain(double k) {
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(0, 0);
  s.B = Eigen::MatrixXd::Zero(0, 1);
  s.C = Eigen::MatrixXd::Zero(1, 0);
  s.D = Eigen::MatrixXd::Constant(1, 1, k);
  return s;
}

// k (s + z1)/(s + p1) · (s + z2)/(s + p2) · (s² + a1 s + a0)/(s² + b1 s + b0)
StateSpace cascade(double k, double z1, double p1, double z2, double p2, double a1, double a0, double b1, double b0) {
  return series(series(series(static_gain(k), first_order_section(z1, p1)), first_order_section(z2, p2)),
                second_order_section(a1, a0, b1, b0));
}

}  // namespace

StateSpace cantilever_model(CantileverAxis axis, CantileverForm form) {
  const bool printed = form == CantileverForm::Printed;
  if (axis == CantileverAxis::Y) {
    // (s − 6863)(s ∓ 30): printed (s − 30), reconstructed (s + 30).
    return cascade(-0.4329, -6863.0, 2913.0, printed ? -30.0 : 30.0, 27.0, 1.19, 4.96e7, 457.0, 1.5e7);
  }
  // Reconstructed: the gain that gives the stated range, ±25 µm at ±10 V (DC gain 2.5 µm/V).
  const double unit_dc = (6838.0 * 39.0 * 2.17e7) / (1063.0 * 35.0 * 1.5e7);
  const double k = printed ? 1.78 : kGzDcGainReconstructed_um_per_V / unit_dc;
  return cascade(k, 6838.0, 1063.0, 39.0, 35.0, -3304.0, 2.17e7, 92.0, 1.5e7);
}

double cantilever_fastest_mode_hz(CantileverForm form) {
  double wmax = 0.0;
  for (auto axis : {CantileverAxis::Y, CantileverAxis::Z}) {
    const StateSpace s = cantilever_model(axis, form);
    const Eigen::VectorXcd ev = s.A.eigenvalues();
    for (Eigen::Index i = 0; i < ev.size(); ++i) wmax = std::max(wmax, std::abs(ev(i)));
  }
  return wmax / (2.0 * std::numbers::pi);
}

void validate(const CantileverParams& p) {
  core::require_positive("rate_hz", p.rate_hz);
  const double f = cantilever_fastest_mode_hz(p.form);
  const double min_rate = kCantileverMinSamplesPerMode * f;
  if (p.rate_hz < min_rate) {
    throw core::ParamError("rate_hz", "value " + core::fmt_value(p.rate_hz) + " Hz is too low for the " +
                                          core::fmt_value(f) + " Hz mode of eq. 10: at least " +
                                          core::fmt_value(min_rate) + " Hz (" +
                                          core::fmt_value(kCantileverMinSamplesPerMode) +
                                          " samples per period)");
  }
  core::require_range("u_max_V", p.u_max_V, 1e-3, 200.0);
  core::require_range("disturbance.coupling_yz", p.disturbance.coupling_yz, -1.0, 1.0);
  core::require_range("disturbance.coupling_zy", p.disturbance.coupling_zy, -1.0, 1.0);
  core::require_range("disturbance.creep_fraction", p.disturbance.creep_fraction, -1.0, 1.0);
  core::require_positive("disturbance.creep_time_constant_s", p.disturbance.creep_time_constant_s);
  validate(p.hall.coefficients, "hall.coefficients.");
  core::require_nonnegative("hall.noise_mT", p.hall.noise_mT);
  validate(p.estimator, "estimator.");
  core::require_positive("workspace.y_half_um", p.workspace.y_half_um);
  core::require_positive("workspace.z_half_um", p.workspace.z_half_um);
}

namespace {
const CantileverParams& validated(const CantileverParams& p) {
  validate(p);
  return p;
}
}  // namespace

CantileverPlant::CantileverPlant(const CantileverParams& p)
    : p_(validated(p)),
      gy_(cantilever_model(CantileverAxis::Y, p.form), 1.0 / p.rate_hz),
      gz_(cantilever_model(CantileverAxis::Z, p.form), 1.0 / p.rate_hz),
      hall_(p.hall) {
  sense(0.0);
}

core::Vec3 CantileverPlant::true_position() const { return {delta_um_(0) * 1e-6, delta_um_(1) * 1e-6, 0.0}; }

void CantileverPlant::step(const core::Command& u, const core::Vec3& external, double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  if (std::abs(dt_s - gy_.dt_s()) > 1e-12 * dt_s) {
    // Same realisation, new period: keep the continuous state.
    const Eigen::VectorXd xy = gy_.state(), xz = gz_.state();
    gy_ = LtiSystem(cantilever_model(CantileverAxis::Y, p_.form), dt_s);
    gz_ = LtiSystem(cantilever_model(CantileverAxis::Z, p_.form), dt_s);
    gy_.set_state(xy);
    gz_.set_state(xz);
  }
  for (int i = 0; i < 2; ++i) {
    const double v = std::isfinite(u.effort(i)) ? u.effort(i) : 0.0;
    u_V_(i) = std::clamp(v, -p_.u_max_V, p_.u_max_V);
  }
  const double ey = std::isfinite(external(0)) ? external(0) : 0.0;
  const double ez = std::isfinite(external(1)) ? external(1) : 0.0;
  const double ly = gy_.step(u_V_(0) + ey);
  const double lz = gz_.step(u_V_(1) + ez);
  // Creep: exact first-order update over the step with the new linear displacement held.
  const auto& d = p_.disturbance;
  const double a = std::exp(-dt_s / d.creep_time_constant_s);
  creep_um_(0) = a * creep_um_(0) + (1.0 - a) * d.creep_fraction * ly;
  creep_um_(1) = a * creep_um_(1) + (1.0 - a) * d.creep_fraction * lz;
  b_um_(0) = d.coupling_yz * lz + creep_um_(0);
  b_um_(1) = d.coupling_zy * ly + creep_um_(1);
  delta_um_ = Eigen::Vector2d(ly, lz) + b_um_;
  t_ += dt_s;
  sense(t_);
}

void CantileverPlant::sense(double t_s) {
  field_mT_ = hall_.read(delta_um_(0), delta_um_(1));
  const HallEstimate e = hall_invert(p_.estimator, field_mT_, p_.workspace);
  est_valid_ = e.valid;
  if (e.valid) est_um_ = Eigen::Vector2d(e.y_um, e.z_um);  // else hold the last valid estimate
  meas_.t_s = t_s;
  meas_.position = core::Vec3(est_um_(0) * 1e-6, est_um_(1) * 1e-6, 0.0);
  meas_.velocity.setZero();
  meas_.effort = core::Vec3(u_V_(0), u_V_(1), 0.0);
}

}  // namespace teleop::plant
