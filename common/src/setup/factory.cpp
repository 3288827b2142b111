#include "teleop/setup/factory.hpp"

#include <cmath>

#include "teleop/control/cascade_p.hpp"
#include "teleop/control/pid_coupling.hpp"
#include "teleop/control/tdpa.hpp"
#include "teleop/control/wave.hpp"
#include "teleop/control/zero_controller.hpp"
#include "teleop/core/config.hpp"
#include "teleop/hw/daq/comedi_device.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/parallel_stage.hpp"
#include "teleop/plant/scara.hpp"
#include "teleop/setup/can.hpp"
#include "teleop/setup/comedi.hpp"
#include "teleop/setup/mms.hpp"
#include "teleop/setup/piezo.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;
using core::Vec3;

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

// device.kind: sim (a plant model; the default), comedi (a DAQ card wired to the real arm) or can
// (CANopen CiA 402 drives on a SocketCAN bus).
std::string device_kind(const YAML::Node& device, const std::string& path) {
  ConfigNode d(YAML::Clone(device), path);
  return d.get_enum("kind", "sim", {"sim", "comedi", "can"});
}

std::string plant_kind(const YAML::Node& device, const std::string& path) {
  ConfigNode d(YAML::Clone(device), path);
  return d.get_enum("plant", "scara", {"scara", "phantom", "mms", "cantilever", "parallel_stage"});
}

// ---- operator reference (master) ------------------------------------------------------------

plant::ReferenceParams parse_reference(ConfigNode& n, const std::string& unit) {
  plant::ReferenceParams r;
  const std::string kind = n.get_enum("kind", "sine", {"sine", "step", "circle", "trace", "hold"});
  const double big = unit == "rad" ? 10.0 : 1.0;
  r.amplitude = vec3_pad(n.get_doubles("amplitude_" + unit, {0.5, 0.3}, -big, big));
  r.offset = vec3_pad(n.get_doubles("offset_" + unit, {0.0}, -big, big));
  r.phase_rad = vec3_pad(n.get_doubles("phase_rad", {0.0}, -100, 100));
  r.frequency_hz = n.get_double_gt("frequency_hz", 0.5, 0.0, 1000.0);
  r.start_s = n.get_double("start_s", 0.0, 0.0, 1e6);
  r.radius = n.get_double_gt("radius_" + unit, unit == "rad" ? 0.3 : 0.01, 0.0, big);
  r.trace_path = n.get_string("trace", "");
  if (kind == "sine") r.kind = plant::ReferenceKind::Sine;
  if (kind == "step") r.kind = plant::ReferenceKind::Step;
  if (kind == "circle") r.kind = plant::ReferenceKind::Circle;
  if (kind == "trace") {
    r.kind = plant::ReferenceKind::Trace;
    if (r.trace_path.empty()) throw ConfigError(n.key_path("trace") + ": kind trace needs a CSV file (t_s,x0,x1,x2)");
  }
  if (kind == "hold") {
    r.kind = plant::ReferenceKind::Sine;
    r.amplitude = Vec3::Zero();
  }
  return r;
}

std::unique_ptr<plant::OperatorHand> make_operator(ConfigNode n, const std::string& unit, double def_k, double def_b) {
  plant::OperatorHandParams p;
  p.reference = parse_reference(n, unit);
  p.stiffness = vec3(n.get_doubles("stiffness", {def_k}, 0.0, 1e9));
  p.damping = vec3(n.get_doubles("damping", {def_b}, 0.0, 1e9));
  p.max_effort = n.get_double("max_effort", 0.0, 0.0, 1e9);
  n.finish();
  return core::with_prefix(n.path(), [&] { return std::make_unique<plant::OperatorHand>(p); });
}

// ---- environment (slave) --------------------------------------------------------------------

