#include "teleop/setup/mms.hpp"

#include "teleop/control/passivity.hpp"
#include "teleop/control/tdpa.hpp"
#include "teleop/control/wave.hpp"
#include "teleop/core/config.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/contact.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/phantom.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;
using core::Vec3;

Vec3 pad(const std::vector<double>& v) {
  Vec3 out = Vec3::Zero();
  if (v.size() == 1) return Vec3::Constant(v[0]);
  for (std::size_t i = 0; i < v.size() && i < 3; ++i) out[static_cast<int>(i)] = v[i];
  return out;
}

plant::FaultKind fault_kind(ConfigNode& f) {
  const std::string k = f.get_enum("kind", "bias_jump", {"bias_jump", "stuck", "noise_burst"});
  if (k == "stuck") return plant::FaultKind::Stuck;
  if (k == "noise_burst") return plant::FaultKind::NoiseBurst;
  return plant::FaultKind::BiasJump;
}

std::unique_ptr<plant::MmsPlant> make_mms(ConfigNode d, std::uint64_t seed) {
  plant::MmsParams p;
  d.get_enum("kind", "sim", {"sim"});
  d.get_string("plant", "mms");
  p.natural_frequency_hz = d.get_double("natural_frequency_hz", p.natural_frequency_hz, -1e6, 1e6);
  p.damping_ratio = d.get_double("damping_ratio", p.damping_ratio, -1e3, 1e3);
  p.mass_kg = d.get_double("mass_kg", p.mass_kg, -1e3, 1e3);
  p.travel_m = d.get_double("travel_m", p.travel_m, -1.0, 1.0);
  p.hysteresis_drive = d.get_enum("hysteresis_drive", "input", {"input", "output"}) == "input" ? plant::HysteresisDrive::Input
                                                                                               : plant::HysteresisDrive::Output;
  p.hysteresis.enabled = d.get_bool("hysteresis", p.hysteresis.enabled);
  p.dac.min_V = d.get_double("dac_min_V", p.dac.min_V, -100, 100);
  p.dac.max_V = d.get_double("dac_max_V", p.dac.max_V, -100, 100);
  if (!(p.dac.max_V > p.dac.min_V)) {
    // Named by the YAML keys (the plant would name its own struct field, dac.max_V).
    throw ConfigError(d.key_path("dac_max_V") + ": value " + core::fmt_value(p.dac.max_V) + " must exceed dac_min_V = " +
                      core::fmt_value(p.dac.min_V) + " (the D/A range is empty or inverted)");
  }
  p.primary.seed = seed * 2 + 1;
  p.secondary.seed = seed * 2 + 2;
  std::vector<plant::FaultSpec> primary_faults, secondary_faults;
  if (auto faults = d.get_node("faults")) {
    if (!faults->IsSequence()) throw ConfigError(d.key_path("faults") + ": expected a list of {sensor, kind, t_s, duration_s, magnitude_N}");
    for (std::size_t i = 0; i < faults->size(); ++i) {
      ConfigNode f((*faults)[i], d.key_path("faults") + "[" + std::to_string(i) + "]");
      const std::string sensor = f.get_enum("sensor", "primary", {"primary", "secondary"});
      plant::FaultSpec fs;
      fs.kind = fault_kind(f);
      fs.t_s = f.require_double("t_s", 0.0, 1e6);
      fs.duration_s = f.get_double_gt("duration_s", std::numeric_limits<double>::infinity(), 0.0, 1e300);
      fs.magnitude_N = f.get_double("magnitude_N", 1e-3, -1e3, 1e3);
      // -1 = every axis; 0..2 = that axis only (the paper's fault is on the contact axis).
      fs.axis = static_cast<int>(f.get_int("axis", -1, -1, 2));
      f.finish();
      (sensor == "primary" ? primary_faults : secondary_faults).push_back(fs);
    }
  }
  d.finish();
  auto plant = core::with_prefix(d.path(), [&] { return std::make_unique<plant::MmsPlant>(p); });
  for (const auto& f : primary_faults) plant->inject_primary_fault(f);
  for (const auto& f : secondary_faults) plant->inject_secondary_fault(f);
  return plant;
}

