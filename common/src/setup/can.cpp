#include "teleop/setup/can.hpp"

namespace teleop::setup {

using core::ConfigError;

std::unique_ptr<hw::Device> make_can_device(const hw::can::CanDeviceParams& p, const std::string& path) {
  try {
    return std::make_unique<hw::can::CanDevice>(p);
  } catch (const core::ConfigError& e) {
    throw ConfigError::at(path + ".interface", e.what());
  } catch (const core::ParamError& e) {
    throw ConfigError::at(path + "." + e.key(), e.detail());
  }
}

}  // namespace teleop::setup
