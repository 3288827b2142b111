#pragma once
// `device: {kind: can, ...}`: a node's device is CANopen CiA 402 drives on a SocketCAN bus
// (hw::can::CanDevice, docs/devices.md), with the keys
//   interface (vcan0), mode (csp | cst), sync_period_ms (1), heartbeat_ms (50),
//   heartbeat_timeout_factor (2), sdo_timeout_ms (100), start_timeout_ms (2000),
//   effort_to_Nm (N·m per unit of the scheme's effort; default given by the setup),
//   nodes: [{id, joint, counts_per_rad, rated_torque_Nm}, ...]
// plus `plant:` (the arm behind the drives: it picks the scheme and safety defaults).
#include <memory>
#include <string>

#include "teleop/core/error.hpp"
#include "teleop/hw/can/can_device.hpp"

namespace teleop::setup {

// The keys are parsed by parse_can_device (setup/parse.hpp).
/// Opens the device (ConfigError naming `<path>.interface` for a missing or non-CAN interface).
std::unique_ptr<hw::Device> make_can_device(const hw::can::CanDeviceParams& p, const std::string& path);

}  // namespace teleop::setup
