#include "teleop/setup/piezo.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "teleop/control/hinf_cache.hpp"
#include "teleop/control/zero_controller.hpp"
#include "teleop/core/error.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/hall_sensor.hpp"
#include "teleop/plant/parallel_stage.hpp"
#include "teleop/setup/mms.hpp"

namespace teleop::setup {

plant::CantileverParams cantilever_plant_params(const ExperimentConfig& cfg, std::uint64_t seed) {
  const CantileverModel& m = std::get<CantileverModel>(std::get<SimDevice>(cfg.slave.device.device).model);
  plant::CantileverParams p = m.params;
  p.hall.seed = seed * 7 + 1;
  // Calibration at start-up (section III-B): the same sensor model, its own noise draw.
  plant::CalibrationPattern pat = m.calibration;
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
  return std::get<HinfScheme>(cfg.scheme.params).params;
}

std::string hinf_cache_dir(const ExperimentConfig& cfg) {
  if (const auto* h = std::get_if<HinfScheme>(&cfg.scheme.params); h && h->design_cache) return *h->design_cache;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/teleop";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/teleop";
  return "";
}

NodeParts build_piezo_parts(node::Role role, const ExperimentConfig& cfg, std::uint64_t seed) {
  if (role == node::Role::Master) {
    NodeParts parts = phantom_master_parts(cfg);
    parts.controller = std::make_unique<control::ZeroController>();  // unilateral: no force sensor on the slave
    return parts;
  }
  NodeParts parts;
  if (cfg.setup == SetupKind::Cantilever) {
    const plant::CantileverParams pp = cantilever_plant_params(cfg, seed);
    const control::CantileverHinfParams hp = cantilever_hinf_params(cfg);
    parts.device = std::make_unique<hw::SimDevice>(std::make_unique<plant::CantileverPlant>(pp),
                                                   std::make_unique<plant::FreeSpace>());
    parts.controller = core::with_prefix("scheme", [&] {
      return std::make_unique<control::CantileverHinfSlave>(control::make_cantilever_hinf(hp, hinf_cache_dir(cfg)));
    });
    return parts;
  }
  plant::ParallelStageParams sp = std::get<plant::ParallelStageParams>(std::get<SimDevice>(cfg.slave.device.device).model);
  sp.seed = seed;
  auto stage = core::with_prefix("slave.device", [&] { return std::make_unique<plant::ParallelStagePlant>(sp); });
  control::ParallelStageSlaveParams cp = std::get<control::ParallelStageSlaveParams>(cfg.scheme.params);
  cp.stage = stage->params();
  parts.device = std::make_unique<hw::SimDevice>(std::move(stage), std::make_unique<plant::FreeSpace>());
  parts.controller = core::with_prefix("scheme", [&] { return std::make_unique<control::ParallelStageSlave>(cp); });
  return parts;
}

SetupTraits piezo_traits(const ExperimentConfig& cfg) {
  SetupTraits t;
  t.scheme = std::string(to_string(cfg.scheme.kind));
  t.position_unit = "m";
  t.force_unit = "N";
  t.has_force = false;
  if (cfg.setup == SetupKind::Cantilever) {
    t.dof = 2;
    t.slave_per_master = cantilever_hinf_params(cfg).scale_um_per_m * 1e-6;
    t.divergence_bound = 100e-6;  // twice the ±45 µm Hall workspace
  } else {
    t.dof = 3;
    t.slave_per_master = std::get<control::ParallelStageSlaveParams>(cfg.scheme.params).scale;
    t.divergence_bound = 20e-6;   // the links span ±2.4 µm
  }
  return t;
}

HinfDesign design_cantilever_hinf(const ExperimentConfig& cfg) {
  if (cfg.setup != SetupKind::Cantilever) {
    throw core::ConfigError::at("slave.device.plant", "`design hinf` needs the cantilever setup");
  }
  const auto pp = cantilever_plant_params(cfg, cfg.seed * 1000003u + 2u);  // the slave's seed (factory.cpp)
  const auto hp = cantilever_hinf_params(cfg);
  HinfDesign d;
  auto k = core::with_prefix("scheme", [&] { return control::make_cantilever_hinf(hp, hinf_cache_dir(cfg), &d.cached); });
  d.report = control::format_hinf_report(k, pp);
  return d;
}

}  // namespace teleop::setup
