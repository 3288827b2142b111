#include "teleop/control/passivity.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "teleop/core/error.hpp"

namespace teleop::control {

// ---------------------------------------------------------------- master
PassivityMaster::PassivityMaster(const PassivityMasterParams& p) : p_(p) {
  core::require_nonnegative("lambda", p_.lambda);
  core::require_positive("a_f", p_.a_f);
  core::require_nonnegative("K_e", p_.K_e);
  core::require_nonnegative("damping_Ns_per_m", p_.damping_Ns_per_m);
  core::require_nonnegative("force_limit_N", p_.force_limit_N);
}

core::Command PassivityMaster::step(const core::Measurement& local, const core::RemoteView& remote, double) {
  core::Vec3 f_s = core::Vec3::Zero();
  if (remote.valid && remote.force.allFinite()) f_s = remote.force;
  core::Vec3 u = -p_.K_e * p_.a_f * f_s - p_.damping_Ns_per_m * local.velocity;  // eq. 29, 28
  if (!u.allFinite()) u.setZero();
  if (p_.force_limit_N > 0.0) {
    const double n = u.norm();
    if (n > p_.force_limit_N) u *= p_.force_limit_N / n;
  }
  last_force_ = u;
  core::Command c;
  c.effort = u;
  return c;
}

Outgoing PassivityMaster::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = local.velocity;
  o.force = last_force_;
  o.wave = p_.lambda * local.position + local.velocity;  // r_m
  return o;
}

// ---------------------------------------------------------------- estimator
namespace {
VelocityObserverParams observer_params(const plant::MmsParams& m, const MmsEstimatorParams& p) {
  VelocityObserverParams o;
  o.mass_kg = m.mass_kg;
  o.damping_Ns_per_m = m.damping_Ns_per_m();
  o.stiffness_N_per_m = m.stiffness_N_per_m();
  o.pole_rad_s = p.observer_pole_rad_s;
  o.substeps = p.observer_substeps;
  o.bias_pole_rad_s = p.observer_bias_pole_rad_s;
  return o;
}
DahlCompensatorParams comp_params(const plant::MmsParams& m, const MmsEstimatorParams& p) {
  DahlCompensatorParams c;
  c.hysteresis = m.hysteresis;
  c.stiffness_N_per_m = m.stiffness_N_per_m();
  c.deadband_mps = p.compensator_drive == DahlDrive::ObservedVelocity ? p.deadband_mps : 0.0;  // exact input path: no noise to reject
  c.enabled = m.hysteresis.enabled;  // the model runs for the observer even when not compensating
  return c;
}
const plant::MmsParams& checked(const plant::MmsParams& m) {
  plant::validate(m);
  return m;
}

RedundantForceParams sensing_params(const plant::MmsParams& m, const MmsEstimatorParams& p) {
  RedundantForceParams r = p.redundant_force;
  // The zero band is derived from the secondary's own noise: take it from the slave model.
  r.secondary_noise_N = m.secondary.noise_V * m.secondary.sensitivity_N_per_V;
  return r;
}
}  // namespace

bool MmsEstimator::in_contact(int i) const {
  if (p_.redundant_sensing) return rf_.in_contact(i);
  const double l0 = p_.redundant_force.zero_band_N;
  return std::abs(f_s_(i)) > l0;
}

MmsEstimator::MmsEstimator(const plant::MmsParams& model, const MmsEstimatorParams& p)
    : model_(checked(model)),
      p_(p),
      K_(model.stiffness_N_per_m()),
      D_(model.damping_Ns_per_m()),
      rf_(sensing_params(model, p)),
      obs_(observer_params(model, p)),
      comp_(comp_params(model, p)) {}

void MmsEstimator::reset() {
  rf_.reset();
  obs_ = VelocityObserver(obs_.params());
  comp_.reset();
  f_s_.setZero();
  fhat_prev_.setZero();
  u_prev_m_.setZero();
  have_u_ = false;
}

void MmsEstimator::restart() { obs_ = VelocityObserver(obs_.params()); }

