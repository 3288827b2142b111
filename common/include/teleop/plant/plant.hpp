#pragma once
// A simulated device: dynamics advanced by a fixed step. LTI parts are discretised exactly (ZOH via
// the matrix exponential), nonlinear parts by RK4 at a fixed sub-step.
#include "teleop/core/types.hpp"

namespace teleop::plant {

class Plant {
 public:
  virtual ~Plant() = default;
  /// Advance by dt_s with actuator input `u` and the external effort `external` (operator hand on a
  /// master, environment reaction on a slave), both in the plant's effort unit.
  virtual void step(const core::Command& u, const core::Vec3& external, double dt_s) = 0;
  /// What the plant's sensors report now (filtered, quantised, noisy as the plant models).
  virtual core::Measurement measure() const = 0;
  /// True state, for logs and tests (no sensor model).
  virtual core::Vec3 true_position() const = 0;
  virtual core::Vec3 true_velocity() const = 0;
  /// Number of degrees of freedom actually used (2 for SCARA, 3 otherwise).
  virtual int dof() const = 0;
};

/// The world the plant touches: an operator's hand (master) or the environment (slave).
/// Returns the external effort on the plant for its current true state at time t_s.
class Environment {
 public:
  virtual ~Environment() = default;
  virtual core::Vec3 effort(double t_s, const core::Vec3& position, const core::Vec3& velocity) = 0;
};

}  // namespace teleop::plant
