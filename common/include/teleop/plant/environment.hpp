#pragma once
// Slave-side environments (docs/architecture.md "Plants and environments"): free space, a spring–damper
// wall and a stiff (Hunt–Crossley) contact. They act in the coordinates of the device they touch
// — metres/N on a Cartesian device, rad/N·m on the joint-space SCARA (wrap a Cartesian one in
// plant::ScaraCartesianEnvironment to put a wall in x–y). effort() returns the effort ON the
// device. Walls are unilateral: they push the device out, never pull it in.
// The caller holds the effort over its step (hw::SimDevice: one device period), so a stiffness k
// on an inertia m needs sqrt(k/m)·dt well below 1 to stay stable.
#include "teleop/plant/plant.hpp"

#include <array>

namespace teleop::plant {

/// Zero effort everywhere.
class FreeSpace : public Environment {
 public:
  core::Vec3 effort(double, const core::Vec3&, const core::Vec3&) override { return core::Vec3::Zero(); }
};

/// Which side of `position` the obstacle fills: Above = x > position is inside the wall.
enum class WallSide { Above, Below };

struct WallAxis {
  bool enabled = false;
  double position = 0.0;       ///< surface coordinate on this axis (m or rad)
  WallSide side = WallSide::Above;
};

/// Penetration depth δ >= 0 (0 outside) and its rate for one axis.
double wall_penetration(const WallAxis& a, double x);
double wall_penetration_rate(const WallAxis& a, double xdot);

/// F = max(0, k δ + b δ̇) along each enabled axis, pushing out of the wall. (The max() keeps a
/// fast retreat from pulling the device back: "only pushes".)
struct SpringDamperWallParams {
  std::array<WallAxis, 3> axes{};
  double stiffness = 1000.0;  ///< effort per position unit (N/m, or N·m/rad on the SCARA)
  double damping = 1.0;       ///< effort per velocity unit (N·s/m, or N·m·s/rad)
};

class SpringDamperWall : public Environment {
 public:
  /// Keys: "stiffness", "damping", "axes[i].position", "axes" (none enabled).
  explicit SpringDamperWall(const SpringDamperWallParams& p);
  core::Vec3 effort(double t_s, const core::Vec3& position, const core::Vec3& velocity) override;
  const SpringDamperWallParams& params() const { return p_; }

 private:
  SpringDamperWallParams p_;
};

/// Hunt–Crossley (1975) contact with a rigid object: F = k δⁿ (1 + α δ̇), clamped at 0. The force
/// is continuous at first touch (no damping jump) and n = 1.5 is Hertz's sphere–plane law.
struct StiffContactParams {
  std::array<WallAxis, 3> axes{};
  double stiffness = 1.0e5;   ///< k, effort per (position unit)^n
  double exponent = 1.5;      ///< n in [1, 3]
  double dissipation = 0.3;   ///< α, s per position unit (0.1–0.5 s/m is typical)
};

class StiffContact : public Environment {
 public:
  /// Keys: "stiffness", "exponent", "dissipation", "axes[i].position", "axes".
  explicit StiffContact(const StiffContactParams& p);
  core::Vec3 effort(double t_s, const core::Vec3& position, const core::Vec3& velocity) override;
  const StiffContactParams& params() const { return p_; }

 private:
  StiffContactParams p_;
};

}  // namespace teleop::plant
