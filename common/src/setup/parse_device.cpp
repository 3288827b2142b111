// <role>.device -> DeviceConfig: kind sim (one plant model per plant), can, comedi. Every key is
// read and range-checked here; what needs the built object (a plant's own parameter checks, an
// interface or a board) is checked when the factory constructs it (validate_parts' dry run).
#include <cmath>
#include <limits>
#include <numbers>

#include "teleop/setup/parse.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;

std::string path_of_rate(const ConfigNode& device) {
  // slave.device -> slave.rate_hz
  const std::string& p = device.path();
  return p.substr(0, p.rfind('.')) + ".rate_hz";
}

// Sampling the plant's fastest mode 10 times a period at least (the piezo slaves' exact ZOH and
// their sensors assume it).
void check_rate(const ConfigNode& device, double rate_hz, double fastest_mode_hz, const char* what) {
  const double min_rate = 10.0 * fastest_mode_hz;
  if (rate_hz < min_rate) {
    throw ConfigError::at(path_of_rate(device), core::fmt_value(rate_hz) + " Hz is too low for the " +
                                                    core::fmt_value(fastest_mode_hz) + " Hz mode of the " + what +
                                                    ": at least " + core::fmt_value(min_rate) + " Hz (10 samples per period)");
  }
}

plant::ScaraParams parse_scara(ConfigNode& d) {
  plant::ScaraParams p;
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
  return p;
}

plant::PhantomParams parse_phantom(ConfigNode& d) {
  const std::string model = d.get_enum("model", "omni", {"omni", "desktop"});
  plant::PhantomParams p = model == "omni" ? plant::PhantomParams::omni() : plant::PhantomParams::desktop();
  // The grasping hand moves rigidly with the stylus: its mass adds to the device's (docs/schemes.md).
  const double hand = d.get_double("hand_mass_kg", 0.3, 0.0, 10.0);
  p.mass_kg = d.get_double("mass_kg", p.mass_kg, -10.0, 10.0) + hand;
  p.damping_Ns_per_m = d.get_double("damping_Ns_per_m", p.damping_Ns_per_m, -1e3, 1e3);
  p.force_limit_N = d.get_double("force_limit_N", p.force_limit_N, -1e3, 1e3);
  return p;
}

plant::FaultKind fault_kind(ConfigNode& f) {
  const std::string k = f.get_enum("kind", "bias_jump", {"bias_jump", "stuck", "noise_burst"});
  if (k == "stuck") return plant::FaultKind::Stuck;
  if (k == "noise_burst") return plant::FaultKind::NoiseBurst;
  return plant::FaultKind::BiasJump;
}

void parse_faults(ConfigNode& d, MmsModel& m) {
  auto faults = d.get_node("faults");
  if (!faults) return;
  if (!faults->IsSequence()) d.fail("faults", "expected a list of {sensor, kind, t_s, duration_s, magnitude_N}");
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
    (sensor == "primary" ? m.primary_faults : m.secondary_faults).push_back(fs);
  }
}

MmsModel parse_mms(ConfigNode& d) {
  MmsModel m;
  plant::MmsParams& p = m.params;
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
    d.fail("dac_max_V", "value " + core::fmt_value(p.dac.max_V) + " must exceed dac_min_V = " + core::fmt_value(p.dac.min_V) +
                            " (the D/A range is empty or inverted)");
  }
  parse_faults(d, m);
  return m;
}

plant::CantileverForm parse_form(ConfigNode& n) {
  return n.get_enum("form", "reconstructed", {"reconstructed", "printed"}) == "printed" ? plant::CantileverForm::Printed
                                                                                       : plant::CantileverForm::Reconstructed;
}