std::unique_ptr<plant::Environment> make_environment(ConfigNode n, const std::string& unit) {
  const std::string kind = n.get_enum("kind", "free", {"free", "wall", "contact"});
  if (kind == "free") {
    n.finish();
    return std::make_unique<plant::FreeSpace>();
  }
  std::array<plant::WallAxis, 3> axes{};
  const auto pos = n.get_doubles("position_" + unit, {}, -1e3, 1e3);
  const auto sides = n.get_strings("side", {"above"});
  if (pos.empty()) throw ConfigError(n.key_path("position_" + unit) + ": a " + kind + " needs its surface position per axis, e.g. [0.3]");
  for (std::size_t i = 0; i < pos.size(); ++i) {
    axes[i].enabled = std::isfinite(pos[i]);
    axes[i].position = pos[i];
    const std::string s = sides[std::min(i, sides.size() - 1)];
    if (s != "above" && s != "below") throw ConfigError(n.key_path("side") + ": unknown value '" + s + "' (allowed: above, below)");
    axes[i].side = s == "above" ? plant::WallSide::Above : plant::WallSide::Below;
  }
  if (kind == "wall") {
    plant::SpringDamperWallParams p;
    p.axes = axes;
    p.stiffness = n.get_double("stiffness", p.stiffness, -1e12, 1e12);
    p.damping = n.get_double("damping", p.damping, -1e12, 1e12);
    n.finish();
    return core::with_prefix(n.path(), [&] { return std::make_unique<plant::SpringDamperWall>(p); });
  }
  plant::StiffContactParams p;
  p.axes = axes;
  p.stiffness = n.get_double("stiffness", p.stiffness, -1e12, 1e12);
  p.exponent = n.get_double("exponent", p.exponent, -1e3, 1e3);
  p.dissipation = n.get_double("dissipation", p.dissipation, -1e6, 1e6);
  n.finish();
  return core::with_prefix(n.path(), [&] { return std::make_unique<plant::StiffContact>(p); });
}

// ---- SCARA ----------------------------------------------------------------------------------

std::unique_ptr<plant::ScaraPlant> make_scara(ConfigNode d, std::uint64_t seed) {
  plant::ScaraParams p;
  d.get_enum("kind", "sim", {"sim"});
  d.get_string("plant", "scara");
  p.supply_V = d.get_double_gt("supply_V", p.supply_V, 0.0, 48.0);
  p.pot_noise_V = d.get_double("pot_noise_V", p.pot_noise_V, 0.0, 1.0);
  p.pot_filter_hz = d.get_double_gt("pot_filter_hz", p.pot_filter_hz, 0.0, 1e4);
  p.adc_bits = static_cast<int>(d.get_int("adc_bits", p.adc_bits, 0, 24));
  const auto init = d.get_doubles("initial_position_rad", {0.0, 0.0}, -10, 10, 2);
  p.initial_position_rad = {init[0], init.size() > 1 ? init[1] : init[0]};
  p.p1_kg_m2 = d.get_double("p1_kg_m2", p.p1_kg_m2, -1e3, 1e3);
  p.p2_kg_m2 = d.get_double("p2_kg_m2", p.p2_kg_m2, -1e3, 1e3);
  p.p3_kg_m2 = d.get_double("p3_kg_m2", p.p3_kg_m2, -1e3, 1e3);
  // RK4 sub-step: the fastest dynamics are the 15.9 Hz pot filter (100 rad/s) and the motor poles
  // (|s| ~ 22 rad/s), so h = 0.5 ms gives h*|lambda| <= 0.05, where RK4's error is ~1e-8 per step;
  // the plant's own 0.1 ms default is kept for its unit tests. 2 sub-steps per 1 kHz cycle instead
  // of 10 is what makes virtual-time sweeps fast.
  p.substep_s = d.get_double_gt("substep_s", 5e-4, 0.0, 5e-3);
  p.seed = seed;
  d.finish();
  return core::with_prefix(d.path(), [&] { return std::make_unique<plant::ScaraPlant>(p); });
}

// Per-axis gains of the delay-robust schemes: one value = both joints, [link1, link2] otherwise.
Vec3 joint_gains(ConfigNode& s, const std::string& key, double def, double lo, double hi) {
  std::vector<double> v = s.get_doubles(key, {def}, lo, hi);
  if (v.size() > 2) throw ConfigError(s.key_path(key) + ": the scara has 2 joints; give one value or [link1, link2]");
  if (v.size() == 1) v.push_back(v[0]);
  return Vec3(v[0], v[1], v[1]);
}

