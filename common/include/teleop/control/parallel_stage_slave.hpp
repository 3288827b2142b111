#pragma once
// Local loop of the in-parallel micromanipulator (plant/parallel_stage.hpp) under teleoperation:
//   pose_ref = (ΔZc, R α, R β) = scale · (m[axis_0], m[axis_1], m[axis_2])   (m; the measurement's
//              units, plant/parallel_stage.hpp: one scale for the three axes, as eq. 16–17
//              normalise the angles by R)
//   ΔL_ref   = inverse kinematics (eq. 17, sign of eq. 9) of pose_ref, each clamped to the link's
//              reachable range (target outside the workspace -> clamped, fault_event() says so)
//   V_i      = bias + (ΔL_ref,i + x_i)/g,   ẋ_i = ki (ΔL_ref,i − ΔL̂_i)   (feed-forward + integral)
// with ΔL̂ the strain-gauge link extensions (inverse kinematics of Measurement.position) and g the
// link gain (m/V). The integral stops while the voltage saturates (anti-windup). The paper closes
// the loop per link on the strain gauge (section IV, "prismatic joint force control"); ki = 50 /s
// crosses over at 8 Hz: the 164 Hz mode of eq. 15 peaks at ~4.8 × DC, and ki = 200 /s put the loop gain
// there at 0.9 (it rang). Non-finite inputs never reach
// the actuator (the voltage falls back to the feed-forward of the last valid reference).
#include <array>

#include "teleop/control/controller.hpp"
#include "teleop/plant/parallel_stage.hpp"

namespace teleop::control {

/// YAML: slave.controller (kind: parallel_stage_local).
struct ParallelStageSlaveParams {
  plant::ParallelStageParams stage{};
  double scale = 1e-5;                      ///< stage m per master m (0.1 m -> 1 µm, 1.8e-4 rad)
  std::array<int, 3> master_axes{0, 1, 2};  ///< master axis for ΔZc, R α, R β
  double ki_per_s = 50.0;
};

void validate(const ParallelStageSlaveParams& p);

class ParallelStageSlave : public Controller {
 public:
  explicit ParallelStageSlave(const ParallelStageSlaveParams& p);
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;
  const char* fault_event() const override { return fault_; }
  const Eigen::Vector3d& link_reference_m() const { return dL_ref_; }

 private:
  ParallelStageSlaveParams p_;
  double g_;
  Eigen::Vector3d dL_ref_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d x_ = Eigen::Vector3d::Zero();
  const char* fault_ = nullptr;
};

}  // namespace teleop::control
