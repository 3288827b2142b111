#include "teleop/control/cascade_p.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace teleop::control {

CascadeP::CascadeP(const CascadePParams& p) : p_(p) {
  core::require_range("position_gain_A_per_rad", p.position_gain_A_per_rad, 0.0, 1e6);
  core::require_range("current_gain_V_per_A", p.current_gain_V_per_A, 0.0, 1e6);
  core::require_positive("output_limit_V", p.output_limit_V);
  core::require_nonnegative("current_limit_A", p.current_limit_A);
}

core::Command CascadeP::step(const core::Measurement& local, const core::RemoteView& remote, double) {
  if (p_.follow_remote && remote.valid && remote.position.head<2>().allFinite()) ref_ = remote.position;
  core::Command cmd;
  if (!local.position.head<2>().allFinite() || !local.effort.head<2>().allFinite()) return cmd;  // 0 V
  for (Eigen::Index j = 0; j < 2; ++j) {
    double iref = p_.position_gain_A_per_rad * (ref_(j) - local.position(j));
    if (p_.current_limit_A > 0.0) iref = std::clamp(iref, -p_.current_limit_A, p_.current_limit_A);
    iref_(j) = iref;
    const double v = p_.current_gain_V_per_A * (iref - local.effort(j));
    cmd.effort(j) = std::clamp(v, -p_.output_limit_V, p_.output_limit_V);
  }
  return cmd;
}

}  // namespace teleop::control
