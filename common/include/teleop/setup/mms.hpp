#pragma once
// The micromanipulation setup (paper 000): PHANToM-like master, piezo MMS slave, passivity scheme.
#include <cstdint>
#include <string>

#include "teleop/setup/experiment.hpp"
#include "teleop/setup/parts.hpp"

namespace teleop::setup {

NodeParts build_mms_parts(node::Role role, const ExperimentConfig& cfg, const std::string& plant_kind, std::uint64_t seed);
SetupTraits mms_traits(const ExperimentConfig& cfg, const std::string& plant_kind);

}  // namespace teleop::setup
