#include "teleop/setup/piezo.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "teleop/control/hinf_cache.hpp"
#include "teleop/control/zero_controller.hpp"
#include "teleop/core/config.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/hall_sensor.hpp"
#include "teleop/plant/parallel_stage.hpp"
#include "teleop/setup/mms.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;

void check_rate(const ExperimentConfig& cfg, double fastest_mode_hz, const char* what) {
  const double min_rate = 10.0 * fastest_mode_hz;
  if (cfg.slave.rate_hz < min_rate) {
    throw ConfigError("slave.rate_hz: " + core::fmt_value(cfg.slave.rate_hz) + " Hz is too low for the " +
                      core::fmt_value(fastest_mode_hz) + " Hz mode of the " + what + ": at least " +
                      core::fmt_value(min_rate) + " Hz (10 samples per period)");
  }
}

plant::CantileverForm parse_form(ConfigNode& n, const std::string& key) {
  return n.get_enum(key, "reconstructed", {"reconstructed", "printed"}) == "printed" ? plant::CantileverForm::Printed
                                                                                      : plant::CantileverForm::Reconstructed;
}

void parse_weights(ConfigNode w, control::MixedSensitivityWeights& out) {
  out.form = w.get_enum("form", "reconstructed", {"reconstructed", "printed"}) == "printed" ? control::WeightForm::Printed
                                                                                           : control::WeightForm::Reconstructed;
  out.tr_s = w.get_double_gt("tr_s", out.tr_s, 0.0, 1e3);
  out.eps = w.get_double_gt("eps", out.eps, 0.0, 10.0);
  out.k = w.get_double_gt("k", out.k, 0.0, 1e6);
  out.tr_b_s = w.get_double_gt("tr_b_s", out.tr_b_s, 0.0, 1e3);
  out.eps_b = w.get_double_gt("eps_b", out.eps_b, 0.0, 10.0);
  out.k_b = w.get_double_gt("k_b", out.k_b, 0.0, 1e6);
  out.delta_max_um = w.get_double_gt("delta_max_um", out.delta_max_um, 0.0, 1e6);
  out.u_max_V = w.get_double_gt("u_max_V", out.u_max_V, 0.0, 1e6);
  w.finish();
}

std::unique_ptr<plant::ParallelStagePlant> make_stage(ConfigNode d, double rate_hz, std::uint64_t seed) {
  d.get_enum("kind", "sim", {"sim"});
  d.get_string("plant", "parallel_stage");
  plant::ParallelStageParams p;
  p.R_m = d.get_double_gt("R_m", p.R_m, 0.0, 1.0);
  p.beta_sign = d.get_enum("beta_sign", "rotation", {"rotation", "printed"}) == "printed" ? plant::BetaSign::Printed
                                                                                         : plant::BetaSign::Rotation;
  p.gauge_noise_m = d.get_double("gauge_noise_m", p.gauge_noise_m, 0.0, 1e-3);
  p.dynamics = d.get_bool("dynamics", p.dynamics);
  p.rate_hz = rate_hz;
  p.seed = seed;
  d.finish();
  return core::with_prefix(d.path(), [&] { return std::make_unique<plant::ParallelStagePlant>(p); });
}

control::ParallelStageSlaveParams stage_scheme(const ExperimentConfig& cfg, const plant::ParallelStageParams& stage) {
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  s.get_enum("kind", "local_position", {"local_position"});
  control::ParallelStageSlaveParams p;
  p.stage = stage;
  p.scale = s.get_double_gt("scale", p.scale, 0.0, 1.0);
  p.ki_per_s = s.get_double("ki_per_s", p.ki_per_s, 0.0, 1e4);
  s.finish();
  return p;
}

}  // namespace

bool is_piezo_plant(const std::string& k) { return k == "cantilever" || k == "parallel_stage"; }

plant::CantileverParams cantilever_plant_params(const ExperimentConfig& cfg, std::uint64_t seed) {
  check_rate(cfg, plant::cantilever_fastest_mode_hz(plant::CantileverForm::Reconstructed), "cantilever (eq. 10)");
  ConfigNode d(YAML::Clone(cfg.slave.device), "slave.device");
  d.get_enum("kind", "sim", {"sim"});
  d.get_string("plant", "cantilever");
  plant::CantileverParams p;
  p.form = parse_form(d, "form");
  p.rate_hz = cfg.slave.rate_hz;
  p.u_max_V = d.get_double_gt("u_max_V", p.u_max_V, 0.0, 200.0);
  p.hall.noise_mT = d.get_double("hall_noise_mT", p.hall.noise_mT, 0.0, 10.0);
  p.hall.seed = seed * 7 + 1;
  if (auto dist = d.get_node("disturbance")) {
    ConfigNode b(*dist, d.key_path("disturbance"));
    p.disturbance.coupling_yz = b.get_double("coupling_yz", p.disturbance.coupling_yz, -1.0, 1.0);
    p.disturbance.coupling_zy = b.get_double("coupling_zy", p.disturbance.coupling_zy, -1.0, 1.0);
    p.disturbance.creep_fraction = b.get_double("creep_fraction", p.disturbance.creep_fraction, -1.0, 1.0);
    p.disturbance.creep_time_constant_s = b.get_double_gt("creep_time_constant_s", p.disturbance.creep_time_constant_s, 0.0, 1e6);
    b.finish();
  }
  plant::CalibrationPattern pat;
  if (auto cal = d.get_node("calibration")) {
    ConfigNode c(*cal, d.key_path("calibration"));
    pat.points_y = static_cast<int>(c.get_int("points_y", pat.points_y, 0, 1000));
    pat.points_z = static_cast<int>(c.get_int("points_z", pat.points_z, 0, 1000));
    pat.samples_per_point = static_cast<int>(c.get_int("samples_per_point", pat.samples_per_point, 0, 100000));
    pat.laser_noise_um = c.get_double("laser_noise_um", pat.laser_noise_um, 0.0, 10.0);
    c.finish();
  }
  d.finish();
  // Calibration at start-up (section III-B): the same sensor model, its own noise draw.
  pat.seed = seed * 7 + 2;
  plant::HallSensorParams hs = p.hall;
  hs.seed = seed * 7 + 3;
  plant::HallSensor cal_sensor(hs);
  const plant::CalibrationResult r = core::with_prefix("slave.device.calibration", [&] {
    return plant::fit_hall(plant::collect_calibration(cal_sensor, pat), p.workspace);
  });
  p.estimator = r.coefficients;
  core::with_prefix("slave.device", [&] { plant::validate(p); return 0; });
  return p;
}

