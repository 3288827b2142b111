#pragma once
// Command limiter: the last stage before Device::write(), so that no command outside the actuator,
// velocity and workspace limits ever reaches a device (docs/architecture.md "Safety": ±10 V piezo, amplifier
// range, joint limits). Per axis i, with u = effort, x/v = measured position/velocity, r = position
// reference, applied in this order:
//
//   effort (always):
//     NonFinite  u_i not finite, or x_i / v_i not finite           -> u_i = 0
//     Workspace  x_i > ws_max_i and u_i > 0, or x_i < ws_min_i and u_i < 0 -> u_i = 0
//                (never push further outward past a bound; pulling back in passes)
//     Velocity   |v_i| > v_max_i and u_i·v_i > 0                   -> u_i = 0
//                (no effort that speeds the axis up further; braking efforts pass. The rule
//                assumes a positive effort accelerates the axis in +x, true of every device here)
//     Effort     u_i = clamp(u_i, effort_min_i, effort_max_i)
//   position reference (only when cmd.position_mode; devices ignore it otherwise):
//     NonFinite  r_i not finite                                    -> r_i = previous r_i
//     Rate       r_i = clamp(r_i, r_prev,i − ρ_i·dt, r_prev,i + ρ_i·dt)
//     Workspace  r_i = clamp(r_i, ws_min_i, ws_max_i)
//   r_prev is the last reference this limiter let out; in effort mode it follows the measured
//   position, so switching to position mode starts where the device is. Workspace wins over Rate
//   (a bound is a safety limit, the rate a smoothness one): they only conflict if r_prev lies
//   outside the box, i.e. the device was started outside it.
//
// Effort is in the device's own unit (V, A, N·m: see the device header). Every command that left
// with any value changed is counted once in clamped(); count(rule) counts the commands a given rule
// changed. Limits may be ±inf (= none). No allocation, no exceptions in apply().
#include <array>
#include <cstdint>
#include <limits>

#include "teleop/core/types.hpp"

namespace teleop::safety {

enum class LimitRule : std::uint8_t { NonFinite = 0, Workspace, Velocity, Effort, Rate, Count };
inline constexpr std::size_t kLimitRuleCount = static_cast<std::size_t>(LimitRule::Count);

constexpr const char* to_string(LimitRule r) noexcept {
  switch (r) {
    case LimitRule::NonFinite: return "non_finite";
    case LimitRule::Workspace: return "workspace";
    case LimitRule::Velocity: return "velocity";
    case LimitRule::Effort: return "effort";
    case LimitRule::Rate: return "rate";
    case LimitRule::Count: break;
  }
  return "?";
}

inline constexpr double kInf = std::numeric_limits<double>::infinity();

struct LimitsParams {
  core::Vec3 effort_min = core::Vec3::Constant(-kInf);     ///< <= effort_max, per axis
  core::Vec3 effort_max = core::Vec3::Constant(kInf);
  core::Vec3 velocity_max = core::Vec3::Constant(kInf);    ///< > 0, |v| limit per axis
  core::Vec3 workspace_min = core::Vec3::Constant(-kInf);  ///< <= workspace_max, per axis
  core::Vec3 workspace_max = core::Vec3::Constant(kInf);
  core::Vec3 ref_rate_max = core::Vec3::Constant(kInf);    ///< > 0, position units/s
};

class CommandLimiter {
 public:
  /// Keys: "effort_min", "effort_max", "velocity_max", "workspace_min", "workspace_max",
  /// "ref_rate_max" (NaN anywhere, lo > hi, or a non-positive velocity/rate limit).
  explicit CommandLimiter(const LimitsParams& p = {});

  /// The limited command for measurement `m`; dt_s is the cycle period (<= 0: the reference holds).
  core::Command apply(const core::Command& cmd, const core::Measurement& m, double dt_s) noexcept;

  /// Forget the previous reference (the next position-mode command starts from the measurement).
  void reset() noexcept { have_prev_ = false; }
  /// Start the rate limit from `ref`.
  void reset(const core::Vec3& ref) noexcept;

  /// Commands that left with at least one value changed.
  std::uint64_t clamped() const noexcept { return clamped_; }
  std::uint64_t count(LimitRule r) const noexcept { return counts_[static_cast<std::size_t>(r)]; }
  const std::array<std::uint64_t, kLimitRuleCount>& counts() const noexcept { return counts_; }
  std::uint64_t applied() const noexcept { return applied_; }
  const LimitsParams& params() const noexcept { return p_; }

 private:
  using Hits = std::array<bool, kLimitRuleCount>;  ///< the rules that changed this command
  /// Effort: non-finite, workspace (outward only), velocity, range — in that order.
  void limit_effort(core::Command& out, const core::Measurement& m, Hits& hit) const noexcept;
  /// Position reference (position mode): non-finite, rate from the last one, workspace.
  void limit_reference(const core::Command& cmd, core::Command& out, const core::Measurement& m, double dt_s,
                       Hits& hit) noexcept;

  LimitsParams p_;
  core::Vec3 prev_ref_ = core::Vec3::Zero();
  bool have_prev_ = false;
  std::uint64_t clamped_ = 0;
  std::uint64_t applied_ = 0;
  std::array<std::uint64_t, kLimitRuleCount> counts_{};
};

}  // namespace teleop::safety
