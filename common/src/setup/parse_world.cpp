// master.operator, slave.environment and <role>.safety -> their typed sections. Every key is read
// and range-checked here; the objects' own checks run when the factory builds them.
#include <algorithm>
#include <array>
#include <cmath>

#include "teleop/setup/parse.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;
using core::Vec3;

// One value = every axis; a list fills the first axes, the rest `fill` (vec3) or 0 (vec3_pad).
Vec3 vec3(const std::vector<double>& v, double fill = 0.0) {
  Vec3 out = Vec3::Constant(fill);
  for (std::size_t i = 0; i < v.size() && i < 3; ++i) out[static_cast<int>(i)] = v[i];
  if (v.size() == 1) out = Vec3::Constant(v[0]);
  return out;
}
Vec3 vec3_pad(const std::vector<double>& v) {
  Vec3 out = Vec3::Zero();
  for (std::size_t i = 0; i < v.size() && i < 3; ++i) out[static_cast<int>(i)] = v[i];
  return out;
}
// As vec3_pad, but one value is every axis (the PHANToM operator's keys).
Vec3 pad(const std::vector<double>& v) {
  if (v.size() == 1) return Vec3::Constant(v[0]);
  return vec3_pad(v);
}

// The SCARA's hand (joint space, rad).
plant::OperatorHandParams parse_scara_operator(ConfigNode& n) {
  plant::OperatorHandParams p;
  plant::ReferenceParams& r = p.reference;
  const std::string kind = n.get_enum("kind", "sine", {"sine", "step", "circle", "trace", "hold"});
  const double big = 10.0;
  r.amplitude = vec3_pad(n.get_doubles("amplitude_rad", {0.5, 0.3}, -big, big));
  r.offset = vec3_pad(n.get_doubles("offset_rad", {0.0}, -big, big));
  r.phase_rad = vec3_pad(n.get_doubles("phase_rad", {0.0}, -100, 100));
  r.frequency_hz = n.get_double_gt("frequency_hz", 0.5, 0.0, 1000.0);
  r.start_s = n.get_double("start_s", 0.0, 0.0, 1e6);
  r.radius = n.get_double_gt("radius_rad", 0.3, 0.0, big);
  r.trace_path = n.get_string("trace", "");
  if (kind == "sine") r.kind = plant::ReferenceKind::Sine;
  if (kind == "step") r.kind = plant::ReferenceKind::Step;
  if (kind == "circle") r.kind = plant::ReferenceKind::Circle;
  if (kind == "trace") {
    r.kind = plant::ReferenceKind::Trace;
    if (r.trace_path.empty()) n.fail("trace", "kind trace needs a CSV file (t_s,x0,x1,x2)");
  }
  if (kind == "hold") {
    r.kind = plant::ReferenceKind::Sine;
    r.amplitude = Vec3::Zero();
  }
  p.stiffness = vec3(n.get_doubles("stiffness", {2.0}, 0.0, 1e9));
  p.damping = vec3(n.get_doubles("damping", {0.05}, 0.0, 1e9));
  p.max_effort = n.get_double("max_effort", 0.0, 0.0, 1e9);
  return p;
}

// The PHANToM's hand (Cartesian, m).
plant::OperatorHandParams parse_phantom_operator(ConfigNode& op) {
  plant::OperatorHandParams hp;
  const std::string kind = op.get_enum("kind", "sine", {"sine", "step", "circle", "trace", "hold"});
  hp.reference.amplitude = pad(op.get_doubles("amplitude_m", {0.072, 0.0}, -1.0, 1.0));
  hp.reference.offset = pad(op.get_doubles("offset_m", {0.0}, -1.0, 1.0));
  hp.reference.phase_rad = pad(op.get_doubles("phase_rad", {0.0}, -100, 100));
  hp.reference.frequency_hz = op.get_double_gt("frequency_hz", 0.5, 0.0, 1000.0);
  hp.reference.start_s = op.get_double("start_s", 0.0, 0.0, 1e6);
  hp.reference.radius = op.get_double_gt("radius_m", 0.02, 0.0, 1.0);
  hp.reference.trace_path = op.get_string("trace", "");
  hp.reference.kind = kind == "step"     ? plant::ReferenceKind::Step
                      : kind == "circle" ? plant::ReferenceKind::Circle
                      : kind == "trace"  ? plant::ReferenceKind::Trace
                                         : plant::ReferenceKind::Sine;
  if (kind == "hold") hp.reference.amplitude = Vec3::Zero();
  // A firm pen grip: 100 N/m, 8 N*s/m (docs/schemes.md: softer hands bounce in contact).
  hp.stiffness = pad(op.get_doubles("stiffness", {100.0}, 0.0, 1e9));
  hp.damping = pad(op.get_doubles("damping", {8.0}, 0.0, 1e9));
  hp.max_effort = op.get_double("max_effort", 0.0, 0.0, 1e6);
  return hp;
}