std::unique_ptr<plant::PhantomPlant> make_phantom(ConfigNode d) {
  d.get_enum("kind", "sim", {"sim"});
  d.get_string("plant", "phantom");
  const std::string model = d.get_enum("model", "omni", {"omni", "desktop"});
  plant::PhantomParams p = model == "omni" ? plant::PhantomParams::omni() : plant::PhantomParams::desktop();
  // The grasping hand moves rigidly with the stylus: its mass adds to the device's (docs/schemes.md).
  const double hand = d.get_double("hand_mass_kg", 0.3, 0.0, 10.0);
  p.mass_kg = d.get_double("mass_kg", p.mass_kg, -10.0, 10.0) + hand;
  p.damping_Ns_per_m = d.get_double("damping_Ns_per_m", p.damping_Ns_per_m, -1e3, 1e3);
  p.force_limit_N = d.get_double("force_limit_N", p.force_limit_N, -1e3, 1e3);
  d.finish();
  return core::with_prefix(d.path(), [&] { return std::make_unique<plant::PhantomPlant>(p); });
}

std::unique_ptr<plant::Environment> make_mms_environment(ConfigNode n) {
  const std::string kind = n.get_enum("kind", "free", {"free", "contact"});
  plant::ContactParams p;
  p.axis = static_cast<int>(n.get_int("axis", p.axis, 0, 2));
  p.surface_m = n.get_double("surface_m", p.surface_m, -1.0, 1.0);
  p.direction = static_cast<int>(n.get_int("direction", p.direction, -1, 1));
  if (p.direction == 0) throw ConfigError(n.key_path("direction") + ": value 0 is not allowed (+1: object above the surface, -1: below)");
  p.stiffness_N_per_m = n.get_double("stiffness_N_per_m", p.stiffness_N_per_m, -1e12, 1e12);
  p.damping_Ns_per_m = n.get_double("damping_Ns_per_m", p.damping_Ns_per_m, -1e12, 1e12);
  n.finish();
  // kind: free with the contact keys still present (`--set slave.environment.kind=free` on the
  // contact example): the keys are read and checked above, the object is simply absent.
  if (kind == "free") return std::make_unique<plant::FreeSpace>();
  return core::with_prefix(n.path(), [&] { return std::make_unique<plant::ContactSurface>(p); });
}

// Slave-side estimation keys shared by the passivity and the wave slaves (control::MmsEstimator).
void parse_estimator(ConfigNode& s, control::MmsEstimatorParams& e) {
  e.compensator_drive =
      s.get_enum("compensator_drive", "command", {"command", "observed_velocity"}) == "command" ? control::DahlDrive::Command
                                                                                              : control::DahlDrive::ObservedVelocity;
  e.hysteresis_compensation = s.get_bool("hysteresis_compensation", true);
  e.redundant_sensing = s.get_bool("redundant_sensing", true);
  e.observer_pole_rad_s = s.get_double_gt("observer_pole_rad_s", 10.0, 0.0, 1e6);
  e.observer_bias_pole_rad_s = s.get_double("observer_bias_pole_rad_s", e.observer_bias_pole_rad_s, 0.0, 1e6);
  // Fusion (control/redundant_force.hpp): zero band derived from the secondary's noise unless fixed.
  control::RedundantForceParams& r = e.redundant_force;
  r.zero_band_N = s.get_double("zero_band_N", r.zero_band_N, 0.0, 1.0);
  r.zero_band_sigmas = s.get_double_gt("zero_band_sigmas", r.zero_band_sigmas, 0.0, 100.0);
  r.contact_lowpass_hz = s.get_double_gt("contact_lowpass_hz", r.contact_lowpass_hz, 0.0, 1e4);
  r.drift_tracking_hz = s.get_double("drift_tracking_hz", r.drift_tracking_hz, 0.0, 1e4);
}

struct PassivityConfig {
  control::PassivityMasterParams master;
  control::PassivitySlaveParams slave;
};

