#include "teleop/control/velocity_observer.hpp"

#include <string>

#include "teleop/core/error.hpp"

namespace teleop::control {

VelocityObserver::VelocityObserver(const VelocityObserverParams& p) : p_(p) {
  core::require_positive("mass_kg", p_.mass_kg);
  core::require_nonnegative("damping_Ns_per_m", p_.damping_Ns_per_m);
  core::require_nonnegative("stiffness_N_per_m", p_.stiffness_N_per_m);
  core::require_positive("pole_rad_s", p_.pole_rad_s);
  core::require_range("substeps", p_.substeps, 1, 1000);
  const double dm = p_.damping_Ns_per_m / p_.mass_kg;
  L_ = p_.pole_rad_s - dm;
  if (!(L_ > 0.0)) {
    throw core::ParamError("pole_rad_s", "value " + core::fmt_value(p_.pole_rad_s) +
                                             " must exceed D/M = " + core::fmt_value(dm) +
                                             " so that the observer gain L = pole − D/M is positive");
  }
}

void VelocityObserver::reset(const core::Vec3& y, const core::Vec3& v0) {
  z_ = v0 - L_ * y;
  y_prev_ = y;
  v_hat_ = v0;
  init_ = true;
}

const core::Vec3& VelocityObserver::update(const core::Vec3& y_now, const core::Vec3& u_prev_mps2, double dt_s) {
  if (!init_ || !(dt_s > 0.0)) {
    if (!init_) reset(y_now);
    return v_hat_;
  }
  const double km = p_.stiffness_N_per_m / p_.mass_kg;
  const double dm = p_.damping_Ns_per_m / p_.mass_kg;
  const double L = L_;
  // ż = −(D/M + L) z − (K/M + (D/M) L + L²) y + U, expanded from eq. 11.
  const double az = -(dm + L);
  const double ay = -(km + dm * L + L * L);
  const int n = p_.substeps;
  const double h = dt_s / n;
  const core::Vec3 dy = y_now - y_prev_;
  for (int k = 0; k < n; ++k) {
    const double s0 = static_cast<double>(k) / n;
    const double sh = (k + 0.5) / n;
    const double s1 = static_cast<double>(k + 1) / n;
    const core::Vec3 y0 = y_prev_ + s0 * dy, yh = y_prev_ + sh * dy, y1 = y_prev_ + s1 * dy;
    const core::Vec3 k1 = az * z_ + ay * y0 + u_prev_mps2;
    const core::Vec3 k2 = az * (z_ + 0.5 * h * k1) + ay * yh + u_prev_mps2;
    const core::Vec3 k3 = az * (z_ + 0.5 * h * k2) + ay * yh + u_prev_mps2;
    const core::Vec3 k4 = az * (z_ + h * k3) + ay * y1 + u_prev_mps2;
    z_ += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  y_prev_ = y_now;
  v_hat_ = z_ + L * y_now;
  return v_hat_;
}

}  // namespace teleop::control
