#pragma once
// The operator on the master side (docs/architecture.md "Plants": "a mass–spring–damper hand following a
// reference (step, sine, circle, or a recorded trace)"; SCARA paper eq. 13's human torque τed).
//
// Reduced model (stated): the hand is an impedance around the operator's intended motion x_ref(t),
//     F_hand = K_h (x_ref − x) − B_h ẋ            (damping = Absolute, default), or
//     F_hand = K_h (x_ref − x) + B_h (ẋ_ref − ẋ)  (damping = Relative: a human tracking a moving
//                                                   target does not resist its own intended motion)
// applied to the device at its true state, optionally clamped to ±max_effort (a hand's strength).
// The hand MASS is dropped: in a firm grasp it moves rigidly with the device, so it would only add
// to the device's inertia (add it to the plant's inertia if it matters); keeping it as a separate
// body would need the device's acceleration, which Environment::effort does not see.
// Units are the device's: rad and N·m/rad on the joint-space SCARA, m and N/m on Cartesian devices.
//
// ReferenceTrajectory is separate so metrics and tests can ask what the operator intended.
#include "teleop/plant/plant.hpp"

#include <array>
#include <string>
#include <vector>

namespace teleop::plant {

enum class ReferenceKind { Step, Sine, Circle, Trace };

struct TracePoint {
  double t_s = 0.0;
  core::Vec3 position = core::Vec3::Zero();
};

struct ReferenceParams {
  ReferenceKind kind = ReferenceKind::Sine;
  core::Vec3 offset = core::Vec3::Zero();  ///< rest position; step/sine added to it; circle centre
  core::Vec3 amplitude = core::Vec3(0.5, 0.3, 0.0);  ///< step height or sine amplitude, per axis
  core::Vec3 phase_rad = core::Vec3::Zero();         ///< sine phase per axis
  double frequency_hz = 0.5;   ///< sine and circle
  double start_s = 0.0;        ///< step time; sine/circle start (held at their t = start value before)
  double radius = 0.05;        ///< circle radius (position unit)
  std::array<int, 2> plane = {0, 1};  ///< circle axes: a = c + r cos(ωt), b = c + r sin(ωt)
  std::string trace_path;      ///< Trace: CSV with columns t_s,x0,x1,x2 (header and # comments allowed)
  std::vector<TracePoint> trace;  ///< Trace given in memory (used when trace_path is empty)
};

struct ReferenceSample {
  core::Vec3 position = core::Vec3::Zero();
  core::Vec3 velocity = core::Vec3::Zero();
};

/// x_ref(t), ẋ_ref(t). Trace: linear interpolation, held at both ends (velocity = segment slope,
/// 0 outside). Constructor validates (ParamError "frequency_hz", "radius", "plane", "trace";
/// ConfigError naming file and line for CSV problems).
class ReferenceTrajectory {
 public:
  explicit ReferenceTrajectory(const ReferenceParams& p);
  ReferenceSample sample(double t_s) const;
  const ReferenceParams& params() const { return p_; }
  const std::vector<TracePoint>& trace() const { return trace_; }

  /// Reads a t_s,x0,x1,x2 CSV; times strictly increasing. Throws core::ConfigError
  /// "<file>:<line>: <what>" (or "<file>: cannot open").
  static std::vector<TracePoint> load_trace_csv(const std::string& path);

 private:
  ReferenceParams p_;
  std::vector<TracePoint> trace_;
};

enum class HandDamping { Absolute, Relative };

struct OperatorHandParams {
  ReferenceParams reference;
  core::Vec3 stiffness = core::Vec3::Constant(2.0);  ///< K_h per axis (N·m/rad: firm grasp on the SCARA)
  core::Vec3 damping = core::Vec3::Constant(0.05);   ///< B_h per axis
  HandDamping damping_mode = HandDamping::Absolute;
  double max_effort = 0.0;  ///< |F| clamp per axis; 0 = none
};

class OperatorHand : public Environment {
 public:
  /// Keys: "stiffness[i]", "damping[i]", "max_effort", "reference.<...>".
  explicit OperatorHand(const OperatorHandParams& p);
  core::Vec3 effort(double t_s, const core::Vec3& position, const core::Vec3& velocity) override;
  const ReferenceTrajectory& reference() const { return ref_; }
  const OperatorHandParams& params() const { return p_; }

 private:
  OperatorHandParams p_;
  ReferenceTrajectory ref_;
};

}  // namespace teleop::plant
