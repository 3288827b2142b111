#include "teleop/plant/contact.hpp"

#include <algorithm>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

ContactSurface::ContactSurface(const ContactParams& p) : p_(p) {
  if (p_.axis < 0 || p_.axis > 2) throw core::ParamError("axis", "must be 0, 1 or 2, got " + std::to_string(p_.axis));
  if (p_.direction != 1 && p_.direction != -1) {
    throw core::ParamError("direction", "must be +1 or -1, got " + std::to_string(p_.direction));
  }
  core::require_range("surface_m", p_.surface_m, -1.0, 1.0);
  core::require_nonnegative("stiffness_N_per_m", p_.stiffness_N_per_m);
  core::require_nonnegative("damping_Ns_per_m", p_.damping_Ns_per_m);
}

double ContactSurface::penetration_m(const core::Vec3& position) const {
  return std::max(0.0, p_.direction * (position(p_.axis) - p_.surface_m));
}

core::Vec3 ContactSurface::effort(double /*t_s*/, const core::Vec3& position, const core::Vec3& velocity) {
  core::Vec3 e = core::Vec3::Zero();
  const double delta = penetration_m(position);
  if (delta <= 0.0) return e;
  const double delta_dot = p_.direction * velocity(p_.axis);
  // Unilateral: the damper may reduce the push while withdrawing but never turn it into a pull.
  const double push = std::max(0.0, p_.stiffness_N_per_m * delta + p_.damping_Ns_per_m * delta_dot);
  e(p_.axis) = -p_.direction * push;
  return e;
}

}  // namespace teleop::plant