std::unique_ptr<control::Controller> make_wave(node::Role role, ConfigNode& s, double torque_per_effort) {
  // Defaults (docs/schemes.md ## wave): b below the drive's damping limit (kd <= ~0.65 V*s/rad with
  // the 49 ms dead time), the slave PD at the retuned link-2 pid_coupling gains.
  control::WaveParams p;
  p.b = joint_gains(s, "b", 0.3, 1e-6, 1e3);
  p.kp = joint_gains(s, "kp", 3.0, 0.0, 1e4);
  p.kd = joint_gains(s, "kd", 0.2, 0.0, 1e4);
  p.filter_hz = s.get_double("filter_hz", p.filter_hz, 0.0, 1e5);
  p.drift_gain_per_s = s.get_double("drift_gain_per_s", p.drift_gain_per_s, 0.0, 1e4);
  p.output_limit = s.get_double_gt("output_limit_V", p.output_limit, 0.0, 1e3);
  p.torque_per_effort = torque_per_effort;
  s.finish();
  if (role == node::Role::Master) return core::with_prefix(s.path(), [&] { return std::make_unique<control::WaveMaster>(p); });
  return core::with_prefix(s.path(), [&] { return std::make_unique<control::WaveSlave>(p); });
}

std::unique_ptr<control::Controller> make_tdpa(node::Role role, ConfigNode& s, double torque_per_effort) {
  control::TdpaParams p;
  const std::string c = s.get_enum("coupling", "position_position", {"position_position", "position_force"});
  p.coupling = c == "position_force" ? control::TdpaCoupling::PositionForce : control::TdpaCoupling::PositionPosition;
  p.kp = joint_gains(s, "kp", 3.0, 0.0, 1e4);
  p.kd = joint_gains(s, "kd", 0.2, 0.0, 1e4);
  p.force_gain = s.get_double("force_gain", p.force_gain, 0.0, 1e6);
  p.passivity_controller = s.get_bool("passivity_controller", p.passivity_controller);
  p.alpha_max = s.get_double_gt("alpha_max", p.alpha_max, 0.0, 1e9);
  p.output_limit = s.get_double_gt("output_limit_V", p.output_limit, 0.0, 1e3);
  p.torque_per_effort = torque_per_effort;
  s.finish();
  const auto r = role == node::Role::Master ? control::TdpaRole::Master : control::TdpaRole::Slave;
  return core::with_prefix(s.path(), [&] { return std::make_unique<control::TdpaController>(r, p); });
}

// torque_per_effort: N*m per V of the drive's torque-source part (Kt/Ra), for energies in joules.
std::unique_ptr<control::Controller> make_scara_controller(node::Role role, ConfigNode s, double torque_per_effort,
                                                          const plant::ScaraParams& arm) {
  const std::string kind =
      s.get_enum("kind", "pid_coupling", {"pid_coupling", "position_forward", "wave", "tdpa", "passivity"});
  if (kind == "wave") return make_wave(role, s, torque_per_effort);
  if (kind == "tdpa") return make_tdpa(role, s, torque_per_effort);
  if (kind == "pid_coupling") {
    control::PidCouplingParams p;
    auto g = s.child("gains");
    for (const char* link : {"link1", "link2"}) {
      auto l = g.child(link);
      control::PidGains& pg = std::string(link) == "link1" ? p.gains.link1 : p.gains.link2;
      pg.kp = l.get_double("kp", pg.kp, 0.0, 1e4);
      pg.ki = l.get_double("ki", pg.ki, 0.0, 1e4);
      pg.kd = l.get_double("kd", pg.kd, 0.0, 1e4);
      l.finish();
    }
    g.finish();
    p.integral_limit_V = s.get_double("integral_limit_V", p.integral_limit_V, 0.0, 1e3);
    p.output_limit_V = s.get_double_gt("output_limit_V", p.output_limit_V, 0.0, 1e3);
    const std::string sign = s.get_enum("sign", "stabilizing", {"stabilizing", "as_printed"});
    p.sign = sign == "stabilizing" ? control::CouplingSign::Stabilizing : control::CouplingSign::AsPrinted;
    // Slave inertia feed-forward of the received master acceleration (docs/scara.md §6): the slave
    // arm's own model, inertia only; the master never gets it (it would lose its inertia under the hand).
    if (s.get_bool("feedforward", false) && role == node::Role::Slave) {
      p.feedforward = control::scara_feedforward(arm);
      p.feedforward.damping_V_s_per_rad = {0.0, 0.0};
    }
    p.feedforward.accel_filter_hz = s.get_double_gt("feedforward_accel_filter_hz", p.feedforward.accel_filter_hz, 0.0, 1e4);
    s.finish();
    return core::with_prefix(s.path(), [&] { return std::make_unique<control::PidCoupling>(p); });
  }
  if (kind == "position_forward") {
    // Unilateral baseline: the slave's cascade P loop follows the received master position; the
    // master renders nothing.
    control::CascadePParams p;
    p.position_gain_A_per_rad = s.get_double("position_gain_A_per_rad", p.position_gain_A_per_rad, 0.0, 1e3);
    p.current_gain_V_per_A = s.get_double("current_gain_V_per_A", p.current_gain_V_per_A, 0.0, 1e3);
    p.output_limit_V = s.get_double_gt("output_limit_V", p.output_limit_V, 0.0, 1e3);
    p.follow_remote = role == node::Role::Slave;
    s.finish();
    if (role == node::Role::Master) return std::make_unique<control::ZeroController>();
    return core::with_prefix(s.path(), [&] { return std::make_unique<control::CascadeP>(p); });
  }
  throw ConfigError(s.key_path("kind") + ": scheme '" + kind + "' is not available for the scara plant (use pid_coupling, position_forward, wave or tdpa)");
}

}  // namespace

