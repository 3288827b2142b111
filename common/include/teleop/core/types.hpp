#pragma once
// Plain value types shared by devices, plants, controllers and nodes. SI units throughout:
// position in m or rad, velocity in m/s or rad/s, force in N or N*m, time in seconds (double) or
// nanoseconds (int64). Everything is a 3-vector; a 2-DOF device (SCARA) leaves the last axis at 0.
#include <Eigen/Core>
#include <cstdint>

namespace teleop::core {

using Vec3 = Eigen::Vector3d;

/// What a device reports each cycle (ros2_control "state interfaces").
struct Measurement {
  double t_s = 0.0;          ///< device time of the reading
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Vec3 force = Vec3::Zero(); ///< interaction force sensed at the tool (slave) or hand (master)
  Vec3 effort = Vec3::Zero();///< actuator effort actually applied (after limits), for logs
  /// Redundant (secondary) force sensor where the device has one (MMS capacitive sensor, SEEDS §2
  /// eq. 13); zero otherwise. Local only: not sent on the wire.
  Vec3 force_aux = Vec3::Zero();
};

/// What a controller asks of a device (ros2_control "command interfaces").
/// `effort` is the actuator input in the device's own unit (N*m, N or V: see the device's header).
struct Command {
  Vec3 effort = Vec3::Zero();
  Vec3 position_ref = Vec3::Zero();  ///< for devices in position mode (cascade loop inside the device)
  bool position_mode = false;
};

/// The newest remote sample as the controller sees it: how old it is and whether it is usable.
struct RemoteView {
  bool valid = false;
  double age_s = 0.0;        ///< now - sender stamp (one host) or hold-corrected estimate
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Vec3 force = Vec3::Zero();
  Vec3 wave = Vec3::Zero();
  double energy_J = 0.0;
  std::uint64_t seq = 0;
};

}  // namespace teleop::core
