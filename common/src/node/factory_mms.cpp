#include "teleop/node/factory_mms.hpp"

#include "teleop/core/error.hpp"

namespace teleop::node {

NodeParts build_mms_parts(Role role, const ExperimentConfig&, const std::string& plant_kind, std::uint64_t) {
  throw core::ConfigError(std::string(to_string(role)) + ".device.plant: '" + plant_kind +
                          "' is not wired into experiments yet (available: scara)");
}

SetupTraits mms_traits(const ExperimentConfig&, const std::string& plant_kind) {
  throw core::ConfigError("slave.device.plant: '" + plant_kind + "' is not wired into experiments yet (available: scara)");
}

}  // namespace teleop::node