control::CantileverHinfParams cantilever_hinf_params(const ExperimentConfig& cfg) {
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  s.get_enum("kind", "hinf", {"hinf"});
  control::CantileverHinfParams p;
  ConfigNode dev(YAML::Clone(cfg.slave.device), "slave.device");
  p.model = parse_form(dev, "form");  // design for the model the plant runs
  p.rate_hz = cfg.slave.rate_hz;
  p.scale_um_per_m = s.get_double("scale_um_per_m", p.scale_um_per_m, -1e9, 1e9);
  p.ref_limit_y_um = s.get_double_gt("ref_limit_y_um", p.ref_limit_y_um, 0.0, 1e3);
  p.ref_limit_z_um = s.get_double_gt("ref_limit_z_um", p.ref_limit_z_um, 0.0, 1e3);
  if (auto w = s.get_node("weights_y")) parse_weights(ConfigNode(*w, s.key_path("weights_y")), p.weights_y);
  if (auto w = s.get_node("weights_z")) parse_weights(ConfigNode(*w, s.key_path("weights_z")), p.weights_z);
  if (auto syn = s.get_node("synthesis")) {
    ConfigNode n(*syn, s.key_path("synthesis"));
    p.synthesis.gamma_max = n.get_double_gt("gamma_max", p.synthesis.gamma_max, 0.0, 1e12);
    p.synthesis.rel_tol = n.get_double_gt("rel_tol", p.synthesis.rel_tol, 0.0, 0.5);
    p.synthesis.backoff = n.get_double("backoff", p.synthesis.backoff, 0.0, 1.0);
    n.finish();
  }
  s.accept("design_cache");
  s.finish();
  core::with_prefix("scheme", [&] { control::validate(p); return 0; });
  return p;
}

std::string hinf_cache_dir(const ExperimentConfig& cfg) {
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  if (s.has("design_cache")) return s.get_string("design_cache", "");
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/teleop";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/teleop";
  return "";
}

NodeParts build_piezo_parts(node::Role role, const ExperimentConfig& cfg, const std::string& slave_kind, std::uint64_t seed) {
  const std::string scheme_kind = ConfigNode(YAML::Clone(cfg.scheme), "scheme").get_string("kind", "");
  const std::string want = slave_kind == "cantilever" ? "hinf" : "local_position";
  if (scheme_kind != want) {
    throw ConfigError("scheme.kind: '" + scheme_kind + "' is not available for the phantom/" + slave_kind + " setup (use " +
                      want + ")");
  }
  if (role == node::Role::Master) {
    NodeParts parts = phantom_master_parts(cfg);
    parts.controller = std::make_unique<control::ZeroController>();  // unilateral: no force sensor on the slave
    return parts;
  }
  NodeParts parts;
  if (slave_kind == "cantilever") {
    const plant::CantileverParams pp = cantilever_plant_params(cfg, seed);
    const control::CantileverHinfParams hp = cantilever_hinf_params(cfg);
    parts.device = std::make_unique<hw::SimDevice>(std::make_unique<plant::CantileverPlant>(pp),
                                                   std::make_unique<plant::FreeSpace>());
    parts.controller = core::with_prefix("scheme", [&] {
      return std::make_unique<control::CantileverHinfSlave>(control::make_cantilever_hinf(hp, hinf_cache_dir(cfg)));
    });
    return parts;
  }
  check_rate(cfg, std::sqrt(2.23e7) / (2.0 * std::numbers::pi), "parallel stage's links (eq. 15)");
  auto stage = make_stage(ConfigNode(YAML::Clone(cfg.slave.device), "slave.device"), cfg.slave.rate_hz, seed);
  const control::ParallelStageSlaveParams sp = stage_scheme(cfg, stage->params());
  parts.device = std::make_unique<hw::SimDevice>(std::move(stage), std::make_unique<plant::FreeSpace>());
  parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::ParallelStageSlave>(sp); });
  return parts;
}

SetupTraits piezo_traits(const ExperimentConfig& cfg, const std::string& slave_kind) {
  ConfigNode s(YAML::Clone(cfg.scheme), "scheme");
  SetupTraits t;
  t.scheme = s.get_string("kind", "");
  t.position_unit = "m";
  t.force_unit = "N";
  t.has_force = false;
  if (slave_kind == "cantilever") {
    t.dof = 2;
    t.slave_per_master = s.get_double("scale_um_per_m", control::CantileverHinfParams{}.scale_um_per_m, -1e9, 1e9) * 1e-6;
    t.divergence_bound = 100e-6;  // twice the ±45 µm Hall workspace
  } else {
    t.dof = 3;
    t.slave_per_master = s.get_double_gt("scale", control::ParallelStageSlaveParams{}.scale, 0.0, 1.0);
    t.divergence_bound = 20e-6;   // the links span ±2.4 µm
  }
  return t;
}

}  // namespace teleop::setup