PassivityConfig parse_passivity(ConfigNode s) {
  PassivityConfig c;
  s.get_enum("kind", "passivity", {"passivity"});
  c.master.lambda = c.slave.lambda = s.get_double_gt("lambda", 0.1, 0.0, 1e6);
  c.slave.a_x = s.get_double_gt("a_x", 1.2e3, 0.0, 1e9);
  c.master.a_f = s.get_double_gt("a_f", 1e3, 0.0, 1e9);
  c.master.K_e = s.get_double("K_e", 10.0, 0.0, 1e9);
  c.slave.K_s = s.get_double("K_s", 10.0, 0.0, 1e9);
  c.master.damping_Ns_per_m = s.get_double("damping_Ns_per_m", 0.1, 0.0, 1e6);
  c.slave.feedforward_hz = s.get_double("feedforward_hz", c.slave.feedforward_hz, 0.0, 1e5);
  // λ scheduled on contact (docs/schemes.md): lambda in contact, lambda_free in free space (0 = off).
  c.slave.lambda_free = s.get_double("lambda_free", c.slave.lambda_free, 0.0, 1e6);
  c.slave.lambda_ramp_s = s.get_double("lambda_ramp_s", c.slave.lambda_ramp_s, 0.0, 1e3);
  parse_estimator(s, c.slave.estimator);
  s.finish();
  return c;
}

// Per-axis channel gains: one value = every axis, or [x, y, z].
Vec3 axis_gains(ConfigNode& s, const std::string& key, double def, double lo, double hi) {
  const std::vector<double> v = s.get_doubles(key, {def}, lo, hi);
  if (v.size() == 1) return Vec3::Constant(v[0]);
  if (v.size() != 3) throw ConfigError(s.key_path(key) + ": give one value (every axis) or [x, y, z]");
  return Vec3(v[0], v[1], v[2]);
}

struct WaveConfig {
  control::WaveParams master;
  control::MmsWaveSlaveParams slave;
};

// Wave variables for the PHANToM/MMS pair. Convention: the channel lives in MASTER units after
// scaling (m, N): the slave side converts its position/velocity with a_x (x^m = a_x y_s) and its
// force with a_f (F^m = a_f F_s), so both ports exchange one power variable pair and b, kp, kd,
// output_limit_N are master-side quantities (N*s/m, N/m, N*s/m, N). control/wave.hpp (MmsWaveSlave).
WaveConfig parse_wave(ConfigNode s) {
  WaveConfig c;
  s.get_enum("kind", "wave", {"wave"});
  c.slave.a_x = s.get_double("a_x", c.slave.a_x, -1e12, 1e12);
  // a_f = 1e4 by default: the passivity scheme's K_e*a_f, the same amplification on the operator.
  c.slave.a_f = s.get_double("a_f", c.slave.a_f, -1e12, 1e12);
  control::WaveParams& w = c.master;
  // b = 5 N*s/m: in contact at delay T the channel is a spring b/T (50 N/m at 100 ms, about the
  // hand's 100 N/m), in free motion a mass b*T (0.5 kg, about the hand + stylus); docs/schemes.md.
  w.b = axis_gains(s, "b", 5.0, -1e9, 1e9);
  // The 5 Hz wave filter (N&S 2004 §4.1): passive (|H| <= 1), keeps the reflected waves from
  // exciting the 6 Hz, zeta 0.01 flexure and the observer.
  w.filter_hz = s.get_double("filter_hz", 5.0, -1e6, 1e6);
  w.drift_gain_per_s = s.get_double("drift_gain_per_s", 0.0, -1e6, 1e6);
  // Slave PD in master units: kd 50 N*s/m = 6 N*s/m on the stage (M/kd = 8 ms), kp/kd = 50 rad/s.
  w.kp = axis_gains(s, "kp", 2500.0, -1e12, 1e12);
  w.kd = axis_gains(s, "kd", 50.0, -1e12, 1e12);
  w.output_limit = s.get_double("output_limit_N", 10.0, -1e6, 1e6);
  w.torque_per_effort = 1.0;  // N and m on both ports (master units)
  c.slave.wave = w;
  parse_estimator(s, c.slave.estimator);
  s.finish();
  return c;
}

