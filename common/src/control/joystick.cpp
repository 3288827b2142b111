#include "teleop/control/joystick.hpp"

#include "teleop/core/error.hpp"

namespace teleop::control {

JoystickController::JoystickController(const JoystickParams& p) : p_(p), est_(p.model, p.estimator) {
  core::require_positive("scale", p_.scale);
  core::require_range("kp", p_.kp, 0.0, 100.0);
}

void JoystickController::reset() {
  est_.reset();
  x_ref_.setZero();
}

core::Command JoystickController::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  est_.update(local, dt_s);
  if (remote.valid && remote.position.allFinite()) x_ref_ = p_.scale * remote.position;
  const double K = est_.K();
  core::Command c;
  for (int i = 0; i < 3; ++i) {
    const double Fs = K * x_ref_(i) + p_.kp * K * (x_ref_(i) - local.position(i));
    c.effort(i) = est_.command_V(i, Fs);
  }
  return c;
}

Outgoing JoystickController::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = est_.velocity();
  o.force = est_.force_N();
  return o;
}

}  // namespace teleop::control