CantileverModel parse_cantilever(ConfigNode& d, double rate_hz) {
  check_rate(d, rate_hz, plant::cantilever_fastest_mode_hz(plant::CantileverForm::Reconstructed), "cantilever (eq. 10)");
  CantileverModel m;
  plant::CantileverParams& p = m.params;
  p.form = parse_form(d);
  p.rate_hz = rate_hz;
  p.u_max_V = d.get_double_gt("u_max_V", p.u_max_V, 0.0, 200.0);
  p.hall.noise_mT = d.get_double("hall_noise_mT", p.hall.noise_mT, 0.0, 10.0);
  if (auto dist = d.get_node("disturbance")) {
    ConfigNode b(*dist, d.key_path("disturbance"));
    p.disturbance.coupling_yz = b.get_double("coupling_yz", p.disturbance.coupling_yz, -1.0, 1.0);
    p.disturbance.coupling_zy = b.get_double("coupling_zy", p.disturbance.coupling_zy, -1.0, 1.0);
    p.disturbance.creep_fraction = b.get_double("creep_fraction", p.disturbance.creep_fraction, -1.0, 1.0);
    p.disturbance.creep_time_constant_s = b.get_double_gt("creep_time_constant_s", p.disturbance.creep_time_constant_s, 0.0, 1e6);
    b.finish();
  }
  plant::CalibrationPattern& pat = m.calibration;
  if (auto cal = d.get_node("calibration")) {
    ConfigNode c(*cal, d.key_path("calibration"));
    pat.points_y = static_cast<int>(c.get_int("points_y", pat.points_y, 0, 1000));
    pat.points_z = static_cast<int>(c.get_int("points_z", pat.points_z, 0, 1000));
    pat.samples_per_point = static_cast<int>(c.get_int("samples_per_point", pat.samples_per_point, 0, 100000));
    pat.laser_noise_um = c.get_double("laser_noise_um", pat.laser_noise_um, 0.0, 10.0);
    c.finish();
  }
  return m;
}

plant::ParallelStageParams parse_stage(ConfigNode& d, double rate_hz) {
  check_rate(d, rate_hz, std::sqrt(2.23e7) / (2.0 * std::numbers::pi), "parallel stage's links (eq. 15)");
  plant::ParallelStageParams p;
  p.R_m = d.get_double_gt("R_m", p.R_m, 0.0, 1.0);
  p.beta_sign = d.get_enum("beta_sign", "rotation", {"rotation", "printed"}) == "printed" ? plant::BetaSign::Printed
                                                                                         : plant::BetaSign::Rotation;
  p.gauge_noise_m = d.get_double("gauge_noise_m", p.gauge_noise_m, 0.0, 1e-3);
  p.dynamics = d.get_bool("dynamics", p.dynamics);
  p.rate_hz = rate_hz;
  return p;
}

hw::daq::Reference parse_reference(ConfigNode& n) {
  const std::string r = n.get_enum("reference", "ground", {"ground", "common", "diff", "other"});
  if (r == "common") return hw::daq::Reference::Common;
  if (r == "diff") return hw::daq::Reference::Diff;
  if (r == "other") return hw::daq::Reference::Other;
  return hw::daq::Reference::Ground;
}

hw::daq::Signal parse_signal(ConfigNode& n, bool input) {
  using hw::daq::Signal;
  const std::string s = input ? n.get_enum("signal", "position", {"position", "velocity", "force", "force_aux"})
                              : n.get_enum("signal", "effort", {"effort", "position_ref"});
  if (s == "velocity") return Signal::Velocity;
  if (s == "force") return Signal::Force;
  if (s == "force_aux") return Signal::ForceAux;
  if (s == "effort") return Signal::Effort;
  if (s == "position_ref") return Signal::PositionRef;
  return Signal::Position;
}

