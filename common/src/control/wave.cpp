#include "teleop/control/wave.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "teleop/core/error.hpp"

namespace teleop::control {

namespace {
void validate(const WaveParams& p) {
  for (int i = 0; i < 3; ++i) {
    core::require_range("b", p.b[i], 1e-9, 1e9);
    core::require_range("kp", p.kp[i], 0.0, 1e9);
    core::require_range("kd", p.kd[i], 0.0, 1e9);
  }
  core::require_range("filter_hz", p.filter_hz, 0.0, 1e6);
  core::require_range("drift_gain_per_s", p.drift_gain_per_s, 0.0, 1e6);
  core::require_positive("output_limit", p.output_limit);
  core::require_positive("torque_per_effort", p.torque_per_effort);
}

core::Vec3 clamp(const core::Vec3& v, double lim) { return v.cwiseMax(-lim).cwiseMin(lim); }

// Power of a port from its two waves, (a² − b²)/2 summed over the axes, in effort·velocity units.
double wave_power(const core::Vec3& in, const core::Vec3& out) { return 0.5 * (in.squaredNorm() - out.squaredNorm()); }
}  // namespace

// ---------------------------------------------------------------- receiver
WaveReceiver::WaveReceiver(double filter_hz) : filter_hz_(filter_hz) {
  core::require_range("filter_hz", filter_hz, 0.0, 1e6);
}

void WaveReceiver::reset() {
  y_.setZero();
  reservoir_.setZero();
}

core::Vec3 WaveReceiver::step(const core::Vec3& raw_in, bool fresh, const core::Vec3& correction, double dt_s) {
  const core::Vec3 raw = raw_in.allFinite() ? raw_in : core::Vec3::Zero();
  if (!(dt_s > 0.0)) return core::Vec3::Zero();
  // Only a new sample brings energy: a held one re-used would create it (wave power is a square).
  if (fresh) reservoir_ += 0.5 * dt_s * raw.cwiseProduct(raw);
  if (filter_hz_ > 0.0) {
    const double a = 1.0 - std::exp(-2.0 * std::numbers::pi * filter_hz_ * dt_s);  // |H| <= 1
    y_ += a * (raw - y_);
  } else {
    y_ = raw;
  }
  core::Vec3 w = y_ + (correction.allFinite() ? correction : core::Vec3::Zero());
  for (int i = 0; i < 3; ++i) {
    // |w| <= sqrt(2 R / dt): the cycle may spend at most what is in the budget.
    const double cap = std::sqrt(std::max(0.0, 2.0 * reservoir_[i] / dt_s));
    w[i] = std::clamp(w[i], -cap, cap);
    reservoir_[i] = std::max(0.0, reservoir_[i] - 0.5 * dt_s * w[i] * w[i]);
  }
  return w;
}

// ---------------------------------------------------------------- master
WaveMaster::WaveMaster(const WaveParams& p) : p_(p), rx_(0.0) {
  validate(p_);
  rx_ = WaveReceiver(p_.filter_hz);
}

void WaveMaster::reset() {
  rx_.reset();
  u_.setZero();
  v_used_.setZero();
  f_.setZero();
  // energy_J_ is cumulative over the run (the peer and the metrics sum it); a re-engagement keeps it.
}

core::Command WaveMaster::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  const bool valid = remote.valid && remote.wave.allFinite();
  const bool fresh = valid && remote.seq != last_seq_;
  if (valid) last_seq_ = remote.seq;
  v_used_ = rx_.step(valid ? remote.wave : core::Vec3::Zero(), fresh, core::Vec3::Zero(), dt_s);
  const core::Vec3 xd = local.velocity.allFinite() ? local.velocity : core::Vec3::Zero();
  const core::Vec3 s2b = (2.0 * p_.b).cwiseSqrt();
  f_ = p_.b.cwiseProduct(xd) + s2b.cwiseProduct(v_used_);  // F_m = b ẋ_m + sqrt(2b) v_m
  u_ = s2b.cwiseProduct(xd) + v_used_;                      // u_m = sqrt(2b) ẋ_m + v_m
  energy_J_ += p_.torque_per_effort * wave_power(u_, v_used_) * dt_s;  // P_m = F_m ẋ_m
  core::Command c;
  c.effort = clamp(-f_, p_.output_limit);  // the channel pushes back on the master with −F_m
  return c;
}

Outgoing WaveMaster::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = local.velocity;
  o.force = f_;
  o.wave = u_;
  o.energy_J = energy_J_;
  return o;
}

// ---------------------------------------------------------------- slave
WaveSlave::WaveSlave(const WaveParams& p) : p_(p), rx_(0.0) {
  validate(p_);
  rx_ = WaveReceiver(p_.filter_hz);
}