void MmsEstimator::update(const core::Measurement& local, double dt_s) {
  const core::Vec3 fe_prev = f_s_;
  f_s_ = p_.redundant_sensing ? rf_.step(local.force, local.force_aux, dt_s) : local.force;
  if (!f_s_.allFinite()) f_s_ = fe_prev;
  const bool by_command = p_.compensator_drive == DahlDrive::Command;
  if (by_command) {
    // Replay the input path the stage saw over the last interval: the copy's state is then the
    // stage's own during that interval (what the observer's U needs).
    core::Vec3 u;
    for (int i = 0; i < 3; ++i) u(i) = input_m(local.effort(i));
    if (!have_u_) u_prev_m_ = u;  // the plant starts with its state at this input
    have_u_ = true;
    fhat_prev_ = comp_.step(dt_s > 0.0 ? core::Vec3((u - u_prev_m_) / dt_s) : core::Vec3::Zero(), dt_s);
    u_prev_m_ = u;
  }
  core::Vec3 U;
  for (int i = 0; i < 3; ++i) {
    const double fs_applied = plant::actuator_force_N(model_, local.effort(i));
    // The observer's model includes the modelled hysteresis whether or not it is compensated; the
    // contact force over the interval is the mean of its two ends (the sensors sample at ends).
    U(i) = (fs_applied + fhat_prev_(i) - 0.5 * (f_s_(i) + fe_prev(i))) / model_.mass_kg;
  }
  const core::Vec3& v = obs_.update(local.position, U, dt_s);
  if (!by_command) fhat_prev_ = comp_.step(v, dt_s);
}

double MmsEstimator::input_m(double dac_V) const {
  const double amp = std::clamp(model_.amplifier.gain * dac_V, model_.amplifier.min_V, model_.amplifier.max_V);
  return model_.stroke_m_per_V * (amp - model_.amplifier.bias_V);
}

double MmsEstimator::command_V(int axis, double force_N) const {
  if (!p_.hysteresis_compensation) return plant::dac_command_V(model_, force_N);
  if (p_.compensator_drive == DahlDrive::Command && have_u_ && p_.invert_along_step) {
    // Invert the hysteresis along the step the new command will take (no one-sample lag).
    const double u = comp_.inverse_input_m(axis, u_prev_m_(axis), force_N / K_);
    return std::clamp((model_.amplifier.bias_V + u / model_.stroke_m_per_V) / model_.amplifier.gain,
                      model_.dac.min_V, model_.dac.max_V);
  }
  return plant::dac_command_V(model_, force_N - comp_.estimate_N()(axis));
}

// ---------------------------------------------------------------- slave
PassivitySlave::PassivitySlave(const PassivitySlaveParams& p) : p_(p), est_(p.model, p.estimator) {
  core::require_nonnegative("lambda", p_.lambda);
  core::require_nonnegative("lambda_free", p_.lambda_free);
  core::require_nonnegative("lambda_ramp_s", p_.lambda_ramp_s);
  core::require_nonnegative("surface_memory_s", p_.surface_memory_s);
  core::require_positive("a_x", p_.a_x);
  core::require_nonnegative("K_s", p_.K_s);
  core::require_nonnegative("feedforward_hz", p_.feedforward_hz);
}

void PassivitySlave::reset() {
  est_.restart();
  have_ref_ = false;
  prev_valid_ = false;
  x_md_.setZero();
  v_md_.setZero();
  x_t_prev_.setZero();
  v_md_prev_.setZero();
  contact_dir_.setZero();
  retreat_ = {false, false, false};
  rdot_md_.setZero();
  s_.setZero();
  free_s_.setConstant(1e9);
}

bool PassivitySlave::take_reference(const core::RemoteView& remote, const core::Vec3& y) {
  const bool valid = remote.valid && remote.position.allFinite() && remote.velocity.allFinite();
  if (valid) {
    x_md_ = remote.position / p_.a_x;
    v_md_ = remote.velocity / p_.a_x;
    have_ref_ = true;
  } else {
    if (!have_ref_) x_md_ = y;  // never had a master: hold where we are
    have_ref_ = true;
    v_md_.setZero();
  }
  return valid;
}

