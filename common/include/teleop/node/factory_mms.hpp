#pragma once
// The micromanipulation setup (paper 000): PHANToM-like master, piezo MMS slave, passivity scheme.
#include "teleop/node/factory.hpp"

namespace teleop::node {

NodeParts build_mms_parts(Role role, const ExperimentConfig& cfg, const std::string& plant_kind, std::uint64_t seed);
SetupTraits mms_traits(const ExperimentConfig& cfg, const std::string& plant_kind);

}  // namespace teleop::node