NodeParts build_parts(node::Role role, const ExperimentConfig& cfg) {
  const bool master = role == node::Role::Master;
  const NodeSettings& ns = master ? cfg.master : cfg.slave;
  const std::string dpath = std::string(to_string(role)) + ".device";
  const std::string kind = plant_kind(ns.device, dpath);
  const std::uint64_t seed = cfg.seed * 1000003u + (master ? 1u : 2u);
  NodeParts parts;
  if (kind == "scara" && device_kind(ns.device, dpath) == "comedi") {
    // The arm itself through a DAQ card (pots on analog inputs, motor amplifiers on outputs): no
    // plant model and no simulated operator or environment; the real hand and world act on it.
    ConfigNode d(YAML::Clone(ns.device), dpath);
    const hw::daq::ComediParams cp = parse_comedi_params(d, 2, {"kind", "plant"});
    try {
      parts.device = std::make_unique<hw::ComediDevice>(cp);
    } catch (const core::ParamError& e) {
      throw ConfigError(e.what());  // the key is already the full path (slave.device.inputs[1].channel)
    }
    // The schemes' torque per volt is the arm's motor's, as in the model the gains were tuned on.
    const plant::ScaraParams arm;
    parts.controller = make_scara_controller(role, ConfigNode(YAML::Clone(cfg.scheme), "scheme"),
                                             arm.motor.torque_constant_Nm_per_A / arm.motor.resistance_ohm, arm);
    return parts;
  }
  if (kind == "scara" && device_kind(ns.device, dpath) == "can") {
    // The arm is real (or teleop-candrive's model) behind CANopen drives; the scheme is the
    // scara's, commanding motor volts: effort_to_Nm defaults to the identified motor's Kt/Ra.
    const plant::ScaraParams sp;
    const double torque_per_V = sp.motor.torque_constant_Nm_per_A / sp.motor.resistance_ohm;
    const hw::can::CanDeviceParams cp = parse_can_device(ConfigNode(YAML::Clone(ns.device), dpath), torque_per_V);
    if (cp.mode == hw::can::DriveMode::Csp) {
      throw ConfigError(dpath + ".mode: csp needs a scheme that commands positions; the scara schemes command "
                                "efforts (use mode: cst)");
    }
    if (master) {
      auto hand = make_operator(ConfigNode(YAML::Clone(ns.world), "master.operator"), "rad", 2.0, 0.05);
      const plant::ReferenceTrajectory ref = hand->reference();
      parts.reference = [ref](double t) { return ref.sample(t).position; };
    }
    parts.device = make_can_device(cp, dpath);
    parts.controller = make_scara_controller(role, ConfigNode(YAML::Clone(cfg.scheme), "scheme"), torque_per_V, sp);
    return parts;
  }
  if (kind == "scara") {
    auto plant = make_scara(ConfigNode(YAML::Clone(ns.device), dpath), seed);
    const double torque_per_V = plant->params().motor.torque_constant_Nm_per_A / plant->params().motor.resistance_ohm;
    const plant::ScaraParams arm = plant->params();  // the plant moves into the device below
    std::unique_ptr<plant::Environment> world;
    if (master) {
      auto hand = make_operator(ConfigNode(YAML::Clone(ns.world), "master.operator"), "rad", 2.0, 0.05);
      const plant::ReferenceTrajectory ref = hand->reference();
      parts.reference = [ref](double t) { return ref.sample(t).position; };
      world = std::move(hand);
    } else {
      world = make_environment(ConfigNode(YAML::Clone(ns.world), "slave.environment"), "rad");
    }
    parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(world));
    parts.controller = make_scara_controller(role, ConfigNode(YAML::Clone(cfg.scheme), "scheme"), torque_per_V, arm);
    return parts;
  }
  const std::string slave_kind = plant_kind(cfg.slave.device, "slave.device");
  if (is_piezo_plant(slave_kind)) {
    if (master && kind != "phantom") {
      throw ConfigError("master.device.plant: '" + kind + "' cannot drive the " + slave_kind + " (use phantom)");
    }
    return build_piezo_parts(role, cfg, slave_kind, seed);
  }
  return build_mms_parts(role, cfg, kind, seed);
}