std::vector<hw::daq::ChannelParams> parse_channels(ConfigNode& device, const std::string& key, bool input, int dof) {
  std::vector<hw::daq::ChannelParams> out;
  const auto list = device.get_node(key);
  if (!list || list->IsNull()) return out;
  if (!list->IsSequence()) device.fail(key, "expected a list of channels ({subdevice, channel, range, ...})");
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string path = device.key_path(key) + "[" + std::to_string(i) + "]";
    const YAML::Node item = (*list)[i];
    if (!item.IsMap()) throw ConfigError::at(path, "expected a map {subdevice, channel, range, ...}");
    ConfigNode n(item, path);
    hw::daq::ChannelParams c;
    c.subdevice = static_cast<unsigned>(n.get_int("subdevice", input ? 0 : 1, 0, 255));
    c.channel = static_cast<unsigned>(n.get_int("channel", 0, 0, 65535));
    c.range = static_cast<unsigned>(n.get_int("range", 0, 0, 255));
    c.reference = parse_reference(n);
    c.signal = parse_signal(n, input);
    c.axis = static_cast<unsigned>(n.get_int("axis", 0, 0, dof - 1));
    c.scale = n.get_double("scale", 1.0, -1e9, 1e9);
    c.offset = n.get_double("offset", 0.0, -1e9, 1e9);
    n.finish();
    out.push_back(c);
  }
  return out;
}

}  // namespace

PlantKind parse_plant_kind(ConfigNode& d) {
  const std::string k = d.get_enum("plant", "scara", {"scara", "phantom", "mms", "cantilever", "parallel_stage"});
  if (k == "phantom") return PlantKind::Phantom;
  if (k == "mms") return PlantKind::Mms;
  if (k == "cantilever") return PlantKind::Cantilever;
  if (k == "parallel_stage") return PlantKind::ParallelStage;
  return PlantKind::Scara;
}

DeviceConfig parse_device(ConfigNode d, PlantKind plant, double rate_hz) {
  DeviceConfig out;
  out.plant = plant;
  (void)parse_plant_kind(d);
  // Only the SCARA has real-device adapters (a DAQ card or CANopen drives); the others are models.
  const std::string kind = plant == PlantKind::Scara ? d.get_enum("kind", "sim", {"sim", "comedi", "can"})
                                                     : d.get_enum("kind", "sim", {"sim"});
  if (kind == "comedi") {
    out.device = parse_comedi_params(d, 2, {"kind", "plant"});
    return out;
  }
  if (kind == "can") {
    // The scara's schemes command motor volts: effort_to_Nm defaults to the identified motor's Kt/Ra.
    const plant::ScaraParams sp;
    auto cp = parse_can_device(d, sp.motor.torque_constant_Nm_per_A / sp.motor.resistance_ohm);
    if (cp.mode == hw::can::DriveMode::Csp) {
      d.fail("mode", "csp needs a scheme that commands positions; the scara schemes command efforts (use mode: cst)");
    }
    out.device = std::move(cp);
    return out;
  }
  SimDevice sim;
  switch (plant) {
    case PlantKind::Scara: sim.model = parse_scara(d); break;
    case PlantKind::Phantom: sim.model = parse_phantom(d); break;
    case PlantKind::Mms: sim.model = parse_mms(d); break;
    case PlantKind::Cantilever: sim.model = parse_cantilever(d, rate_hz); break;
    case PlantKind::ParallelStage: sim.model = parse_stage(d, rate_hz); break;
  }
  d.finish();
  out.device = std::move(sim);
  return out;
}

