#include "teleop/control/parallel_stage_slave.hpp"

#include <algorithm>
#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::control {

void validate(const ParallelStageSlaveParams& p) {
  plant::validate(p.stage);
  core::require_range("scale", p.scale, -1.0, 1.0);
  for (int a : p.master_axes) {
    if (a < 0 || a > 2) throw core::ParamError("master_axes", "entries must be 0, 1 or 2");
  }
  core::require_range("ki_per_s", p.ki_per_s, 0.0, 1e4);
}

ParallelStageSlave::ParallelStageSlave(const ParallelStageSlaveParams& p) : p_(p), g_(0.0) {
  validate(p_);
  g_ = plant::link_gain_m_per_V(p_.stage);
}

core::Command ParallelStageSlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  fault_ = nullptr;
  const auto& s = p_.stage;
  if (remote.valid) {
    const Eigen::Vector3d pose = plant::pose_from_metres(
        s, p_.scale * Eigen::Vector3d(remote.position(p_.master_axes[0]), remote.position(p_.master_axes[1]),
                                      remote.position(p_.master_axes[2])));
    if (pose.allFinite()) {
      Eigen::Vector3d dL = plant::inverse_kinematics(s, pose);
      const double lo = (s.min_V - s.bias_V) * g_, hi = (s.max_V - s.bias_V) * g_;
      const Eigen::Vector3d clamped = dL.cwiseMax(lo).cwiseMin(hi);
      if (clamped != dL) fault_ = "parallel_stage: target outside the workspace, link references clamped";
      dL_ref_ = clamped;
    }
  }
  const Eigen::Vector3d dL_meas = plant::inverse_kinematics(s, plant::pose_from_metres(s, local.position));
  const bool meas_ok = dL_meas.allFinite();
  if (!meas_ok) fault_ = "parallel_stage: non-finite measurement";
  core::Command c;
  for (int i = 0; i < 3; ++i) {
    double v = s.bias_V + (dL_ref_(i) + x_(i)) / g_;
    const bool saturated = v <= s.min_V || v >= s.max_V;
    v = std::clamp(v, s.min_V, s.max_V);
    c.effort(i) = std::isfinite(v) ? v : s.bias_V;
    if (meas_ok && std::isfinite(dt_s) && dt_s > 0.0) {
      const double e = dL_ref_(i) - dL_meas(i);
      // Anti-windup: integrate only while the output is free or the error drives it back.
      const bool pushes_out = (v >= s.max_V && e > 0) || (v <= s.min_V && e < 0);
      if (!(saturated && pushes_out)) x_(i) += p_.ki_per_s * e * dt_s;
    }
  }
  return c;
}

Outgoing ParallelStageSlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position.setZero();
  if (p_.scale != 0.0) {
    for (int i = 0; i < 3; ++i) o.position(p_.master_axes[static_cast<std::size_t>(i)]) = local.position(i) / p_.scale;
  }
  o.force = local.force;
  return o;
}

void ParallelStageSlave::reset() {
  dL_ref_.setZero();
  x_.setZero();
  fault_ = nullptr;
}

}  // namespace teleop::control
