#pragma once
// Builds a node's device and controller from the experiment config (kind-specific keys), so that
// live processes, the virtual-time runner and the validator construct exactly the same objects.
#include <functional>
#include <memory>
#include <string>

#include "teleop/control/controller.hpp"
#include "teleop/hw/device.hpp"
#include "teleop/node/experiment.hpp"

namespace teleop::node {

struct NodeParts {
  std::unique_ptr<hw::Device> device;
  std::unique_ptr<control::Controller> controller;
  std::function<core::Vec3(double)> reference;  ///< operator reference (master), for logs
};

/// What metrics need to know about the setup.
struct SetupTraits {
  std::string scheme;
  int dof = 3;                       ///< axes that count for tracking
  std::string position_unit = "m";
  std::string force_unit = "N";
  double slave_per_master = 1.0;     ///< the slave should be at master position x this (a_x scaling)
  double force_master_per_slave = 1.0;  ///< master renders slave force x this (a_f)
  bool has_force = false;
  std::string master_force_column = "f";  ///< "f": sensed; "u": what the master renders (its command)
  bool tracks_energy = false;
  double divergence_bound = 1e3;     ///< |position| above this (position unit) = diverged
};

NodeParts build_parts(Role role, const ExperimentConfig& cfg);
/// The node's safety and timing parameters: watchdog from dds.deadline_ms/lease_ms and the node's
/// stale_timeout_ms; limits, alignment and hold from `<role>.safety` over the plant's defaults.
NodeParams node_params(Role role, const ExperimentConfig& cfg);
SetupTraits setup_traits(const ExperimentConfig& cfg);
/// Dry-run construction of both nodes; throws core::ConfigError naming the key.
void validate_parts(const ExperimentConfig& cfg);

}  // namespace teleop::node
