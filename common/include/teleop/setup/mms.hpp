#pragma once
// The micromanipulation setup (paper 000): PHANToM-like master, piezo MMS slave, passivity scheme.
#include <cstdint>
#include <string>

#include "teleop/setup/experiment.hpp"
#include "teleop/setup/parts.hpp"

namespace teleop::setup {

/// The PHANToM master's device (plant + operator hand from master.device / master.operator) and its
/// reference; no controller (the scheme sets it). Shared with the piezo setups (setup/piezo.hpp).
NodeParts phantom_master_parts(const ExperimentConfig& cfg);
NodeParts build_mms_parts(node::Role role, const ExperimentConfig& cfg, std::uint64_t seed);
SetupTraits mms_traits(const ExperimentConfig& cfg);

}  // namespace teleop::setup
