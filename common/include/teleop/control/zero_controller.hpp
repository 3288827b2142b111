#pragma once
// Commands nothing: the master side of a unilateral scheme (renders no force).
#include "teleop/control/controller.hpp"

namespace teleop::control {

class ZeroController : public Controller {
 public:
  core::Command step(const core::Measurement&, const core::RemoteView&, double) override { return {}; }
};

}  // namespace teleop::control