void WaveSlave::reset() {
  rx_.reset();
  have_xsd_ = false;
  xd_sd_.setZero();
  v_.setZero();
  u_used_.setZero();
  f_.setZero();
}

core::Command WaveSlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  const core::Vec3 xs = local.position.allFinite() ? local.position : x_sd_;
  const core::Vec3 vs = local.velocity.allFinite() ? local.velocity : core::Vec3::Zero();
  const bool valid = remote.valid && remote.wave.allFinite();
  if (!have_xsd_) {
    // (Re)engagement: the channel's position starts at the master's as received (the aligner has
    // put the slave there within its tolerance); without a master, where the slave is.
    x_sd_ = valid && remote.position.allFinite() ? remote.position : xs;
    have_xsd_ = true;
  }
  const bool fresh = valid && remote.seq != last_seq_;
  if (valid) last_seq_ = remote.seq;
  const core::Vec3 s2b = (2.0 * p_.b).cwiseSqrt();
  core::Vec3 corr = core::Vec3::Zero();
  if (p_.drift_gain_per_s > 0.0 && valid && remote.position.allFinite()) {
    // Δu = sqrt(b/2) λ_d (x_m(t−T) − x_sd): the wave that would add λ_d Δx to ẋ_sd.
    corr = (0.5 * p_.b).cwiseSqrt().cwiseProduct(p_.drift_gain_per_s * (remote.position - x_sd_));
  }
  u_used_ = rx_.step(valid ? remote.wave : core::Vec3::Zero(), fresh, corr, dt_s);
  for (int i = 0; i < 3; ++i) {
    const double b = p_.b[i], kp = p_.kp[i], kd = p_.kd[i];
    f_[i] = (kp * (x_sd_[i] - xs[i]) + kd * (s2b[i] * u_used_[i] / b - vs[i])) / (1.0 + kd / b);
    xd_sd_[i] = (s2b[i] * u_used_[i] - f_[i]) / b;
    v_[i] = f_[i] * std::sqrt(2.0 / b) - u_used_[i];  // (F_s − b ẋ_sd)/sqrt(2b)
  }
  // Power the slave side puts into the channel, −F_s ẋ_sd = (v_s² − u_s²)/2.
  energy_J_ += p_.torque_per_effort * wave_power(v_, u_used_) * dt_s;
  x_sd_ += xd_sd_ * dt_s;
  core::Command c;
  c.effort = clamp(f_, p_.output_limit);
  return c;
}

Outgoing WaveSlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = local.velocity;
  o.force = f_;
  o.wave = v_;
  o.energy_J = energy_J_;
  return o;
}

// ---------------------------------------------------------------- MMS slave (channel in master units)
namespace {
WaveParams mms_channel_params(const MmsWaveSlaveParams& p) {
  core::require_positive("a_x", p.a_x);
  core::require_positive("a_f", p.a_f);
  return p.wave;
}
}  // namespace

MmsWaveSlave::MmsWaveSlave(const MmsWaveSlaveParams& p) : p_(p), wave_(mms_channel_params(p)), est_(p.model, p.estimator) {}

void MmsWaveSlave::reset() {
  wave_.reset();
  est_.restart();  // the Dahl copy and the sensing persist, as in PassivitySlave::reset
  pd_N_.setZero();
}

core::Command MmsWaveSlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  est_.update(local, dt_s);
  const core::Vec3& y = local.position;
  const core::Vec3& vh = est_.velocity();
  // The slave's port in channel (master) units: one power pair (F^m, ẋ^m) on both sides.
  core::Measurement m = local;
  m.position = p_.a_x * y;
  m.velocity = p_.a_x * vh;
  const core::Command cw = wave_.step(m, remote, dt_s);
  pd_N_ = cw.effort / p_.a_f;
  const double K = est_.K(), D = est_.D();
  core::Command c;
  for (int i = 0; i < 3; ++i) {
    // Cancel the flexure (K y + D ẋ) so the PD only moves the stage's mass against the object.
    c.effort(i) = est_.command_V(i, K * y(i) + D * vh(i) + pd_N_(i));  // adds −F̂hs, clamps 0–10 V
  }
  if (!c.effort.allFinite()) {
    for (int i = 0; i < 3; ++i) c.effort(i) = local.effort(i);  // hold the last applied voltage
  }
  return c;
}

Outgoing MmsWaveSlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position = local.position;
  o.velocity = est_.velocity();
  o.force = est_.force_N();
  o.wave = wave_.wave_out();
  o.energy_J = wave_.energy_J();
  return o;
}

}  // namespace teleop::control