struct TdpaConfig {
  control::TdpaParams master;
  control::MmsTdpaSlaveParams slave;
};

// TDPA for the PHANToM/MMS pair (control/tdpa.hpp, MmsTdpaSlave): the channel in master units, as
// for wave; gains N/m, N*s/m, limits in master N.
TdpaConfig parse_tdpa(ConfigNode s) {
  TdpaConfig c;
  s.get_enum("kind", "tdpa", {"tdpa"});
  c.slave.a_x = s.get_double_gt("a_x", c.slave.a_x, 0.0, 1e12);
  c.slave.a_f = s.get_double_gt("a_f", c.slave.a_f, 0.0, 1e12);
  control::TdpaParams p = control::mms_tdpa_params(control::TdpaRole::Slave, c.slave.a_x);
  p.kp = axis_gains(s, "kp", p.kp[0], 0.0, 1e9);
  p.kd = axis_gains(s, "kd", p.kd[0], 0.0, 1e9);
  p.passivity_controller = s.get_bool("passivity_controller", p.passivity_controller);
  p.alpha_max = s.get_double_gt("alpha_max", p.alpha_max, 0.0, 1e9);
  p.output_limit = s.get_double_gt("output_limit_N", p.output_limit, 0.0, 1e6);
  parse_estimator(s, c.slave.estimator);
  s.finish();
  c.slave.tdpa = p;
  c.master = p;
  c.master.remote_scale = c.slave.a_x;  // the slave sends slave metres
  return c;
}

}  // namespace

NodeParts phantom_master_parts(const ExperimentConfig& cfg) {
  NodeParts parts;
  auto plant = make_phantom(ConfigNode(YAML::Clone(cfg.master.device), "master.device"));
  plant::OperatorHandParams hp;
  {
    ConfigNode op(YAML::Clone(cfg.master.world), "master.operator");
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
    op.finish();
  }
  auto hand = core::with_prefix("master.operator", [&] { return std::make_unique<plant::OperatorHand>(hp); });
  const plant::ReferenceTrajectory ref = hand->reference();
  parts.reference = [ref](double t) { return ref.sample(t).position; };
  parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(hand));
  return parts;
}

