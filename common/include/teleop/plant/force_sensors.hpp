#pragma once
// Force sensors of the MMS right (primary) manipulator, Cahyadi & Yamamoto 2008 §2.2 and fig. 6–8:
//   primary   — semiconductor strain-gauge bridge (Kyowa KSP-6-350-E4), ~50 mN/V, drifts with no
//               contact ("drifted away from the origin and fluctuates in very low frequency", fig. 8b);
//   secondary — capacitive displacement sensor on the probe compliance (PI D-050.00), ~15 mN/V
//               nominal, noisy, so a digital low-pass follows the A/D (fig. 8c).
// Chain per axis, sampled once per step():
//   V = f/sensitivity + bias_V(t) + noise_V·N(0,1) + faults;  V_adc = quantise_12bit(clamp(V));
//   f_meas = V_adc·sensitivity;  then (optional) first-order digital low-pass at lowpass_hz.
// bias_V(t): drift, a constant rate plus a random walk.  A/D: 12-bit PCI-3177C; the paper gives no
// input range — ±0.5 V is assumed (a programmable-gain range), so that the 1e-5…1e-4 N contact forces
// are several LSBs (strain gauge LSB 1.2e-5 N, capacitive 3.7e-6 N).
// Assumed noise/drift (the paper shows them only qualitatively, fig. 8): strain gauge 0.2 mV noise
// (1e-5 N), drift 5e-5 V/s (2.5e-6 N/s) plus a 5e-5 V/√s walk; capacitive 3 mV noise (4.5e-5 N)
// reduced to ≈1.1e-5 N rms by its 20 Hz low-pass at 1 kHz, no drift.
// Faults are injected at a time: bias jump (N added), stuck (output frozen at its value at onset),
// noise burst (extra N(0, magnitude²) in N). The noise comes from a seeded portable PRNG
// (xoshiro256** + Box–Muller), so a run is bit-reproducible on every platform and standard library.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "teleop/core/rng.hpp"
#include "teleop/core/types.hpp"

namespace teleop::plant {

/// The project's seeded generator (core::Rng: xoshiro256**, SplitMix64 seeding) with a
/// Box–Muller normal.
class SensorRng {
 public:
  explicit SensorRng(std::uint64_t seed = 1) : rng_(seed) {}
  std::uint64_t next() { return rng_.next_u64(); }
  double uniform() { return rng_.next_unit(); }  ///< in [0, 1)
  double normal();   ///< standard normal
 private:
  core::Rng rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// An A/D (or D/A) converter: clamp to [min_V, max_V], round to one of 2^bits levels.
/// YAML: {bits, min_V, max_V}
struct ConverterParams {
  int bits = 12;
  double min_V = -0.5;
  double max_V = 0.5;
};
void validate(const ConverterParams& p, const std::string& prefix);
double quantize(const ConverterParams& p, double v);

enum class FaultKind { None, BiasJump, Stuck, NoiseBurst };

/// YAML: {kind: bias_jump|stuck|noise_burst, t_s, duration_s, magnitude_N, axis}
struct FaultSpec {
  FaultKind kind = FaultKind::None;
  double t_s = 0.0;                                           ///< onset
  double duration_s = std::numeric_limits<double>::infinity();///< inf = permanent
  double magnitude_N = 0.0;  ///< bias (N) for BiasJump, noise std (N) for NoiseBurst; unused for Stuck
  int axis = -1;             ///< -1 = every axis; 0..2 = that axis only
};

/// YAML: {sensitivity_N_per_V, noise_V, drift_V_per_s, drift_walk_V_per_sqrt_s, lowpass_hz, adc, seed}
struct ForceSensorParams {
  double sensitivity_N_per_V = 0.05;
  double noise_V = 2e-4;
  double drift_V_per_s = 5e-5;
  double drift_walk_V_per_sqrt_s = 5e-5;
  double lowpass_hz = 0.0;  ///< 0 = no digital filter
  ConverterParams adc{};
  std::uint64_t seed = 1;

  /// KSP-6-350-E4 bridge: 50 mN/V, low noise, drifts (2.5e-6 N/s plus a walk).
  static ForceSensorParams strain_gauge();
  /// D-050.00: 15 mN/V, 3 mV noise (4.5e-5 N) before its 20 Hz digital low-pass, no drift.
  static ForceSensorParams capacitive();
};

/// Throws core::ParamError naming `prefix + key`.
void validate(const ForceSensorParams& p, const std::string& prefix = "");

/// One 3-axis force sensor with its A/D and digital filter. Not thread-safe; step() never throws.
class ForceSensor {
 public:
  explicit ForceSensor(const ForceSensorParams& p);
  /// Schedule a fault (validated here, outside the loop). Several may be scheduled.
  void inject(const FaultSpec& f);
  void clear_faults() { faults_.clear(); }
  /// Sample the true force f_N (N, per axis) at time t_s; dt_s is the sample period.
  const core::Vec3& sample(const core::Vec3& f_N, double t_s, double dt_s);
  const core::Vec3& reading() const { return out_; }
  /// True if any scheduled fault is active at t_s.
  bool fault_active(double t_s) const;
  const ForceSensorParams& params() const { return p_; }

 private:
  struct Scheduled {
    FaultSpec spec;
    bool frozen = false;
    core::Vec3 frozen_value = core::Vec3::Zero();
  };
  ForceSensorParams p_;
  SensorRng rng_;
  std::vector<Scheduled> faults_;
  core::Vec3 bias_V_ = core::Vec3::Zero();
  core::Vec3 out_ = core::Vec3::Zero();
  bool first_ = true;
};

}  // namespace teleop::plant
