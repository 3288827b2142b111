#pragma once
// Builds a node's device and controller from the experiment config (kind-specific keys), so that
// live processes, the virtual-time runner and the validator construct exactly the same objects.
#include <functional>
#include <memory>
#include <string>

#include "teleop/setup/experiment.hpp"
#include "teleop/setup/parts.hpp"

namespace teleop::setup {

NodeParts build_parts(node::Role role, const ExperimentConfig& cfg);
/// The node's safety and timing parameters: watchdog from dds.deadline_ms/lease_ms and the node's
/// stale_timeout_ms; limits, alignment and hold from `<role>.safety` over the plant's defaults.
node::NodeParams node_params(node::Role role, const ExperimentConfig& cfg);
SetupTraits setup_traits(const ExperimentConfig& cfg);
/// Dry-run construction of both nodes; throws core::ConfigError naming the key.
void validate_parts(const ExperimentConfig& cfg);

}  // namespace teleop::setup