SetupTraits setup_traits(const ExperimentConfig& cfg) {
  SetupTraits t;
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  const std::string kind = plant_kind(cfg.slave.device, "slave.device");
  if (kind == "scara") {
    t.scheme = s.get_string("kind", "pid_coupling");
    t.dof = 2;
    t.position_unit = "rad";
    t.force_unit = "N*m";
    t.divergence_bound = 50.0;  // rad: several turns means the coupling ran away
    // wave: each node's energy_J is its port energy into the channel, so their sum is the channel's
    // energy (wave.hpp). tdpa: energy_J is E_in and energy_out_J E_out of each port; the channel's
    // net energy is E_in,m + E_in,s − E_out,m − E_out,s.
    t.tracks_energy = t.scheme == "wave" || t.scheme == "tdpa";
    t.energy_has_out = t.scheme == "tdpa";
    return t;
  }
  if (is_piezo_plant(kind)) return piezo_traits(cfg, kind);
  return mms_traits(cfg, kind);
}

void validate_parts(const ExperimentConfig& cfg) {
  const std::string mk = plant_kind(cfg.master.device, "master.device");
  const std::string sk = plant_kind(cfg.slave.device, "slave.device");
  if ((mk == "scara") != (sk == "scara")) {
    throw ConfigError("master.device.plant: '" + mk + "' cannot be paired with slave.device.plant '" + sk +
                      "' (scara pairs with scara; phantom with mms, cantilever or parallel_stage)");
  }
  if (mk == "scara" && ConfigNode(YAML::Clone(cfg.scheme), "scheme").get_string("kind", "pid_coupling") == "wave" &&
      cfg.master.rate_hz != cfg.slave.rate_hz) {
    // The wave receivers budget each arriving sample as one local cycle of wave power.
    throw ConfigError("slave.rate_hz: " + core::fmt_value(cfg.slave.rate_hz) + " differs from master.rate_hz " +
                      core::fmt_value(cfg.master.rate_hz) + " (scheme wave needs one rate on both sides)");
  }
  (void)build_parts(node::Role::Master, cfg);
  (void)build_parts(node::Role::Slave, cfg);
  (void)node_params(node::Role::Master, cfg);
  (void)node_params(node::Role::Slave, cfg);
}

}  // namespace teleop::setup

