#pragma once
// A control scheme: one step per cycle from the local measurement and the newest remote view.
#include "teleop/core/types.hpp"

namespace teleop::control {

/// What a controller wants to put on the wire besides position/velocity/force (wave variables,
/// energy bookkeeping). Filled by step(); the node copies it into the outgoing sample.
struct Outgoing {
  core::Vec3 position = core::Vec3::Zero();  ///< position to send (may be scaled)
  core::Vec3 velocity = core::Vec3::Zero();
  core::Vec3 force = core::Vec3::Zero();
  core::Vec3 wave = core::Vec3::Zero();
  double energy_J = 0.0;
  /// Schemes with a passivity observer (tdpa): E_out, the energy the network delivered to this
  /// port (J, cumulative); with energy_J = E_in the node can report the channel's net energy
  /// E_in,m + E_in,s − E_out,m − E_out,s. 0 for the others.
  double energy_out_J = 0.0;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) = 0;
  /// What to transmit this cycle; default: the local measurement unchanged.
  virtual Outgoing outgoing(const core::Measurement& local) const {
    Outgoing o;
    o.position = local.position;
    o.velocity = local.velocity;
    o.force = local.force;
    return o;
  }
  /// Back to the initial state (integrators, filters), e.g. on re-engagement.
  virtual void reset() {}
  /// A fault the scheme detected during the last step (e.g. a force sensor switched over), as a
  /// static string; nullptr when none. The node logs it as a fault event.
  virtual const char* fault_event() const { return nullptr; }
};

}  // namespace teleop::control
