#include "teleop/safety/limits.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::safety {

namespace {
std::string axis(int i) { return "axis " + std::to_string(i) + ": "; }

void require_ordered(const char* lo_key, const core::Vec3& lo, const char* hi_key, const core::Vec3& hi) {
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(lo[i])) throw core::ParamError(lo_key, axis(i) + "value is NaN");
    if (std::isnan(hi[i])) throw core::ParamError(hi_key, axis(i) + "value is NaN");
    if (lo[i] > hi[i]) {
      throw core::ParamError(lo_key, axis(i) + "value " + core::fmt_value(lo[i]) + " is above " + hi_key + " " +
                                         core::fmt_value(hi[i]) + " (inverted limits)");
    }
  }
}

void require_positive_or_inf(const char* key, const core::Vec3& v) {
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(v[i]) || !(v[i] > 0.0)) {
      throw core::ParamError(key, axis(i) + "value " + core::fmt_value(v[i]) + " must be > 0 (inf = no limit)");
    }
  }
}
}  // namespace

CommandLimiter::CommandLimiter(const LimitsParams& p) : p_(p) {
  require_ordered("effort_min", p_.effort_min, "effort_max", p_.effort_max);
  require_ordered("workspace_min", p_.workspace_min, "workspace_max", p_.workspace_max);
  require_positive_or_inf("velocity_max", p_.velocity_max);
  require_positive_or_inf("ref_rate_max", p_.ref_rate_max);
}

void CommandLimiter::reset(const core::Vec3& ref) noexcept {
  if (!ref.allFinite()) {
    have_prev_ = false;
    return;
  }
  prev_ref_ = ref;
  have_prev_ = true;
}

namespace {
// v := nv, recording rule r when that changes v (or v was NaN).
void set_hit(std::array<bool, kLimitRuleCount>& hit, double& v, double nv, LimitRule r) noexcept {
  if (nv != v || std::isnan(v)) {
    v = nv;
    hit[static_cast<std::size_t>(r)] = true;
  }
}
}  // namespace

void CommandLimiter::limit_effort(core::Command& out, const core::Measurement& m, Hits& hit) const noexcept {
  for (int i = 0; i < 3; ++i) {
    double& u = out.effort[i];
    const double x = m.position[i];
    const double v = m.velocity[i];
    // Without a trustworthy measurement the outward/speed rules cannot be evaluated: no effort.
    if (!std::isfinite(u) || !std::isfinite(x) || !std::isfinite(v)) set_hit(hit, u, 0.0, LimitRule::NonFinite);
    if ((x > p_.workspace_max[i] && u > 0.0) || (x < p_.workspace_min[i] && u < 0.0)) {
      set_hit(hit, u, 0.0, LimitRule::Workspace);
    }
    if (std::abs(v) > p_.velocity_max[i] && u * v > 0.0) set_hit(hit, u, 0.0, LimitRule::Velocity);
    set_hit(hit, u, std::clamp(u, p_.effort_min[i], p_.effort_max[i]), LimitRule::Effort);
  }
}

void CommandLimiter::limit_reference(const core::Command& cmd, core::Command& out, const core::Measurement& m, double dt_s,
                                     Hits& hit) noexcept {
  if (!cmd.position_mode) {
    // Effort mode: the reference is ignored by the device; remember where the device is so a
    // switch to position mode is rate-limited from there.
    if (m.position.allFinite()) {
      prev_ref_ = m.position;
      have_prev_ = true;
    }
    return;
  }
  if (!have_prev_) {
    if (m.position.allFinite()) {
      prev_ref_ = m.position;
    } else {
      // Nothing to rate-limit from: start at the (finite part of the) request, inside the box.
      for (int i = 0; i < 3; ++i) {
        const double r = std::isfinite(cmd.position_ref[i]) ? cmd.position_ref[i] : 0.0;
        prev_ref_[i] = std::clamp(r, p_.workspace_min[i], p_.workspace_max[i]);
      }
    }
    have_prev_ = true;
  }
  const double h = std::isfinite(dt_s) && dt_s > 0.0 ? dt_s : 0.0;
  for (int i = 0; i < 3; ++i) {
    double& r = out.position_ref[i];
    if (!std::isfinite(r)) set_hit(hit, r, prev_ref_[i], LimitRule::NonFinite);
    const double step = p_.ref_rate_max[i] * h;  // inf*0 is NaN: guarded below
    if (!std::isnan(step)) set_hit(hit, r, std::clamp(r, prev_ref_[i] - step, prev_ref_[i] + step), LimitRule::Rate);
    else set_hit(hit, r, prev_ref_[i], LimitRule::Rate);
    set_hit(hit, r, std::clamp(r, p_.workspace_min[i], p_.workspace_max[i]), LimitRule::Workspace);
    prev_ref_[i] = r;
  }
}

core::Command CommandLimiter::apply(const core::Command& cmd, const core::Measurement& m, double dt_s) noexcept {
  ++applied_;
  core::Command out = cmd;
  Hits hit{};
  limit_effort(out, m, hit);
  limit_reference(cmd, out, m, dt_s, hit);
  bool any = false;
  for (std::size_t k = 0; k < kLimitRuleCount; ++k) {
    if (hit[k]) {
      ++counts_[k];
      any = true;
    }
  }
  if (any) ++clamped_;
  return out;
}

}  // namespace teleop::safety