namespace teleop::setup {
namespace {

struct SafetyDefaults {
  double effort_limit, velocity_limit, align_speed, align_tolerance, hold_kp, hold_kd, hold_effort;
  double max_abs_position;
};

SafetyDefaults safety_defaults(const std::string& plant, node::Role role) {
  if (plant == "scara") {
    // V, rad/s, rad/s, rad, V/rad, V*s/rad, V, rad
    return {12.0, 20.0, 2.0, 0.05, role == node::Role::Slave ? 3.0 : 0.0, role == node::Role::Slave ? 0.3 : 0.0, 6.0, 100.0};
  }
  if (plant == "mms") return {10.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 10.0, 1.0};   // piezo drive: V; metres
  // Piezo slaves (docs/piezo.md): ±10 V cantilever drive, 0–150 V stage links; no velocity sensor
  // (velocity reads 0); alignment as for the MMS.
  if (plant == "cantilever") return {10.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 10.0, 1.0};
  if (plant == "parallel_stage") return {150.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 150.0, 1.0};
  return {10.0, 5.0, 0.05, 2e-3, 0.0, 0.0, 10.0, 1.0};                       // phantom: N; metres
}

}  // namespace

node::NodeParams node_params(node::Role role, const ExperimentConfig& cfg) {
  const bool master = role == node::Role::Master;
  const NodeSettings& ns = master ? cfg.master : cfg.slave;
  const std::string plant = plant_kind(ns.device, std::string(to_string(role)) + ".device");
  const SetupTraits tr = setup_traits(cfg);
  const SafetyDefaults d = safety_defaults(plant, role);
  node::NodeParams p;
  p.role = role;
  p.session_id = cfg.session_id;
  p.rate_hz = ns.rate_hz;
  p.slave_per_master = tr.slave_per_master;
  p.watchdog.stale_timeout_s = ns.stale_timeout_ms * 1e-3;
  if (p.watchdog.stale_timeout_s <= 1.0 / ns.rate_hz) {
    // Samples come at most once a cycle: a shorter timeout would call every healthy link stale.
    throw ConfigError(std::string(to_string(role)) + ".stale_timeout_ms: " + core::fmt_value(ns.stale_timeout_ms) +
                      " ms is not longer than one cycle (" + core::fmt_value(1e3 / ns.rate_hz) + " ms at rate_hz " +
                      core::fmt_value(ns.rate_hz) + ")");
  }
  p.watchdog.lease_s = cfg.dds.lease_ms * 1e-3;
  ConfigNode s(YAML::Clone(ns.safety), std::string(to_string(role)) + ".safety");
  // Per-axis keys: one value = every axis; a shorter list repeats its last value (a 2-DOF arm's
  // [a, b] must not leave axis 3 at 0, which a velocity limit would refuse).
  auto axes = [&s](const char* key, double def, double lo, double hi) {
    std::vector<double> v = s.get_doubles(key, {def}, lo, hi);
    while (v.size() < 3) v.push_back(v.back());
    return vec3(v);
  };
  // Behind the emulator the reader's deadline sees the emulated link's gaps (a delay step up, a
  // loss burst, heavy jitter): by default only the staleness timeout, which the user sizes for the
  // condition, judges the link there. use_dds_deadline: true keeps the deadline (a faster trip,
  // e.g. deadline 20 ms against a 50 ms stale timeout) when the condition has no such gaps.
  const bool use_deadline = s.get_bool("use_dds_deadline", !cfg.network.enabled);
  p.watchdog.deadline_s = use_deadline ? cfg.dds.deadline_ms * 1e-3 : 0.0;
  const Vec3 effort = axes("effort_limit", d.effort_limit, 0.0, 1e6);
  p.limits.effort_min = -effort;
  p.limits.effort_max = effort;
  p.limits.velocity_max = axes("velocity_limit", d.velocity_limit, 1e-12, 1e6);
  p.limits.workspace_min = axes("workspace_min", -1e300, -1e300, 1e300);
  p.limits.workspace_max = axes("workspace_max", 1e300, -1e300, 1e300);
  for (int i = 0; i < 3; ++i) {
    if (p.limits.workspace_min[i] > p.limits.workspace_max[i]) {
      throw ConfigError(s.key_path("workspace_min") + ": [" + std::to_string(i) + "] = " + core::fmt_value(p.limits.workspace_min[i]) +
                        " is above workspace_max[" + std::to_string(i) + "] = " + core::fmt_value(p.limits.workspace_max[i]));
    }
  }
  p.aligner.max_speed = axes("align_speed", d.align_speed, 1e-12, 1e6);
  p.aligner.tolerance = axes("align_tolerance", d.align_tolerance, 1e-12, 1e6);
  p.hold.kp = axes("hold_kp", d.hold_kp, 0.0, 1e9);
  p.hold.kd = axes("hold_kd", d.hold_kd, 0.0, 1e9);
  p.hold.effort_limit = axes("hold_effort_limit", d.hold_effort, 1e-12, 1e6);
  if (plant == "mms") {
    // The MMS drive is biased (0-10 V D/A -> 0-150 V, rest at mid-range): hold at the voltage that
    // produces no actuator force, not at 0 V (the end of the stroke).
    const double v0 = plant::dac_command_V(plant::MmsParams{}, 0.0);
    p.neutral_effort = Vec3::Constant(v0);
  }
  if (plant == "parallel_stage") {
    // The links rest mid-stroke at the bias voltage: hold there, not at 0 V (the end of the stroke).
    p.neutral_effort = Vec3::Constant(plant::ParallelStageParams{}.bias_V);
  }
  const double maxpos = s.get_double_gt("max_abs_remote_position", d.max_abs_position / (master ? tr.slave_per_master : 1.0) * 1.0, 0.0, 1e12);
  p.validator.max_abs_position = maxpos;
  s.finish();
  return core::with_prefix(std::string(to_string(role)) + ".safety", [&] {
    // Construct once here so a bad combination fails at validation, not in the loop.
    safety::CommandLimiter check(p.limits);
    safety::SafeHold hold(p.hold);
    safety::Aligner al(p.aligner);
    return p;
  });
}

}  // namespace teleop::setup
