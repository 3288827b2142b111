#include "teleop/setup/can.hpp"

namespace teleop::setup {

using core::ConfigError;

hw::can::CanDeviceParams parse_can_device(core::ConfigNode d, double default_effort_to_Nm) {
  hw::can::CanDeviceParams p;
  d.get_enum("kind", "can", {"can"});
  d.accept("plant");
  p.interface = d.get_string("interface", p.interface);
  p.mode = d.get_enum("mode", "cst", {"csp", "cst"}) == "csp" ? hw::can::DriveMode::Csp : hw::can::DriveMode::Cst;
  p.sync_period_ms = d.get_double("sync_period_ms", p.sync_period_ms, 0.1, 1000.0);
  p.heartbeat_ms = static_cast<int>(d.get_int("heartbeat_ms", p.heartbeat_ms, 1, 65535));
  p.heartbeat_timeout_factor = d.get_double("heartbeat_timeout_factor", p.heartbeat_timeout_factor, 1.1, 10.0);
  p.sdo_timeout_ms = d.get_double("sdo_timeout_ms", p.sdo_timeout_ms, 1.0, 10000.0);
  p.start_timeout_ms = d.get_double("start_timeout_ms", p.start_timeout_ms, 1.0, 60000.0);
  p.effort_to_Nm = d.get_double_gt("effort_to_Nm", default_effort_to_Nm, 0.0, 1e6);
  const auto nodes = d.get_node("nodes");
  if (!nodes || !nodes->IsSequence() || nodes->size() == 0) {
    throw ConfigError(d.key_path("nodes") + ": a list of drives is required, e.g. [{id: 1, joint: 0, counts_per_rad: 1000, "
                                            "rated_torque_Nm: 2}]");
  }
  for (std::size_t i = 0; i < nodes->size(); ++i) {
    core::ConfigNode n(YAML::Clone((*nodes)[i]), d.key_path("nodes[" + std::to_string(i) + "]"));
    if (!n.is_map()) throw ConfigError(n.path() + ": expected a map {id, joint, counts_per_rad, rated_torque_Nm}");
    hw::can::CanNodeConfig c;
    c.id = static_cast<int>(n.get_int("id", 0, -1000000, 1000000));  // range checked by validate(): message names 1..127
    c.joint = static_cast<int>(n.get_int("joint", static_cast<long long>(i), -1000, 1000));
    c.counts_per_rad = n.get_double("counts_per_rad", c.counts_per_rad, -1e12, 1e12);
    c.rated_torque_Nm = n.get_double("rated_torque_Nm", c.rated_torque_Nm, -1e6, 1e6);
    n.finish();
    p.nodes.push_back(c);
  }
  d.finish();
  try {
    hw::can::validate(p, d.path() + ".");
  } catch (const core::ParamError& e) {
    throw ConfigError(std::string(e.what()));
  }
  return p;
}

std::unique_ptr<hw::Device> make_can_device(const hw::can::CanDeviceParams& p, const std::string& path) {
  try {
    return std::make_unique<hw::can::CanDevice>(p);
  } catch (const core::ConfigError& e) {
    throw ConfigError(path + ".interface: " + e.what());
  } catch (const core::ParamError& e) {
    throw ConfigError(path + "." + e.key() + ": " + e.detail());
  }
}

}  // namespace teleop::setup
