#pragma once
// Local joystick mode of the MMS (Cahyadi & Yamamoto 2008, §2.2, §4.1, fig. 9, 11–12): "simple
// position control with proper scaling", scaling factor 25e-3; "the control signal is proportional
// to the joystick displacement". Implemented as voltage steering through the inverse of the static
// actuator map, with the observer-driven Dahl compensation of §4.1 and an optional proportional
// correction on the measured position:
//     x_ref = scale · x_joy                                  (scale = 25e-3: 4 mm of stick -> 100 µm)
//     Fs    = K x_ref + kp · K (x_ref − y) − F̂hs,   v = dac_command_V(Fs)
// kp = 0 (default) is the paper's open-loop voltage steering (fig. 11–12); the stick deflection
// comes in RemoteView.position (m) — the node feeds the local joystick there instead of the master.
// With the remote invalid the reference freezes at its last value.
#include "teleop/control/controller.hpp"
#include "teleop/control/passivity.hpp"

namespace teleop::control {

/// YAML: scheme: {kind: joystick, scale, kp, estimator: {...}}
struct JoystickParams {
  double scale = 25e-3;
  double kp = 0.0;  ///< dimensionless proportional gain on the position error (0 = voltage steering)
  MmsEstimatorParams estimator{};
  plant::MmsParams model{};
};

class JoystickController : public Controller {
 public:
  explicit JoystickController(const JoystickParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;
  const core::Vec3& reference_m() const { return x_ref_; }
  const MmsEstimator& estimator() const { return est_; }

 private:
  JoystickParams p_;
  MmsEstimator est_;
  core::Vec3 x_ref_ = core::Vec3::Zero();
};

}  // namespace teleop::control
