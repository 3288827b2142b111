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
  core::require_nonnegative("bias_pole_rad_s", p_.bias_pole_rad_s);
  const double dm = p_.damping_Ns_per_m / p_.mass_kg;
  L_ = p_.pole_rad_s + p_.bias_pole_rad_s - dm;
  L2_ = p_.pole_rad_s * p_.bias_pole_rad_s;
  if (!(L_ > 0.0)) {
    throw core::ParamError("pole_rad_s", "value " + core::fmt_value(p_.pole_rad_s) +
                                             " must exceed D/M = " + core::fmt_value(dm) +
                                             " so that the observer gain L = pole − D/M is positive");
  }
}

void VelocityObserver::reset(const core::Vec3& y, const core::Vec3& v0) {
  z_ = v0 - L_ * y;
  z2_ = -L2_ * y;  // no bias at the start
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
  const core::Vec3 dy = y_now - y_prev_;
  const int n = p_.substeps;
  const double h = dt_s / n;
  if (L2_ > 0.0) {
    // Bias state on: the two-state form in the header, same interpolation and RK4.
    const double L2 = L2_;
    const double a11 = -(dm + L), ay1 = -km - dm * L + L2 - L * L, ay2 = -L2 * L;
    auto f1 = [&](const core::Vec3& z1, const core::Vec3& z2, const core::Vec3& y) -> core::Vec3 {
      return a11 * z1 + z2 + ay1 * y + u_prev_mps2;
    };
    auto f2 = [&](const core::Vec3& z1, const core::Vec3& y) -> core::Vec3 { return -L2 * z1 + ay2 * y; };
    for (int k = 0; k < n; ++k) {
      const core::Vec3 y0 = y_prev_ + (static_cast<double>(k) / n) * dy;
      const core::Vec3 yh = y_prev_ + ((k + 0.5) / n) * dy;
      const core::Vec3 y1 = y_prev_ + (static_cast<double>(k + 1) / n) * dy;
      const core::Vec3 a1 = f1(z_, z2_, y0), b1 = f2(z_, y0);
      const core::Vec3 a2 = f1(z_ + 0.5 * h * a1, z2_ + 0.5 * h * b1, yh), b2 = f2(z_ + 0.5 * h * a1, yh);
      const core::Vec3 a3 = f1(z_ + 0.5 * h * a2, z2_ + 0.5 * h * b2, yh), b3 = f2(z_ + 0.5 * h * a2, yh);
      const core::Vec3 a4 = f1(z_ + h * a3, z2_ + h * b3, y1), b4 = f2(z_ + h * a3, y1);
      z_ += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
      z2_ += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    }
    y_prev_ = y_now;
    v_hat_ = z_ + L * y_now;
    return v_hat_;
  }
  // ż = −(D/M + L) z − (K/M + (D/M) L + L²) y + U, expanded from eq. 11.
  const double az = -(dm + L);
  const double ay = -(km + dm * L + L * L);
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
