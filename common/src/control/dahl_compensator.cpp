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

void DahlCompensator::reset() {
  for (auto& a : axes_) a.reset();
  f_hat_.setZero();
}

}  // namespace teleop::control
