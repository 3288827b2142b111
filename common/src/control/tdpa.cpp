#include "teleop/control/tdpa.hpp"

#include <algorithm>
#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::control {

// ---------------------------------------------------------------- port
TdpaPort::TdpaPort(double alpha_max, bool enabled, double torque_per_effort)
    : alpha_max_(alpha_max), enabled_(enabled), c_(torque_per_effort) {
  core::require_positive("alpha_max", alpha_max);
  core::require_positive("torque_per_effort", torque_per_effort);
}

core::Vec3 TdpaPort::step(const core::Vec3& tau_in, const core::Vec3& v_in, double e_in_remote_J, double dt_s,
                          double limit) {
  const core::Vec3 v = v_in.allFinite() ? v_in : core::Vec3::Zero();
  core::Vec3 tau = tau_in.allFinite() ? tau_in : core::Vec3::Zero();
  alpha_ = 0.0;
  if (!(dt_s > 0.0)) return tau;
  const double out_W = c_ * tau.dot(v);  // power the network delivers to the local device
  const double v2 = v.squaredNorm();
  if (enabled_ && out_W > 0.0) {
    const double excess = e_out_ + out_W * dt_s - e_in_remote_J;
    if (excess > 0.0 && c_ * v2 * dt_s > 0.0) {
      alpha_ = std::min(alpha_max_, excess / (c_ * v2 * dt_s));
      tau -= alpha_ * v;
    }
  }
  // The damper is clamped with the rest of the effort; the observer books what is applied, so a
  // limit that defeats the PC shows up as E_obs < 0 rather than being hidden.
  tau = tau.cwiseMax(-limit).cwiseMin(limit);
  if (enabled_) {
    // Backstop (header): scale the power-delivering components so the output fits E_obs exactly.
    const double allowed_J = std::max(0.0, e_in_remote_J - e_out_);
    double pos_J = 0.0, neg_J = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double pj = c_ * tau(i) * v(i) * dt_s;
      (pj > 0.0 ? pos_J : neg_J) += pj;
    }
    if (pos_J + neg_J > allowed_J && pos_J > 0.0) {
      beta_ = std::clamp((allowed_J - neg_J) / pos_J, 0.0, 1.0);
      for (int i = 0; i < 3; ++i) {
        if (tau(i) * v(i) > 0.0) tau(i) *= beta_;
      }
    }
  }
  if (alpha_ > 0.0 || beta_ < 1.0) e_diss_ += (out_W - c_ * tau.dot(v)) * dt_s;  // what the PC took
  const double p_out = c_ * tau.dot(v) * dt_s;
  if (p_out > 0.0) {
    e_out_ += p_out;
  } else {
    e_in_ -= p_out;
  }
  e_obs_ = e_in_remote_J - e_out_;
  return tau;
}

// ---------------------------------------------------------------- controller
namespace {
const TdpaParams& checked(const TdpaParams& p) {
  for (int i = 0; i < 3; ++i) {
    core::require_range("kp", p.kp[i], 0.0, 1e9);
    core::require_range("kd", p.kd[i], 0.0, 1e9);
  }
  core::require_range("force_gain", p.force_gain, 0.0, 1e9);
  core::require_positive("output_limit", p.output_limit);
  core::require_positive("remote_scale", p.remote_scale);
  return p;
}
}  // namespace

TdpaController::TdpaController(TdpaRole role, const TdpaParams& p)
    : role_(role), p_(checked(p)), port_(p.alpha_max, p.passivity_controller, p.torque_per_effort) {}

core::Command TdpaController::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  const bool valid = remote.valid && remote.position.allFinite() && remote.velocity.allFinite() &&
                     remote.force.allFinite() && std::isfinite(remote.energy_J);
  if (valid) e_in_remote_J_ = std::max(e_in_remote_J_, remote.energy_J);  // cumulative: never decreases
  const core::Vec3 x = local.position.allFinite() ? local.position : core::Vec3::Zero();
  const core::Vec3 v = local.velocity.allFinite() ? local.velocity : core::Vec3::Zero();
  core::Vec3 tau = core::Vec3::Zero();
  if (valid) {
    if (p_.coupling == TdpaCoupling::PositionForce && role_ == TdpaRole::Master) {
      tau = -p_.force_gain * remote.force;  // the slave's coupling effort, reflected
    } else {
      tau = p_.kp.cwiseProduct(p_.remote_scale * remote.position - x) +
            p_.kd.cwiseProduct(p_.remote_scale * remote.velocity - v);
    }
  }
  tau = tau.cwiseMax(-p_.output_limit).cwiseMin(p_.output_limit);
  tau = port_.step(tau, v, e_in_remote_J_, dt_s, p_.output_limit);
  tau_ = tau;
  core::Command c;
  c.effort = tau;
  return c;
}

Outgoing TdpaController::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = local.velocity;
  o.force = tau_;
  o.energy_J = port_.energy_in_J();
  o.energy_out_J = port_.energy_out_J();
  return o;
}

// ---------------------------------------------------------------- MMS
TdpaParams mms_tdpa_params(TdpaRole role, double a_x) {
  TdpaParams p;
  p.coupling = TdpaCoupling::PositionPosition;
  p.kp = core::Vec3::Constant(300.0);
  p.kd = core::Vec3::Constant(10.0);
  p.alpha_max = 200.0;
  // 3.3 N / √3 per axis: the Omni's 3.3 N limit is on the norm, so the device never scales the
  // force down behind the observer's back (it books the effort it commands).
  p.output_limit = 1.9;
  p.torque_per_effort = 1.0;
  p.remote_scale = role == TdpaRole::Master ? a_x : 1.0;
  return p;
}

namespace {
const MmsTdpaSlaveParams& checked(const MmsTdpaSlaveParams& p) {
  core::require_positive("a_x", p.a_x);
  core::require_positive("a_f", p.a_f);
  return p;
}
}  // namespace

MmsTdpaSlave::MmsTdpaSlave(const MmsTdpaSlaveParams& p)
    : p_(checked(p)), tdpa_(TdpaRole::Slave, p.tdpa), est_(p.model, p.estimator) {}

core::Command MmsTdpaSlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  est_.update(local, dt_s);
  const core::Vec3& y = local.position;
  const core::Vec3& vh = est_.velocity();
  core::Measurement m = local;  // the port in master units
  m.position = p_.a_x * y;
  m.velocity = p_.a_x * vh;
  const core::Vec3 f_s = tdpa_.step(m, remote, dt_s).effort / p_.a_f;
  const double K = est_.K(), D = est_.D();
  core::Command c;
  for (int i = 0; i < 3; ++i) c.effort(i) = est_.command_V(i, K * y(i) + D * vh(i) + f_s(i));
  if (!c.effort.allFinite()) {
    for (int i = 0; i < 3; ++i) c.effort(i) = local.effort(i);  // hold the last applied voltage
  }
  return c;
}

Outgoing MmsTdpaSlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = est_.velocity();
  o.force = est_.force_N();
  const Outgoing t = tdpa_.outgoing(local);
  o.energy_J = t.energy_J;
  o.energy_out_J = t.energy_out_J;
  return o;
}

}  // namespace teleop::control
