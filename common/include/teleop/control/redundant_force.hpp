#pragma once
// Fault-tolerant redundant force sensing (Cahyadi & Yamamoto 2008, §2.2, eq. 13, fig. 7–8).
// Inputs per sample k: fp (primary strain gauge) and fs (secondary capacitive, already low-passed by
// its own digital filter, plant/force_sensors.hpp). Selection, per axis, eq. 13:
//     f = 0    if |fp| > |fs| and |fs| < l0      (primary drift while the secondary sees no contact)
//     f = fp   if |fp| > l0, while no error
//     [R] eq. 13 leaves |fp| ≤ |fs| < l0 open (both in the zero band): 0 as well, so f = 0 whenever
//         |fs| < l0. Why it matters: the velocity observer's U contains f, and a force bias b biases
//         the velocity estimate by b/(M·pole) = 2 m/s per N here — the primary's drift leaking into
//         free space would walk the slave off (λ = 0.1 corrects position only over ~10 s).
//     f = fp   otherwise, while no error
//     f = fs   while the error condition holds
// Error rule (fig. 7, on the last two samples fp(k), fp(k−1), fs(k), fs(k−1)):
//     A: |fp(k) − fs(k)| > error_abs_N                              (the sensors disagree)
//     B: |(fp(k) − fp(k−1)) − (fs(k) − fs(k−1))| > error_rate_N       (one jumped, the other did not)
// The flowchart is garbled in the source ("both tests feed the decision"); reconstructed as
// error = A or B, evaluated on any axis — one sensor unit, so a fault on one axis distrusts all.
// [R] Test A compares the secondary with the primary passed through the secondary's own digital
//     low-pass (match_lowpass_hz): otherwise the filter's lag alone (8 ms at 20 Hz) makes a fast but
//     real contact transient look like a disagreement (measured: a false alarm at every impact).
//     Test B uses the raw primary, so a jump is still caught on the sample it appears.
// A bias jump or noise burst trips B (and A) on the sample it appears, a stuck sensor trips A once the
// true force has moved by error_abs_N. The error is latched until recover_samples consecutive clean
// samples (fig. 8 shows two fault regions with a return to the primary); 0 = latch until reset().
// The selected force passes a second first-order low-pass (smoothing_hz) that smooths the switch
// ("another digital low pass filter is used for smoothing the signal transition").
// Events: fault_detected_this_step() is true on the sample the error condition is first set;
// fault_detected_sample() keeps that sample index (0-based count of step() calls) for the node's log.
#include <cstdint>
#include <optional>

#include "teleop/core/types.hpp"

namespace teleop::control {

/// YAML: redundant_force: {zero_band_N, error_abs_N, error_rate_N, smoothing_hz, recover_samples}
struct RedundantForceParams {
  double zero_band_N = 4e-5;   ///< l0; ≈3.6σ of the filtered capacitive noise (≈1.1e-5 N rms)
  /// Above the primary's drift (2.5e-6 N/s plus a walk) over a 20 s task plus noise; a drift that
  /// grows past it is declared a primary fault (correctly: re-zero the bridge, then reset()).
  double error_abs_N = 1.5e-4;
  double error_rate_N = 1.5e-4;  ///< per sample; above noise (σ ≈ 1.5e-5) plus real slew (≤ 6e-5/ms at impact)
  double match_lowpass_hz = 20.0;  ///< = the secondary's digital low-pass; 0 = compare raw
  double smoothing_hz = 30.0;  ///< 0 = no smoothing
  int recover_samples = 200;   ///< clean samples before returning to the primary; 0 = latch
};

enum class ForceSource { Primary, Secondary };
enum class FaultCause { None, Disagreement, RateMismatch };

class RedundantForce {
 public:
  explicit RedundantForce(const RedundantForceParams& p);
  /// One sample: returns the fused, smoothed force (N). Never throws.
  const core::Vec3& step(const core::Vec3& fp_N, const core::Vec3& fs_N, double dt_s);
  const core::Vec3& output() const { return out_; }
  ForceSource source() const { return source_; }
  bool error() const { return source_ == ForceSource::Secondary; }
  bool fault_detected_this_step() const { return event_; }
  /// Sample index (0-based) at which the current/last fault was detected.
  std::optional<std::uint64_t> fault_detected_sample() const { return fault_sample_; }
  FaultCause fault_cause() const { return cause_; }
  std::uint64_t samples() const { return k_; }
  void reset();

 private:
  RedundantForceParams p_;
  std::uint64_t k_ = 0;
  bool have_prev_ = false;
  core::Vec3 fp_prev_ = core::Vec3::Zero(), fs_prev_ = core::Vec3::Zero();
  core::Vec3 fp_matched_ = core::Vec3::Zero();
  core::Vec3 out_ = core::Vec3::Zero();
  bool out_init_ = false;
  ForceSource source_ = ForceSource::Primary;
  int clean_ = 0;
  bool event_ = false;
  std::optional<std::uint64_t> fault_sample_;
  FaultCause cause_ = FaultCause::None;
};

}  // namespace teleop::control
