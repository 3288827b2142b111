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

PidCoupling::PidCoupling(const PidCouplingParams& p) : p_(p), g_{p.gains.link1, p.gains.link2} {
  check_gains("link1", p.gains.link1);
  check_gains("link2", p.gains.link2);
  core::require_nonnegative("integral_limit_V", p.integral_limit_V);
  core::require_positive("output_limit_V", p.output_limit_V);
}

void PidCoupling::reset() { integral_ = {0.0, 0.0}; }

core::Command PidCoupling::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  core::Command cmd;
  const bool usable = remote.valid && std::isfinite(dt_s) && dt_s >= 0.0 &&
                      remote.position.head<2>().allFinite() && remote.velocity.head<2>().allFinite() &&
                      local.position.head<2>().allFinite() && local.velocity.head<2>().allFinite();
  if (!usable) return cmd;  // hold: no integration, zero coupling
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
    const double u = g.kp * e + g.ki * integral_[j] + g.kd * ed;
    cmd.effort(i) = std::clamp(u, -p_.output_limit_V, p_.output_limit_V);
  }
  return cmd;
}

}  // namespace teleop::control
