#include "teleop/control/dahl_compensator.hpp"

#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::control {

namespace {
const DahlCompensatorParams& checked(const DahlCompensatorParams& p) {
  plant::validate(p.hysteresis, "hysteresis.");
  core::require_positive("stiffness_N_per_m", p.stiffness_N_per_m);
  core::require_nonnegative("deadband_mps", p.deadband_mps);
  return p;
}
}  // namespace

DahlCompensator::DahlCompensator(const DahlCompensatorParams& p)
    : p_(checked(p)),
      axes_{plant::DahlHysteresis(p.hysteresis), plant::DahlHysteresis(p.hysteresis),
            plant::DahlHysteresis(p.hysteresis)} {}

const core::Vec3& DahlCompensator::step(const core::Vec3& v_hat_mps, double dt_s) {
  if (!p_.enabled) {
    f_hat_.setZero();
    return f_hat_;
  }
  for (int i = 0; i < 3; ++i) {
    const double v = v_hat_mps(i);
    if (std::isfinite(v) && std::abs(v) >= p_.deadband_mps) axes_[i].step(v, dt_s);
    f_hat_(i) = p_.stiffness_N_per_m * axes_[i].output_m();
  }
  return f_hat_;
}

double DahlCompensator::inverse_input_m(int axis, double u_prev_m, double target_m) const {
  if (!p_.enabled) return target_m;
  const plant::DahlHysteresis& d = axes_[axis];
  const Eigen::Vector2d w = d.state();
  auto resid = [&](double u) { return u + d.output_m(d.advance(w, u - u_prev_m, 1.0)) - target_m; };
  // Start from the lagged inverse (x_h held at its present value) and refine by fixed-point steps
  // u <- target − x_h(u). Local on purpose: the second-order model can make u + x_h(u) non-monotone
  // just after a reversal, and a global root search then jumps between branches (measured: it
  // destabilises open-loop steering). Keep the best iterate.
  double u = target_m - d.output_m(w);
  double best = u, best_r = std::abs(resid(u));
  for (int it = 0; it < 4 && best_r > 1e-12; ++it) {
    u = target_m - d.output_m(d.advance(w, u - u_prev_m, 1.0));
    const double r = std::abs(resid(u));
    if (r < best_r) {
      best = u;
      best_r = r;
    } else {
      break;  // not contracting here: stay with the best so far
    }
  }
  return best;
}

void DahlCompensator::reset() {
  for (auto& a : axes_) a.reset();
  f_hat_.setZero();
}

}  // namespace teleop::control
