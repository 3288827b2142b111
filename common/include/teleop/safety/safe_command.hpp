#pragma once
// The commands a node sends when it must not follow the remote side (docs/architecture.md "Safety": the slave
// holds position with damping and zero force; the master renders zero force).
//
// Slave, SafeHold: a PD on the position x_h captured when the safe state was entered,
//     u_i = clamp( kp_i (x_h,i − x_i) − kd_i v_i , −u_max,i, +u_max,i )
// with no force feed-forward ("zero force": nothing of the remote's force is rendered). kp = 0
// gives pure damping. Gains are in the device's effort unit per position unit (V/rad, N/m, ...).
// track() is the same law towards a moving reference (the Aligner's), for effort-mode devices
// that have no position loop of their own. With position_mode the command is the reference itself
// (position_ref = x_h, position_mode = true, effort 0): the device's own loop holds it.
// A non-finite term contributes nothing (a broken velocity reading still lets the P term act).
//
// Master, zero_force(): effort 0 on every axis, effort mode.
// No allocation, no exceptions after construction.
#include "teleop/core/types.hpp"

namespace teleop::safety {

struct SafeHoldParams {
  core::Vec3 kp = core::Vec3::Zero();                  ///< >= 0, effort unit / position unit
  core::Vec3 kd = core::Vec3::Zero();                  ///< >= 0, effort unit / velocity unit
  core::Vec3 effort_limit = core::Vec3::Constant(1.0); ///< > 0, |u| bound of the hold command
  bool position_mode = false;                          ///< the device takes position references
};

class SafeHold {
 public:
  /// Keys: "kp", "kd", "effort_limit".
  explicit SafeHold(const SafeHoldParams& p = {});

  /// Capture the hold position (call on entering safe/fault/idle). Ignored if m.position is not
  /// finite; step() then captures the first finite position it sees.
  void enter(const core::Measurement& m) noexcept;
  /// Forget the hold position (the next step() captures a new one).
  void release() noexcept { holding_ = false; }
  /// Hold at the captured position (captures it first if not holding yet).
  core::Command step(const core::Measurement& m) noexcept;
  /// The same PD towards `ref` (aligning an effort-mode slave). Does not change the hold position.
  core::Command track(const core::Measurement& m, const core::Vec3& ref) const noexcept;

  bool holding() const noexcept { return holding_; }
  const core::Vec3& hold_position() const noexcept { return hold_; }
  const SafeHoldParams& params() const noexcept { return p_; }

 private:
  SafeHoldParams p_;
  core::Vec3 hold_ = core::Vec3::Zero();
  bool holding_ = false;
};

/// Master safe command: no force on the operator's hand.
core::Command zero_force() noexcept;

}  // namespace teleop::safety