double PassivitySlave::schedule_axis(int i, double y_i, double dt_s, double& x_t_i) {
  const auto u = static_cast<std::size_t>(i);
  if (est_.in_contact(i)) {
    // The surface: the slave's extreme position over this contact (it rests there; after the
    // release the detector's lag must not move the memory back with the retreating slave).
    if (free_s_(i) > 0.0) surface_hi_(i) = surface_lo_(i) = y_i;
    surface_hi_(i) = std::max(surface_hi_(i), y_i);
    surface_lo_(i) = std::min(surface_lo_(i), y_i);
    free_s_(i) = 0.0;
    // The object's side from a force clearly above the zero band (noise must not flip it).
    const double f = est_.force_N()(i), band = est_.sensing().zero_band_N(dt_s);
    if (std::abs(f) > band && band > 0.0) contact_dir_(i) = f > 0.0 ? 1.0 : -1.0;
    retreat_[u] = false;
  } else if (dt_s > 0.0) {
    // Contact just ended: a release only if the master is moving back out of the object.
    if (free_s_(i) == 0.0) retreat_[u] = contact_dir_(i) * v_md_(i) < 0.0;
    free_s_(i) += dt_s;
  }
  if (!est_.in_contact(i) && retreat_[u] && contact_dir_(i) != 0.0 && free_s_(i) < p_.surface_memory_s) {
    x_t_i = contact_dir_(i) > 0.0 ? std::min(x_md_(i), surface_hi_(i)) : std::max(x_md_(i), surface_lo_(i));
  }
  const double w = p_.lambda_free <= 0.0 ? 0.0
                   : p_.lambda_ramp_s > 0.0 ? std::min(1.0, free_s_(i) / p_.lambda_ramp_s)
                                            : (free_s_(i) > 0.0 ? 1.0 : 0.0);
  return p_.lambda + w * (std::max(p_.lambda_free, p_.lambda) - p_.lambda);
}

void PassivitySlave::update_feedforward(const core::Vec3& lam, const core::Vec3& x_t, const core::Vec3& r_md, bool valid,
                                        double dt_s) {
  if (p_.feedforward_hz > 0.0 && dt_s > 0.0 && valid && prev_valid_) {
    const double a = 1.0 - std::exp(-2.0 * std::numbers::pi * p_.feedforward_hz * dt_s);
    // d/dt of λ x_md + ẋ_md at the present λ: a change of λ itself is not a motion of the master.
    const core::Vec3 r_prev = lam.cwiseProduct(x_t_prev_) + v_md_prev_;
    rdot_md_ += a * ((r_md - r_prev) / dt_s - rdot_md_);
  } else {
    rdot_md_.setZero();  // no derivative across a gap or a (re)start: it would be a spike
  }
  x_t_prev_ = x_t;
  v_md_prev_ = v_md_;
  prev_valid_ = valid;
}

core::Command PassivitySlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  est_.update(local, dt_s);
  const core::Vec3& y = local.position;
  const core::Vec3& vh = est_.velocity();
  const bool valid = take_reference(remote, y);
  // λ per axis, scheduled on contact (header, step 5), and the position target x_t: x_md, but not
  // beyond the surface the slave last left while that memory lasts (header, step 5).
  core::Vec3 lam;
  core::Vec3 x_t = x_md_;
  for (int i = 0; i < 3; ++i) lam(i) = schedule_axis(i, y(i), dt_s, x_t(i));
  const core::Vec3 r_md = lam.cwiseProduct(x_t) + v_md_;
  update_feedforward(lam, x_t, r_md, valid, dt_s);

  const double M = p_.model.mass_kg, K = est_.K(), D = est_.D();
  r_s_ = lam.cwiseProduct(y) + vh;
  s_ = r_s_ - r_md;
  core::Command c;
  for (int i = 0; i < 3; ++i) {
    const double Fs = K * y(i) + D * vh(i) + M * (rdot_md_(i) - lam(i) * vh(i)) - p_.K_s * s_(i);
    c.effort(i) = est_.command_V(i, Fs);  // adds −F̂hs
  }
  if (!c.effort.allFinite()) {
    for (int i = 0; i < 3; ++i) c.effort(i) = local.effort(i);  // hold the last applied voltage
  }
  return c;
}

Outgoing PassivitySlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = est_.velocity();
  o.force = est_.force_N();
  o.wave = r_s_;
  return o;
}

}  // namespace teleop::control
