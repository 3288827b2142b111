#pragma once
// The parser side of the typed sections (setup/sections.hpp): each key of a device, operator,
// environment, safety or scheme section is read and range-checked here, in one place, and errors
// name the key path (core::ConfigError; setup::load_experiment adds FILE:LINE). Used by
// parse_experiment (setup/experiment.cpp); the factories never see YAML.
#include <filesystem>
#include <string>
#include <vector>

#include "teleop/core/config.hpp"
#include "teleop/node/node.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/setup/sections.hpp"

namespace teleop::setup {

/// Parses and validates; throws core::ConfigError (exit 2) naming the key, the value and the range.
ExperimentConfig parse_experiment(const YAML::Node& root);
/// Makes the file paths of a config (master.operator.trace, dds.security.dir, dds.config_file, the
/// devices' calibration_file) absolute against `base` (the directory of the file they were written in).
void absolutize_paths(YAML::Node& root, const std::filesystem::path& base);

/// A ConfigDraft (experiment.hpp) holding a deep copy of `root`.
ConfigDraft make_draft(const YAML::Node& root);

/// `device.plant` and `device.kind` only (the pairing of the two nodes is checked before the rest).
PlantKind parse_plant_kind(core::ConfigNode& device);
/// A node's whole device section; `rate_hz` is the node's (the piezo plants need it).
DeviceConfig parse_device(core::ConfigNode device, PlantKind plant, double rate_hz);

/// `device: {kind: can}` (ConfigError naming e.g. `slave.device.nodes[1].id`); plant accepted.
hw::can::CanDeviceParams parse_can_device(core::ConfigNode d, double default_effort_to_Nm);
/// `device: {kind: comedi}` -> hw::daq::ComediParams (examples/scara_daq.yaml, docs/daq.md):
///   file: /dev/comedi0, calibration_file: "" (default: the board's own calibration if present),
///   velocity_filter_hz: 10 (velocity estimate of position-only axes; 0: none),
///   inputs:  [{subdevice: 0, channel: 0, range: 0, reference: ground, signal: position, axis: 0, scale: 1, offset: 0}]
///   outputs: [{subdevice: 1, channel: 0, range: 0, reference: ground, signal: effort, axis: 0, scale: 1, offset: 0}]
///   stream: {enabled: false, scan_period_s: 0.0001, reduce: mean, max_stale_reads: 3}
/// Checks that need the board happen in ComediDevice's constructor. Keys the caller reads itself
/// (kind, plant, ...) are passed as `accepted`.
hw::daq::ComediParams parse_comedi_params(core::ConfigNode& device, int dof,
                                          const std::vector<std::string>& accepted = {"kind"});

/// master.operator for the master's plant (scara: rad keys; phantom: m keys).
plant::OperatorHandParams parse_operator(core::ConfigNode op, PlantKind master_plant);
/// slave.environment for the slave's plant (scara: free | wall | contact; mms: free | contact).
EnvironmentConfig parse_environment(core::ConfigNode env, PlantKind slave_plant);
/// <role>.safety; `network_enabled` sets the default of use_dds_deadline.
SafetyConfig parse_safety(core::ConfigNode s, bool network_enabled);

/// What the scheme section needs to know of the rest of the config.
struct SchemeContext {
  SetupKind setup = SetupKind::Scara;
  double master_rate_hz = 1000.0, slave_rate_hz = 1000.0;
  plant::CantileverForm slave_form = plant::CantileverForm::Reconstructed;  ///< the H∞ design's model
};
/// The scheme for the setup; a kind the setup does not have names scheme.kind.
SchemeConfig parse_scheme(core::ConfigNode s, const SchemeContext& ctx);

}  // namespace teleop::setup
