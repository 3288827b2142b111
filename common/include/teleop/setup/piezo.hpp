#pragma once
// The piezo setups: PHANToM master -> 2-DOF piezocantilever under H∞ control with Hall-sensor
// feedback (Escareno et al.; plant/cantilever.hpp, control/cantilever_hinf.hpp), and PHANToM master
// -> 3-DOF in-parallel micromanipulator with a local link loop (Lee & Arjunan;
// plant/parallel_stage.hpp, control/parallel_stage_slave.hpp). Unilateral: the slaves have no
// force sensor, the master renders nothing (ZeroController). The slave runs at its own rate
// (10 kHz in the examples) under a 1 kHz master. docs/piezo.md.
#include <cstdint>
#include <string>

#include "teleop/control/cantilever_hinf.hpp"
#include "teleop/control/parallel_stage_slave.hpp"
#include "teleop/plant/cantilever.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/setup/parts.hpp"

namespace teleop::setup {

NodeParts build_piezo_parts(node::Role role, const ExperimentConfig& cfg, std::uint64_t seed);
SetupTraits piezo_traits(const ExperimentConfig& cfg);

/// slave.device (plant: cantilever) with the Hall estimator calibrated at start-up (the pattern of
/// slave.device.calibration, seeded from `seed`). Throws core::ConfigError naming the key.
plant::CantileverParams cantilever_plant_params(const ExperimentConfig& cfg, std::uint64_t seed);
/// The cantilever's H∞ scheme (scheme.kind: hinf) at slave.rate_hz (cfg.setup must be Cantilever).
control::CantileverHinfParams cantilever_hinf_params(const ExperimentConfig& cfg);
/// The design cache directory: scheme.design_cache, else $XDG_CACHE_HOME/teleop, else
/// $HOME/.cache/teleop ("" = no cache).
std::string hinf_cache_dir(const ExperimentConfig& cfg);

/// `teleop design hinf`: the cantilever's H∞ controllers for cfg, synthesised or loaded from the
/// design cache, and their report (γ, order, poles, step figures; control::format_hinf_report).
/// Throws core::ConfigError when cfg is not the cantilever setup.
struct HinfDesign {
  std::string report;
  bool cached = false;  ///< loaded from the design cache
};
HinfDesign design_cantilever_hinf(const ExperimentConfig& cfg);

}  // namespace teleop::setup
