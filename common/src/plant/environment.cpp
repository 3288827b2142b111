#include "teleop/plant/environment.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace teleop::plant {

namespace {
void validate_axes(const std::array<WallAxis, 3>& axes) {
  bool any = false;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    if (!axes[i].enabled) continue;
    any = true;
    core::require_range("axes[" + std::to_string(i) + "].position", axes[i].position, -1e6, 1e6);
  }
  if (!any) throw core::ParamError("axes", "no axis enabled: use FreeSpace for no contact");
}
double push_sign(const WallAxis& a) { return a.side == WallSide::Above ? -1.0 : 1.0; }

// Per enabled axis in contact: the push (>= 0) that `law(penetration, penetration rate)` gives,
// away from the wall. The one loop of every wall model below.
template <class Law>
core::Vec3 wall_effort(const std::array<WallAxis, 3>& axes, const core::Vec3& x, const core::Vec3& v, Law law) {
  core::Vec3 f = core::Vec3::Zero();
  for (int i = 0; i < 3; ++i) {
    const auto& a = axes[static_cast<std::size_t>(i)];
    if (!a.enabled) continue;
    const double d = wall_penetration(a, x(i));
    if (d <= 0.0) continue;
    f(i) = push_sign(a) * std::max(0.0, law(d, wall_penetration_rate(a, v(i))));
  }
  return f;
}
}  // namespace

double wall_penetration(const WallAxis& a, double x) {
  const double d = a.side == WallSide::Above ? x - a.position : a.position - x;
  return d > 0.0 ? d : 0.0;
}

double wall_penetration_rate(const WallAxis& a, double xdot) { return a.side == WallSide::Above ? xdot : -xdot; }

SpringDamperWall::SpringDamperWall(const SpringDamperWallParams& p) : p_(p) {
  core::require_nonnegative("stiffness", p.stiffness);
  core::require_nonnegative("damping", p.damping);
  validate_axes(p.axes);
}

core::Vec3 SpringDamperWall::effort(double, const core::Vec3& x, const core::Vec3& v) {
  return wall_effort(p_.axes, x, v, [&](double d, double rate) { return p_.stiffness * d + p_.damping * rate; });
}

StiffContact::StiffContact(const StiffContactParams& p) : p_(p) {
  core::require_nonnegative("stiffness", p.stiffness);
  core::require_range("exponent", p.exponent, 1.0, 3.0);
  core::require_nonnegative("dissipation", p.dissipation);
  validate_axes(p.axes);
}

core::Vec3 StiffContact::effort(double, const core::Vec3& x, const core::Vec3& v) {
  return wall_effort(p_.axes, x, v, [&](double d, double rate) {
    const double elastic = p_.stiffness * std::pow(d, p_.exponent);
    return elastic * (1.0 + p_.dissipation * rate);
  });
}

}  // namespace teleop::plant
