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
//     f = fp − b̂  otherwise, while no error ([R] b̂: drift-corrected primary, below)
//     f = fs   while the error condition holds (per axis, with the same zero band: axes the
//              secondary sees no contact on stay 0, so its noise does not reach the operator there)
// [R] The zero band l0 is derived from the secondary's noise, not a fixed constant. The band tests a
//     contact detector, the secondary through a further low-pass (contact_lowpass_hz, 2 Hz): for
//     white sensor noise σ_n (secondary_noise_N; 4.5e-5 N for the capacitive model) a first-order
//     low-pass with gain α per sample leaves σ = σ_n √(α/(2 − α)); l0 = zero_band_sigmas (4) · σ —
//     1.4e-5 N at 1 kHz, below the 2e-5 N a 20 µm press produces (K_s λ Δ; the fixed 4e-5 N swallowed
//     it). A fast path on the secondary's own 20 Hz output enters contact at
//     an impact without the 2 Hz lag
//     (band fast_band_sigmas = 5.5σ there, 6.2e-5 N: one noise sample must not enter contact). Contact is left when the detector falls below
//     contact_release_fraction · l0 (hysteresis: noise near the band does not toggle contact).
//     zero_band_N > 0 replaces the derived slow band by a fixed one (the paper's form).
// [R] Drift-corrected primary: the secondary has no drift, so the primary's bias is tracked as
//     b̂ = low-pass(lp(fp) − fs) at drift_tracking_hz (0.8 Hz; 0 = off): a complementary filter —
//     below 0.8 Hz the force is the secondary's (unbiased), above it the primary's (low noise). The
//     strain gauge's 2.5e-6 N/s drift would otherwise be 37 % of a 2e-5 N static contact after 3 s.
//     b̂ is frozen while on the secondary; the error tests use the uncorrected primary (a primary
//     that drifts past error_abs_N is still declared faulty).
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
#include <array>
#include <cstdint>
#include <optional>

#include "teleop/core/types.hpp"

namespace teleop::control {

/// YAML: redundant_force: {zero_band_N, zero_band_sigmas, secondary_noise_N, contact_lowpass_hz,
///        contact_release_fraction, drift_tracking_hz, error_abs_N, error_rate_N, smoothing_hz,
///        recover_samples}
struct RedundantForceParams {
  double zero_band_N = 0.0;         ///< l0 fixed (N); 0 = derived from the secondary's noise (above)
  double zero_band_sigmas = 5.0;    ///< derived band in standard deviations of the detector signal
  /// Fast path's band in standard deviations of the secondary's own filtered output: 5.5σ, so a
  /// single noise sample (1000 per second per axis) practically never enters contact.
  double fast_band_sigmas = 5.5;
  double secondary_noise_N = 4.5e-5;  ///< white noise std of the secondary before its filter (N)
  double contact_lowpass_hz = 2.0;  ///< contact detector low-pass on the secondary
  double contact_release_fraction = 0.5;  ///< contact ends below this fraction of the band
  double drift_tracking_hz = 0.8;   ///< primary bias tracking against the secondary; 0 = off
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
  /// Contact on axis i per the detector (the zero band), this sample.
  bool in_contact(int i) const { return contact_[static_cast<std::size_t>(i)]; }
  /// The derived (or fixed) slow band l0 and the fast band, for a sample period dt (N).
  double zero_band_N(double dt_s) const;
  double fast_band_N(double dt_s) const;
  /// Tracked primary bias b̂ (N).
  const core::Vec3& primary_bias_N() const { return bias_; }
  void reset();

 private:
  /// The error rule A or B (fig. 7): switches to the secondary, or back after recover_samples.
  void update_source(const core::Vec3& fp_N, const core::Vec3& fs_N, double dt_s);
  /// The contact detector on the secondary (zero band and fast band, with hysteresis).
  void update_contact(const core::Vec3& fs_N, double dt_s);
  /// eq. 13 per axis, before smoothing.
  core::Vec3 select(const core::Vec3& fp_N, const core::Vec3& fs_N) const;

  RedundantForceParams p_;
  std::uint64_t k_ = 0;
  bool have_prev_ = false;
  core::Vec3 fp_prev_ = core::Vec3::Zero(), fs_prev_ = core::Vec3::Zero();
  core::Vec3 fp_matched_ = core::Vec3::Zero();
  core::Vec3 fs_det_ = core::Vec3::Zero();
  core::Vec3 bias_ = core::Vec3::Zero();
  std::array<bool, 3> contact_{false, false, false};
  core::Vec3 out_ = core::Vec3::Zero();
  bool out_init_ = false;
  ForceSource source_ = ForceSource::Primary;
  int clean_ = 0;
  bool event_ = false;
  std::optional<std::uint64_t> fault_sample_;
  FaultCause cause_ = FaultCause::None;
};

}  // namespace teleop::control
