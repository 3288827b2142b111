#include "teleop/plant/force_sensors.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

double SensorRng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();  // log(0) guard; probability 2^-53 per draw
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return r * std::cos(a);
}

void validate(const ConverterParams& p, const std::string& prefix) {
  core::require_range(prefix + "bits", p.bits, 1, 24);
  if (!std::isfinite(p.min_V) || !std::isfinite(p.max_V) || !(p.max_V > p.min_V)) {
    throw core::ParamError(prefix + "max_V", "range [" + core::fmt_value(p.min_V) + ", " +
                                                 core::fmt_value(p.max_V) +
                                                 "] is empty or inverted: max_V must exceed min_V");
  }
}

double quantize(const ConverterParams& p, double v) {
  const double levels = std::ldexp(1.0, p.bits) - 1.0;
  const double lsb = (p.max_V - p.min_V) / levels;
  const double c = std::clamp(v, p.min_V, p.max_V);
  return p.min_V + std::round((c - p.min_V) / lsb) * lsb;
}

ForceSensorParams ForceSensorParams::strain_gauge() {
  ForceSensorParams p;
  p.sensitivity_N_per_V = 0.05;
  p.noise_V = 2e-4;
  p.drift_V_per_s = 5e-5;
  p.drift_walk_V_per_sqrt_s = 5e-5;
  p.lowpass_hz = 0.0;
  p.seed = 11;
  return p;
}

ForceSensorParams ForceSensorParams::capacitive() {
  ForceSensorParams p;
  p.sensitivity_N_per_V = 0.015;
  p.noise_V = 3e-3;
  p.drift_V_per_s = 0.0;
  p.drift_walk_V_per_sqrt_s = 0.0;
  p.lowpass_hz = 20.0;
  p.seed = 12;
  return p;
}

void validate(const ForceSensorParams& p, const std::string& pre) {
  core::require_positive(pre + "sensitivity_N_per_V", p.sensitivity_N_per_V);
  core::require_nonnegative(pre + "noise_V", p.noise_V);
  core::require_range(pre + "drift_V_per_s", p.drift_V_per_s, -1e3, 1e3);
  core::require_nonnegative(pre + "drift_walk_V_per_sqrt_s", p.drift_walk_V_per_sqrt_s);
  core::require_nonnegative(pre + "lowpass_hz", p.lowpass_hz);
  validate(p.adc, pre + "adc.");
}

ForceSensor::ForceSensor(const ForceSensorParams& p) : p_(p), rng_(p.seed) { validate(p_); }

void ForceSensor::inject(const FaultSpec& f) {
  core::require_nonnegative("fault.t_s", f.t_s);
  if (!(f.duration_s > 0.0)) throw core::ParamError("fault.duration_s", "must be > 0 (inf = permanent)");
  if (f.kind == FaultKind::NoiseBurst) core::require_nonnegative("fault.magnitude_N", f.magnitude_N);
  if (f.kind == FaultKind::BiasJump) core::require_range("fault.magnitude_N", f.magnitude_N, -1e3, 1e3);
  core::require_range("fault.axis", f.axis, -1, 2);
  faults_.push_back(Scheduled{f, false, core::Vec3::Zero()});
}

bool ForceSensor::fault_active(double t_s) const {
  for (const auto& s : faults_) {
    if (s.spec.kind != FaultKind::None && t_s >= s.spec.t_s && t_s < s.spec.t_s + s.spec.duration_s) return true;
  }
  return false;
}

const core::Vec3& ForceSensor::sample(const core::Vec3& f_N, double t_s, double dt_s) {
  const double sens = p_.sensitivity_N_per_V;
  if (dt_s > 0.0) {
    for (int i = 0; i < 3; ++i) {
      bias_V_(i) += p_.drift_V_per_s * dt_s + p_.drift_walk_V_per_sqrt_s * std::sqrt(dt_s) * rng_.normal();
    }
  }
  core::Vec3 v_V;
  for (int i = 0; i < 3; ++i) v_V(i) = f_N(i) / sens + bias_V_(i) + p_.noise_V * rng_.normal();
  const Scheduled* stuck = nullptr;
  for (auto& s : faults_) {
    const bool on = t_s >= s.spec.t_s && t_s < s.spec.t_s + s.spec.duration_s;
    if (!on) {
      s.frozen = false;
      continue;
    }
    const auto hit = [&](int i) { return s.spec.axis < 0 || s.spec.axis == i; };
    switch (s.spec.kind) {
      case FaultKind::BiasJump:
        for (int i = 0; i < 3; ++i) {
          if (hit(i)) v_V(i) += s.spec.magnitude_N / sens;
        }
        break;
      case FaultKind::NoiseBurst:
        for (int i = 0; i < 3; ++i) {
          const double n = rng_.normal();  // drawn for every axis: the stream does not depend on `axis`
          if (hit(i)) v_V(i) += s.spec.magnitude_N / sens * n;
        }
        break;
      case FaultKind::Stuck:
        if (!s.frozen) {
          s.frozen = true;
          s.frozen_value = out_;
        }
        stuck = &s;
        break;
      case FaultKind::None: break;
    }
  }
  core::Vec3 f_meas;
  for (int i = 0; i < 3; ++i) f_meas(i) = quantize(p_.adc, v_V(i)) * sens;
  if (stuck != nullptr && stuck->spec.axis < 0) {
    out_ = stuck->frozen_value;  // a stuck channel repeats its last output, filter included
    return out_;
  }
  if (p_.lowpass_hz > 0.0 && dt_s > 0.0 && !first_) {
    const double a = 1.0 - std::exp(-2.0 * std::numbers::pi * p_.lowpass_hz * dt_s);
    out_ += a * (f_meas - out_);
  } else {
    out_ = f_meas;
  }
  if (stuck != nullptr) out_(stuck->spec.axis) = stuck->frozen_value(stuck->spec.axis);  // one stuck axis
  first_ = false;
  return out_;
}

}  // namespace teleop::plant