hw::can::CanDeviceParams parse_can_device(ConfigNode d, double default_effort_to_Nm) {
  hw::can::CanDeviceParams p;
  d.get_enum("kind", "can", {"can"});
  d.accept("plant");
  p.interface = d.get_string("interface", p.interface);
  p.mode = d.get_enum("mode", "cst", {"csp", "cst"}) == "csp" ? hw::can::DriveMode::Csp : hw::can::DriveMode::Cst;
  p.sync_period_ms = d.get_double("sync_period_ms", p.sync_period_ms, 0.1, 1000.0);
  p.heartbeat_ms = static_cast<int>(d.get_int("heartbeat_ms", p.heartbeat_ms, 1, 65535));
  p.heartbeat_timeout_factor = d.get_double("heartbeat_timeout_factor", p.heartbeat_timeout_factor, 1.1, 10.0);
  p.sdo_timeout_ms = d.get_double("sdo_timeout_ms", p.sdo_timeout_ms, 1.0, 10000.0);
  p.start_timeout_ms = d.get_double("start_timeout_ms", p.start_timeout_ms, 1.0, 60000.0);
  p.effort_to_Nm = d.get_double_gt("effort_to_Nm", default_effort_to_Nm, 0.0, 1e6);
  const auto nodes = d.get_node("nodes");
  if (!nodes || !nodes->IsSequence() || nodes->size() == 0) {
    d.fail("nodes", "a list of drives is required, e.g. [{id: 1, joint: 0, counts_per_rad: 1000, rated_torque_Nm: 2}]");
  }
  for (std::size_t i = 0; i < nodes->size(); ++i) {
    const std::string path = d.key_path("nodes[" + std::to_string(i) + "]");
    if (!(*nodes)[i].IsMap()) throw ConfigError::at(path, "expected a map {id, joint, counts_per_rad, rated_torque_Nm}");
    ConfigNode n((*nodes)[i], path);
    hw::can::CanNodeConfig c;
    c.id = static_cast<int>(n.get_int("id", 0, -1000000, 1000000));  // range checked by validate(): message names 1..127
    c.joint = static_cast<int>(n.get_int("joint", static_cast<long long>(i), -1000, 1000));
    c.counts_per_rad = n.get_double("counts_per_rad", c.counts_per_rad, -1e12, 1e12);
    c.rated_torque_Nm = n.get_double("rated_torque_Nm", c.rated_torque_Nm, -1e6, 1e6);
    n.finish();
    p.nodes.push_back(c);
  }
  d.finish();
  try {
    hw::can::validate(p, d.path() + ".");
  } catch (const core::ParamError& e) {
    throw ConfigError(e.key(), e.what());  // the key is already the full path (slave.device.nodes[1].id)
  }
  return p;
}

hw::daq::ComediParams parse_comedi_params(ConfigNode& device, int dof, const std::vector<std::string>& accepted) {
  for (const std::string& k : accepted) device.accept(k);
  hw::daq::ComediParams p;
  p.key = device.path();
  p.dof = dof;
  p.file = device.get_string("file", "/dev/comedi0");
  p.calibration_file = device.get_string("calibration_file", "");
  p.velocity_filter_hz = device.get_double("velocity_filter_hz", p.velocity_filter_hz, 0.0, 1e5);
  p.inputs = parse_channels(device, "inputs", true, dof);
  p.outputs = parse_channels(device, "outputs", false, dof);
  ConfigNode s = device.child("stream");
  p.stream.enabled = s.get_bool("enabled", false);
  p.stream.scan_period_s = s.get_double_gt("scan_period_s", 1e-4, 0.0, 10.0);
  p.stream.reduce = s.get_enum("reduce", "mean", {"mean", "latest"}) == "latest" ? hw::daq::StreamReduce::Latest
                                                                                 : hw::daq::StreamReduce::Mean;
  p.stream.max_stale_reads = static_cast<int>(s.get_int("max_stale_reads", 3, 0, 1000000));
  s.finish();
  device.finish();
  if (p.inputs.empty() && p.outputs.empty()) {
    device.fail("inputs", "a comedi device needs at least one input or output channel");
  }
  return p;
}

std::string_view to_string(DeviceKind k) noexcept {
  switch (k) {
    case DeviceKind::Sim: return "sim";
    case DeviceKind::Comedi: return "comedi";
    case DeviceKind::Can: return "can";
  }
  return "?";
}

std::string_view to_string(PlantKind k) noexcept {
  switch (k) {
    case PlantKind::Scara: return "scara";
    case PlantKind::Phantom: return "phantom";
    case PlantKind::Mms: return "mms";
    case PlantKind::Cantilever: return "cantilever";
    case PlantKind::ParallelStage: return "parallel_stage";
  }
  return "?";
}

}  // namespace teleop::setup