NodeParts build_mms_parts(node::Role role, const ExperimentConfig& cfg, const std::string& plant_kind, std::uint64_t seed) {
  const bool master = role == node::Role::Master;
  const NodeSettings& ns = master ? cfg.master : cfg.slave;
  const std::string dpath = std::string(to_string(role)) + ".device";
  if (master && plant_kind != "phantom") {
    throw ConfigError("master.device.plant: '" + plant_kind + "' cannot be a master here (the micromanipulation master is phantom)");
  }
  if (!master && plant_kind != "mms") {
    throw ConfigError("slave.device.plant: '" + plant_kind + "' cannot be a slave here (the micromanipulation slave is mms)");
  }
  const std::string scheme_kind = ConfigNode(YAML::Clone(cfg.scheme), "scheme").get_string("kind", "passivity");
  if (scheme_kind != "passivity" && scheme_kind != "wave" && scheme_kind != "tdpa") {
    throw ConfigError("scheme.kind: '" + scheme_kind + "' is not available for the phantom/mms setup (use passivity, wave or tdpa)");
  }
  const bool wave = scheme_kind == "wave";
  const bool tdpa = scheme_kind == "tdpa";
  if (wave && cfg.master.rate_hz != cfg.slave.rate_hz) {
    // The wave receivers budget each arriving sample as one local cycle of wave power.
    throw ConfigError("slave.rate_hz: " + core::fmt_value(cfg.slave.rate_hz) + " differs from master.rate_hz " +
                      core::fmt_value(cfg.master.rate_hz) + " (scheme wave needs one rate on both sides)");
  }
  PassivityConfig pc;
  WaveConfig wc;
  TdpaConfig tc;
  if (wave) {
    wc = parse_wave(ConfigNode(YAML::Clone(cfg.scheme), "scheme"));
  } else if (tdpa) {
    tc = core::with_prefix("scheme", [&] { return parse_tdpa(ConfigNode(YAML::Clone(cfg.scheme), "scheme")); });
  } else {
    pc = core::with_prefix("scheme", [&] { return parse_passivity(ConfigNode(YAML::Clone(cfg.scheme), "scheme")); });
  }
  NodeParts parts;
  if (master) {
    parts = phantom_master_parts(cfg);
    if (wave) {
      parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::WaveMaster>(wc.master); });
    } else if (tdpa) {
      parts.controller = core::with_prefix("scheme", [&] {
        return std::make_unique<control::TdpaController>(control::TdpaRole::Master, tc.master);
      });
    } else {
      parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::PassivityMaster>(pc.master); });
    }
    return parts;
  }
  auto plant = make_mms(ConfigNode(YAML::Clone(ns.device), dpath), seed);
  const plant::MmsParams model = plant->params();  // the model-based slave laws use the same (exact) model
  auto env = make_mms_environment(ConfigNode(YAML::Clone(ns.world), "slave.environment"));
  hw::SimDeviceParams dp;
  dp.force_from_plant = true;  // strain gauge + capacitive sensor models, faults included
  parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(env), dp);
  if (wave) {
    control::MmsWaveSlaveParams wp = wc.slave;
    wp.model = model;
    parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::MmsWaveSlave>(wp); });
  } else if (tdpa) {
    control::MmsTdpaSlaveParams tp = tc.slave;
    tp.model = model;
    parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::MmsTdpaSlave>(tp); });
  } else {
    control::PassivitySlaveParams sp = pc.slave;
    sp.model = model;
    parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::PassivitySlave>(sp); });
  }
  return parts;
}

SetupTraits mms_traits(const ExperimentConfig& cfg, const std::string& plant_kind) {
  if (plant_kind != "mms") throw ConfigError("slave.device.plant: '" + plant_kind + "' needs master.device.plant phantom");
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  SetupTraits t;
  t.scheme = s.get_string("kind", "passivity");
  const bool wave = t.scheme == "wave", tdpa = t.scheme == "tdpa";
  const double a_x = s.get_double_gt("a_x", 1.2e3, 0.0, 1e9);
  const double a_f = s.get_double_gt("a_f", wave || tdpa ? 1e4 : 1e3, 0.0, 1e9);
  const double K_e = wave || tdpa ? 1.0 : s.get_double("K_e", 10.0, 0.0, 1e9);
  t.dof = 3;
  t.position_unit = "m";
  t.force_unit = "N";
  t.slave_per_master = 1.0 / a_x;
  // passivity, eq. 29 as reconstructed: u_m = -K_e a_f f_s - R(x_m'); wave: u_m = -F_m = -a_f F_s at rest.
  t.force_master_per_slave = -K_e * a_f;
  t.master_force_column = "u";
  t.has_force = true;
  // wave: each node's energy_J is its channel-port energy in master units (wave.hpp, MmsWaveSlave);
  // tdpa: E_in in energy_J, E_out in energy_out_J (master units).
  t.tracks_energy = wave || tdpa;
  t.energy_has_out = tdpa;
  {
    ConfigNode env(YAML::Clone(cfg.slave.world), "slave.environment");
    if (env.get_string("kind", "free") == "contact") {
      plant::ContactParams cp;
      t.contact_axis = static_cast<int>(env.get_int("axis", cp.axis, 0, 2));
      t.contact_surface_m = env.get_double("surface_m", cp.surface_m, -1.0, 1.0);
      t.contact_direction = env.get_int("direction", cp.direction, -1, 1) < 0 ? -1.0 : 1.0;
      t.contact_stiffness_N_per_m = env.get_double("stiffness_N_per_m", cp.stiffness_N_per_m, -1e12, 1e12);
    }
  }
  t.divergence_bound = 150e-6;  // the MMS has 200 um of fine travel: beyond 150 um it ran away
  return t;
}

}  // namespace teleop::setup
