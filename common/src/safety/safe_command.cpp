#include "teleop/safety/safe_command.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::safety {

namespace {
void require3(const char* key, const core::Vec3& v, bool strictly_positive) {
  for (int i = 0; i < 3; ++i) {
    const bool ok = std::isfinite(v[i]) && (strictly_positive ? v[i] > 0.0 : v[i] >= 0.0);
    if (!ok) {
      throw core::ParamError(key, "axis " + std::to_string(i) + ": value " + core::fmt_value(v[i]) +
                                      (strictly_positive ? " must be a finite number > 0"
                                                         : " must be a finite number >= 0"));
    }
  }
}
}  // namespace

SafeHold::SafeHold(const SafeHoldParams& p) : p_(p) {
  require3("kp", p_.kp, false);
  require3("kd", p_.kd, false);
  require3("effort_limit", p_.effort_limit, true);
}

void SafeHold::enter(const core::Measurement& m) noexcept {
  if (!m.position.allFinite()) {
    holding_ = false;
    return;
  }
  hold_ = m.position;
  holding_ = true;
}

core::Command SafeHold::track(const core::Measurement& m, const core::Vec3& ref) const noexcept {
  core::Command c;
  if (p_.position_mode) {
    c.position_mode = true;
    // A non-finite reference cannot be tracked: ask for the measured position (stay put).
    c.position_ref = ref.allFinite() ? ref : m.position;
    return c;
  }
  for (int i = 0; i < 3; ++i) {
    const double p = p_.kp[i] * (ref[i] - m.position[i]);
    const double d = -p_.kd[i] * m.velocity[i];
    const double u = (std::isfinite(p) ? p : 0.0) + (std::isfinite(d) ? d : 0.0);
    c.effort[i] = std::clamp(u, -p_.effort_limit[i], p_.effort_limit[i]);
  }
  return c;
}

core::Command SafeHold::step(const core::Measurement& m) noexcept {
  if (!holding_) enter(m);
  if (!holding_) {
    // No finite position yet: damping only (track() drops the non-finite P term).
    return track(m, m.position);
  }
  return track(m, hold_);
}

core::Command zero_force() noexcept { return core::Command{}; }

}  // namespace teleop::safety
