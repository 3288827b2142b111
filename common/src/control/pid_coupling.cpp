#include "teleop/control/pid_coupling.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace teleop::control {

namespace {
void check_gains(const std::string& link, const PidGains& g) {
  core::require_range("gains." + link + ".kp", g.kp, 0.0, 1e6);
  core::require_range("gains." + link + ".ki", g.ki, 0.0, 1e6);
  core::require_range("gains." + link + ".kd", g.kd, 0.0, 1e6);
}
}  // namespace

PidFeedforward scara_feedforward(const plant::ScaraParams& p) {
  PidFeedforward f;
  f.enabled = true;
  const double Ra = p.motor.resistance_ohm, Kt = p.motor.torque_constant_Nm_per_A;
  const double J[2] = {p.p1_kg_m2 + 2.0 * p.p3_kg_m2 + p.rotor_inertia_kg_m2, p.p2_kg_m2 + p.rotor_inertia_kg_m2};
  for (std::size_t j = 0; j < 2; ++j) {
    f.inertia_V_s2_per_rad[j] = J[j] * Ra / Kt;
    f.damping_V_s_per_rad[j] = p.motor.back_emf_V_s_per_rad + p.motor.viscous_friction_Nm_s_per_rad * Ra / Kt;
  }
  return f;
}

PidCoupling::PidCoupling(const PidCouplingParams& p) : p_(p), g_{p.gains.link1, p.gains.link2} {
  check_gains("link1", p.gains.link1);
  check_gains("link2", p.gains.link2);
  core::require_nonnegative("integral_limit_V", p.integral_limit_V);
  core::require_positive("output_limit_V", p.output_limit_V);
  for (std::size_t j = 0; j < 2; ++j) {
    core::require_range("feedforward.inertia_V_s2_per_rad", p.feedforward.inertia_V_s2_per_rad[j], 0.0, 1e6);
    core::require_range("feedforward.damping_V_s_per_rad", p.feedforward.damping_V_s_per_rad[j], 0.0, 1e6);
  }
  core::require_positive("feedforward.accel_filter_hz", p.feedforward.accel_filter_hz);
}

void PidCoupling::reset() {
  integral_ = {0.0, 0.0};
  accel_ = {0.0, 0.0};
  have_v_ = false;
}

core::Command PidCoupling::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  core::Command cmd;
  const bool usable = remote.valid && std::isfinite(dt_s) && dt_s >= 0.0 &&
                      remote.position.head<2>().allFinite() && remote.velocity.head<2>().allFinite() &&
                      local.position.head<2>().allFinite() && local.velocity.head<2>().allFinite();
  if (!usable) {
    have_v_ = false;  // no acceleration across a gap
    return cmd;       // hold: no integration, zero coupling
  }
  const double sgn = p_.sign == CouplingSign::Stabilizing ? 1.0 : -1.0;
  for (std::size_t j = 0; j < 2; ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    const PidGains& g = g_[j];
    const double e = sgn * (remote.position(i) - local.position(i));
    const double ed = sgn * (remote.velocity(i) - local.velocity(i));
    integral_[j] += e * dt_s;
    if (g.ki > 0.0) {
      const double lim = p_.integral_limit_V / g.ki;
      integral_[j] = std::clamp(integral_[j], -lim, lim);
    }
    double u = g.kp * e + g.ki * integral_[j] + g.kd * ed;
    if (p_.feedforward.enabled) {
      const double vr = remote.velocity(i);
      if (have_v_ && dt_s > 0.0) {
        const double a = 1.0 - std::exp(-2.0 * 3.14159265358979323846 * p_.feedforward.accel_filter_hz * dt_s);
        accel_[j] += a * ((vr - v_prev_[j]) / dt_s - accel_[j]);
      }
      v_prev_[j] = vr;
      u += p_.feedforward.inertia_V_s2_per_rad[j] * accel_[j] + p_.feedforward.damping_V_s_per_rad[j] * vr;
    }
    cmd.effort(i) = std::clamp(u, -p_.output_limit_V, p_.output_limit_V);
  }
  have_v_ = p_.feedforward.enabled;
  return cmd;
}

}  // namespace teleop::control