// The SCARA's world: free space, a spring-damper wall or a stiff (Hunt-Crossley) contact per joint.
EnvironmentConfig parse_scara_environment(ConfigNode& n) {
  EnvironmentConfig out;
  const std::string kind = n.get_enum("kind", "free", {"free", "wall", "contact"});
  if (kind == "free") return out;
  std::array<plant::WallAxis, 3> axes{};
  const auto pos = n.get_doubles("position_rad", {}, -1e3, 1e3);
  const auto sides = n.get_strings("side", {"above"});
  if (pos.empty()) n.fail("position_rad", "a " + kind + " needs its surface position per axis, e.g. [0.3]");
  for (std::size_t i = 0; i < pos.size(); ++i) {
    axes[i].enabled = std::isfinite(pos[i]);
    axes[i].position = pos[i];
    const std::string s = sides[std::min(i, sides.size() - 1)];
    if (s != "above" && s != "below") n.fail("side", "unknown value '" + s + "' (allowed: above, below)");
    axes[i].side = s == "above" ? plant::WallSide::Above : plant::WallSide::Below;
  }
  if (kind == "wall") {
    plant::SpringDamperWallParams p;
    p.axes = axes;
    p.stiffness = n.get_double("stiffness", p.stiffness, -1e12, 1e12);
    p.damping = n.get_double("damping", p.damping, -1e12, 1e12);
    out.kind = EnvironmentKind::Wall;
    out.params = p;
    return out;
  }
  plant::StiffContactParams p;
  p.axes = axes;
  p.stiffness = n.get_double("stiffness", p.stiffness, -1e12, 1e12);
  p.exponent = n.get_double("exponent", p.exponent, -1e3, 1e3);
  p.dissipation = n.get_double("dissipation", p.dissipation, -1e6, 1e6);
  out.kind = EnvironmentKind::Contact;
  out.params = p;
  return out;
}

// The MMS's world: free space or a contact surface on one axis.
EnvironmentConfig parse_mms_environment(ConfigNode& n) {
  EnvironmentConfig out;
  const std::string kind = n.get_enum("kind", "free", {"free", "contact"});
  plant::ContactParams p;
  p.axis = static_cast<int>(n.get_int("axis", p.axis, 0, 2));
  p.surface_m = n.get_double("surface_m", p.surface_m, -1.0, 1.0);
  p.direction = static_cast<int>(n.get_int("direction", p.direction, -1, 1));
  if (p.direction == 0) n.fail("direction", "value 0 is not allowed (+1: object above the surface, -1: below)");
  p.stiffness_N_per_m = n.get_double("stiffness_N_per_m", p.stiffness_N_per_m, -1e12, 1e12);
  p.damping_Ns_per_m = n.get_double("damping_Ns_per_m", p.damping_Ns_per_m, -1e12, 1e12);
  out.kind = kind == "contact" ? EnvironmentKind::Contact : EnvironmentKind::Free;
  out.params = p;
  return out;
}

}  // namespace

plant::OperatorHandParams parse_operator(ConfigNode op, PlantKind master_plant) {
  plant::OperatorHandParams p = master_plant == PlantKind::Scara ? parse_scara_operator(op) : parse_phantom_operator(op);
  op.finish();
  return p;
}

EnvironmentConfig parse_environment(ConfigNode env, PlantKind slave_plant) {
  EnvironmentConfig out;
  if (slave_plant == PlantKind::Scara) out = parse_scara_environment(env);
  if (slave_plant == PlantKind::Mms) out = parse_mms_environment(env);
  env.finish();
  return out;
}

SafetyConfig parse_safety(ConfigNode s, bool network_enabled) {
  SafetyConfig out;
  // Per-axis keys: one value = every axis; a shorter list repeats its last value (a 2-DOF arm's
  // [a, b] must not leave axis 3 at 0, which a velocity limit would refuse).
  auto axes = [&s](const char* key, double lo, double hi) -> std::optional<Vec3> {
    if (!s.has(key)) {
      s.accept(key);
      return std::nullopt;
    }
    std::vector<double> v = s.get_doubles(key, {}, lo, hi);
    while (v.size() < 3) v.push_back(v.back());
    return vec3(v);
  };
  // Behind the emulator the reader's deadline sees the emulated link's gaps (a delay step up, a
  // loss burst, heavy jitter): by default only the staleness timeout, which the user sizes for the
  // condition, judges the link there. use_dds_deadline: true keeps the deadline (a faster trip,
  // e.g. deadline 20 ms against a 50 ms stale timeout) when the condition has no such gaps.
  out.use_dds_deadline = s.get_bool("use_dds_deadline", !network_enabled);
  out.effort_limit = axes("effort_limit", 0.0, 1e6);
  out.velocity_limit = axes("velocity_limit", 1e-12, 1e6);
  out.workspace_min = axes("workspace_min", -1e300, 1e300).value_or(out.workspace_min);
  out.workspace_max = axes("workspace_max", -1e300, 1e300).value_or(out.workspace_max);
  for (int i = 0; i < 3; ++i) {
    if (out.workspace_min[i] > out.workspace_max[i]) {
      s.fail("workspace_min", "[" + std::to_string(i) + "] = " + core::fmt_value(out.workspace_min[i]) +
                                  " is above workspace_max[" + std::to_string(i) + "] = " +
                                  core::fmt_value(out.workspace_max[i]));
    }
  }
  out.align_speed = axes("align_speed", 1e-12, 1e6);
  out.align_tolerance = axes("align_tolerance", 1e-12, 1e6);
  out.hold_kp = axes("hold_kp", 0.0, 1e9);
  out.hold_kd = axes("hold_kd", 0.0, 1e9);
  out.hold_effort_limit = axes("hold_effort_limit", 1e-12, 1e6);
  if (s.has("max_abs_remote_position")) {
    out.max_abs_remote_position = s.get_double_gt("max_abs_remote_position", 0.0, 0.0, 1e12);
  } else {
    s.accept("max_abs_remote_position");
  }
  s.finish();
  return out;
}

}  // namespace teleop::setup
