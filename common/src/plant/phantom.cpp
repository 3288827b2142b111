#include "teleop/plant/phantom.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

PhantomParams PhantomParams::omni() { return PhantomParams{}; }

PhantomParams PhantomParams::desktop() {
  PhantomParams p;
  p.mass_kg = 0.075;
  p.force_limit_N = 7.9;
  p.workspace_min_m = core::Vec3(-0.080, -0.065, -0.065);
  p.workspace_max_m = core::Vec3(0.080, 0.065, 0.065);
  p.encoder_resolution_m = 0.0254 / 1100.0;
  return p;
}

void validate(const PhantomParams& p) {
  core::require_positive("mass_kg", p.mass_kg);
  core::require_nonnegative("damping_Ns_per_m", p.damping_Ns_per_m);
  core::require_positive("force_limit_N", p.force_limit_N);
  for (int i = 0; i < 3; ++i) {
    if (!(p.workspace_max_m(i) > p.workspace_min_m(i))) {
      throw core::ParamError("workspace_max_m", "axis " + std::to_string(i) + ": max " +
                                                    core::fmt_value(p.workspace_max_m(i)) + " must exceed min " +
                                                    core::fmt_value(p.workspace_min_m(i)));
    }
  }
  core::require_nonnegative("encoder_resolution_m", p.encoder_resolution_m);
  core::require_positive("velocity_cutoff_hz", p.velocity_cutoff_hz);
}

PhantomPlant::PhantomPlant(const PhantomParams& p, const core::Vec3& x0) : p_((validate(p), p)) {
  x_ = x0.cwiseMax(p_.workspace_min_m).cwiseMin(p_.workspace_max_m);
  sense(0.0);
}

void PhantomPlant::step(const core::Command& u, const core::Vec3& external, double dt_s) {
  if (!(dt_s > 0.0)) return;
  core::Vec3 f = u.effort;
  if (!f.allFinite()) f.setZero();  // a non-finite command renders nothing rather than NaN the state
  const double n = f.norm();
  if (n > p_.force_limit_N) f *= p_.force_limit_N / n;
  u_applied_ = f;
  const double m = p_.mass_kg, b = p_.damping_Ns_per_m;
  for (int i = 0; i < 3; ++i) {
    const double F = f(i) + (std::isfinite(external(i)) ? external(i) : 0.0);
    double x = x_(i), v = v_(i);
    if (b > 0.0) {
      // Exact ZOH of m v̇ = F − b v: v → F/b with time constant m/b.
      const double a = b / m;
      const double e = std::exp(-a * dt_s);
      const double vinf = F / b;
      x += vinf * dt_s + (v - vinf) * (1.0 - e) / a;
      v = vinf + (v - vinf) * e;
    } else {
      x += v * dt_s + 0.5 * F / m * dt_s * dt_s;
      v += F / m * dt_s;
    }
    if (x > p_.workspace_max_m(i)) {
      x = p_.workspace_max_m(i);
      v = std::min(v, 0.0);
    } else if (x < p_.workspace_min_m(i)) {
      x = p_.workspace_min_m(i);
      v = std::max(v, 0.0);
    }
    x_(i) = x;
    v_(i) = v;
  }
  t_ += dt_s;
  sense(dt_s);
}

void PhantomPlant::sense(double dt_s) {
  core::Vec3 q = x_;
  if (p_.encoder_resolution_m > 0.0) {
    for (int i = 0; i < 3; ++i) q(i) = std::round(x_(i) / p_.encoder_resolution_m) * p_.encoder_resolution_m;
  }
  if (dt_s > 0.0) {
    const double a = 1.0 - std::exp(-2.0 * std::numbers::pi * p_.velocity_cutoff_hz * dt_s);
    meas_.velocity += a * ((q - last_q_) / dt_s - meas_.velocity);
  } else {
    meas_.velocity = v_;
  }
  last_q_ = q;
  meas_.t_s = t_;
  meas_.position = q;
  meas_.force.setZero();
  meas_.effort = u_applied_;
}

}  // namespace teleop::plant
