#pragma once
// A micro-object surface for the MMS slave (Cahyadi & Yamamoto 2008, fig. 13–14): a plane normal to
// one axis at `surface_m`. Penetration δ = direction·(x_axis − surface_m); direction = +1 means the
// object lies at x > surface_m. Unilateral Kelvin–Voigt contact (it only pushes, never pulls):
//     F_push = max(0, k δ + b δ̇)  for δ > 0,  else 0;
//     effort on the plant along the axis = −direction · F_push   (Plant::step's `external`).
// The force the probe exerts on the object, what the MMS force sensors measure, is Fe = −effort.
// Defaults: k = 100 N/m, b = 0.02 N·s/m — 1e-4 N at 1 µm indentation, the force level of fig. 13–14.
// Through the passivity scheme (force gain K_e·a_f = 1e4, position scale a_x = 1.2e3) the operator
// then feels ≈ 1e4·k/a_x ≈ 0.8 N/mm at most, below the Omni's 1.0–2.3 N/mm rendering stiffness.
#include "teleop/plant/plant.hpp"

namespace teleop::plant {

/// YAML: environment: {kind: contact, axis, surface_m, direction, stiffness_N_per_m, damping_Ns_per_m}
struct ContactParams {
  int axis = 0;               ///< 0 = x, 1 = y, 2 = z
  double surface_m = 20e-6;   ///< surface position along the axis
  int direction = +1;         ///< +1: object at x > surface; −1: object at x < surface
  double stiffness_N_per_m = 100.0;
  double damping_Ns_per_m = 0.02;
};

class ContactSurface : public Environment {
 public:
  explicit ContactSurface(const ContactParams& p);
  core::Vec3 effort(double t_s, const core::Vec3& position, const core::Vec3& velocity) override;
  /// Penetration δ ≥ 0 (m) at a position.
  double penetration_m(const core::Vec3& position) const;
  const ContactParams& params() const { return p_; }

 private:
  ContactParams p_;
};

}  // namespace teleop::plant
