#pragma once
// What a per-setup factory returns: a node's device, controller and operator reference, and what
// metrics need to know about the setup.
#include <functional>
#include <memory>
#include <string>

#include "teleop/control/controller.hpp"
#include "teleop/core/types.hpp"
#include "teleop/hw/device.hpp"

namespace teleop::setup {

struct NodeParts {
  std::unique_ptr<hw::Device> device;
  std::unique_ptr<control::Controller> controller;
  std::function<core::Vec3(double)> reference;  ///< operator reference (master), for logs
};

/// What metrics need to know about the setup.
struct SetupTraits {
  std::string scheme;
  int dof = 3;                       ///< axes that count for tracking
  std::string position_unit = "m";
  std::string force_unit = "N";
  double slave_per_master = 1.0;     ///< the slave should be at master position x this (a_x scaling)
  double force_master_per_slave = 1.0;  ///< master renders slave force x this (a_f)
  bool has_force = false;
  std::string master_force_column = "f";  ///< "f": sensed; "u": what the master renders (its command)
  bool tracks_energy = false;
  bool energy_has_out = false;       ///< energy_J is E_in; energy_out_J is logged beside it (tdpa)
  double divergence_bound = 1e3;     ///< |position| above this (position unit) = diverged
  /// Contact task (slave.environment.kind contact): axis (-1 = none), surface, direction, k_e.
  int contact_axis = -1;
  double contact_surface_m = 0.0;
  double contact_direction = 1.0;
  double contact_stiffness_N_per_m = 0.0;
};

}  // namespace teleop::setup
