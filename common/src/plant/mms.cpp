#include "teleop/plant/mms.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

double MmsParams::stiffness_N_per_m() const {
  const double w = 2.0 * std::numbers::pi * natural_frequency_hz;
  return mass_kg * w * w;
}
double MmsParams::damping_Ns_per_m() const {
  return 2.0 * damping_ratio * 2.0 * std::numbers::pi * natural_frequency_hz * mass_kg;
}

void validate(const MmsParams& p) {
  core::require_positive("natural_frequency_hz", p.natural_frequency_hz);
  // ζ ≤ 0 would make the open-loop stage marginal or unstable, contradicting the measured response.
  if (!std::isfinite(p.damping_ratio) || !(p.damping_ratio > 0.0)) {
    throw core::ParamError("damping_ratio", "value " + core::fmt_value(p.damping_ratio) +
                                                " must be > 0 (the stage is open-loop stable, §4.1)");
  }
  core::require_positive("mass_kg", p.mass_kg);
  core::require_positive("travel_m", p.travel_m);
  core::require_positive("stroke_m_per_V", p.stroke_m_per_V);
  validate(p.dac, "dac.");
  core::require_positive("amplifier.gain", p.amplifier.gain);
  if (!std::isfinite(p.amplifier.min_V) || !std::isfinite(p.amplifier.max_V) ||
      !(p.amplifier.max_V > p.amplifier.min_V)) {
    throw core::ParamError("amplifier.max_V", "range [" + core::fmt_value(p.amplifier.min_V) + ", " +
                                                  core::fmt_value(p.amplifier.max_V) +
                                                  "] is empty or inverted: max_V must exceed min_V");
  }
  core::require_range("amplifier.bias_V", p.amplifier.bias_V, p.amplifier.min_V, p.amplifier.max_V);
  validate(p.hysteresis, "hysteresis.");
  core::require_range("position_sensor.bits", p.position_sensor.bits, 1, 24);
  if (!(p.position_sensor.max_m > p.position_sensor.min_m)) {
    throw core::ParamError("position_sensor.max_m", "must exceed position_sensor.min_m");
  }
  core::require_nonnegative("position_sensor.noise_m", p.position_sensor.noise_m);
  core::require_range("max_substep_s", p.max_substep_s, 1e-7, 1e-2);
  validate(p.primary, "primary.");
  validate(p.secondary, "secondary.");
}

double applied_dac_V(const MmsParams& p, double command_V) { return quantize(p.dac, command_V); }

double actuator_force_N(const MmsParams& p, double dac_V) {
  const double amp = std::clamp(p.amplifier.gain * dac_V, p.amplifier.min_V, p.amplifier.max_V);
  return p.stiffness_N_per_m() * p.stroke_m_per_V * (amp - p.amplifier.bias_V);
}

double dac_command_V(const MmsParams& p, double force_N) {
  const double amp = p.amplifier.bias_V + force_N / (p.stiffness_N_per_m() * p.stroke_m_per_V);
  return std::clamp(amp / p.amplifier.gain, p.dac.min_V, p.dac.max_V);
}

namespace {
// The ConverterParams for the position A/D, expressed in metres.
ConverterParams pos_adc(const PositionSensorParams& s) { return ConverterParams{s.bits, s.min_m, s.max_m}; }
}  // namespace

MmsPlant::MmsPlant(const MmsParams& p)
    : p_((validate(p), p)),
      dahl_(p.hysteresis),
      primary_(p.primary),
      secondary_(p.secondary),
      pos_rng_(p.position_sensor.seed) {
  K_ = p_.stiffness_N_per_m();
  D_ = p_.damping_Ns_per_m();
  // Rest at x = 0 with the amplifier at its bias voltage.
  dac_V_.setConstant(applied_dac_V(p_, p_.amplifier.bias_V / p_.amplifier.gain));
  for (int i = 0; i < 3; ++i) {
    amp_V_(i) = std::clamp(p_.amplifier.gain * dac_V_(i), p_.amplifier.min_V, p_.amplifier.max_V);
    u_eq_m_(i) = p_.stroke_m_per_V * (amp_V_(i) - p_.amplifier.bias_V);
  }
  update_measurement(0.0);
}

core::Vec3 MmsPlant::hysteresis_force_N() const {
  core::Vec3 f;
  for (int i = 0; i < 3; ++i) f(i) = K_ * dahl_.output_m(w_.col(i));
  return f;
}

void MmsPlant::step(const core::Command& u, const core::Vec3& external, double dt_s) {
  if (!(dt_s > 0.0)) return;
  core::Vec3 fs;
  for (int i = 0; i < 3; ++i) {
    const double cmd = std::isfinite(u.effort(i)) ? u.effort(i) : dac_V_(i);  // NaN: hold the last output
    dac_V_(i) = applied_dac_V(p_, cmd);
    amp_V_(i) = std::clamp(p_.amplifier.gain * dac_V_(i), p_.amplifier.min_V, p_.amplifier.max_V);
    fs(i) = actuator_force_N(p_, dac_V_(i));
  }
  fe_ = -external;
  const bool input_drive = p_.hysteresis_drive == HysteresisDrive::Input;
  if (input_drive) {
    for (int i = 0; i < 3; ++i) {
      const double ueq = p_.stroke_m_per_V * (amp_V_(i) - p_.amplifier.bias_V);
      w_.col(i) = dahl_.advance(w_.col(i), (ueq - u_eq_m_(i)) / dt_s, dt_s);
      u_eq_m_(i) = ueq;
    }
  }
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / p_.max_substep_s - 1e-9)));
  const double h = dt_s / n;
  const double half = 0.5 * p_.travel_m;
  using S = Eigen::Vector4d;  // [x, v, q, q'] of one axis
  for (int i = 0; i < 3; ++i) {
    const double f_in = fs(i) + external(i);
    auto f = [&](const S& s) {
      const Eigen::Vector2d w(s(2), s(3));
      const Eigen::Vector2d dw = input_drive ? Eigen::Vector2d::Zero() : dahl_.rate(w, s(1));
      const double fh = K_ * dahl_.output_m(w);
      return S(s(1), (f_in + fh - D_ * s(1) - K_ * s(0)) / p_.mass_kg, dw(0), dw(1));
    };
    S s(x_(i), v_(i), w_(0, i), w_(1, i));
    for (int k = 0; k < n; ++k) {
      const S k1 = f(s);
      const S k2 = f(s + 0.5 * h * k1);
      const S k3 = f(s + 0.5 * h * k2);
      const S k4 = f(s + h * k3);
      s += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      if (s(0) > half) {
        s(0) = half;
        s(1) = std::min(s(1), 0.0);
      } else if (s(0) < -half) {
        s(0) = -half;
        s(1) = std::max(s(1), 0.0);
      }
    }
    x_(i) = s(0);
    v_(i) = s(1);
    w_(0, i) = s(2);
    w_(1, i) = s(3);
  }
  t_ += dt_s;
  update_measurement(dt_s);
}

void MmsPlant::update_measurement(double dt_s) {
  meas_.t_s = t_;
  const ConverterParams adc = pos_adc(p_.position_sensor);
  for (int i = 0; i < 3; ++i) {
    const double noise = p_.position_sensor.noise_m > 0.0 ? p_.position_sensor.noise_m * pos_rng_.normal() : 0.0;
    meas_.position(i) = quantize(adc, x_(i) + noise);
  }
  meas_.velocity.setZero();
  meas_.force = primary_.sample(fe_, t_, dt_s);
  meas_.force_aux = secondary_.sample(fe_, t_, dt_s);
  meas_.effort = dac_V_;
}

}  // namespace teleop::plant
