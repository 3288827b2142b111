#include "teleop/control/redundant_force.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "teleop/core/error.hpp"

namespace teleop::control {

RedundantForce::RedundantForce(const RedundantForceParams& p) : p_(p) {
  core::require_nonnegative("zero_band_N", p_.zero_band_N);
  core::require_positive("zero_band_sigmas", p_.zero_band_sigmas);
  core::require_positive("fast_band_sigmas", p_.fast_band_sigmas);
  core::require_nonnegative("secondary_noise_N", p_.secondary_noise_N);
  core::require_positive("contact_lowpass_hz", p_.contact_lowpass_hz);
  core::require_range("contact_release_fraction", p_.contact_release_fraction, 0.0, 1.0);
  core::require_nonnegative("drift_tracking_hz", p_.drift_tracking_hz);
  core::require_positive("error_abs_N", p_.error_abs_N);
  core::require_positive("error_rate_N", p_.error_rate_N);
  core::require_nonnegative("smoothing_hz", p_.smoothing_hz);
  core::require_nonnegative("match_lowpass_hz", p_.match_lowpass_hz);
  core::require_range("recover_samples", p_.recover_samples, 0, 1e9);
}

namespace {
double lowpass_gain(double hz, double dt_s) { return 1.0 - std::exp(-2.0 * std::numbers::pi * hz * dt_s); }
// Std of a first-order low-pass (gain a per sample) fed with white noise of std 1.
double lowpass_noise_ratio(double a) { return std::sqrt(a / (2.0 - a)); }
}  // namespace

double RedundantForce::zero_band_N(double dt_s) const {
  if (p_.zero_band_N > 0.0) return p_.zero_band_N;
  if (!(dt_s > 0.0)) return 0.0;
  return p_.zero_band_sigmas * p_.secondary_noise_N * lowpass_noise_ratio(lowpass_gain(p_.contact_lowpass_hz, dt_s));
}

double RedundantForce::fast_band_N(double dt_s) const {
  if (!(dt_s > 0.0)) return 0.0;
  // The secondary's own filter is match_lowpass_hz; unfiltered (0) its raw noise.
  const double r = p_.match_lowpass_hz > 0.0 ? lowpass_noise_ratio(lowpass_gain(p_.match_lowpass_hz, dt_s)) : 1.0;
  return std::max(zero_band_N(dt_s), p_.fast_band_sigmas * p_.secondary_noise_N * r);
}

void RedundantForce::reset() {
  k_ = 0;
  have_prev_ = false;
  fp_matched_.setZero();
  fs_det_.setZero();
  bias_.setZero();
  contact_ = {false, false, false};
  out_.setZero();
  out_init_ = false;
  source_ = ForceSource::Primary;
  clean_ = 0;
  event_ = false;
  fault_sample_.reset();
  cause_ = FaultCause::None;
}

const core::Vec3& RedundantForce::step(const core::Vec3& fp, const core::Vec3& fs, double dt_s) {
  event_ = false;
  const bool finite = fp.allFinite();
  update_source(fp, fs, dt_s);
  const bool fs_ok = fs.allFinite();
  update_contact(fs, dt_s);
  // Primary bias against the (drift-free) secondary, while the primary is trusted.
  if (finite && fs_ok && source_ == ForceSource::Primary && p_.drift_tracking_hz > 0.0 && dt_s > 0.0 && k_ > 0) {
    bias_ += lowpass_gain(p_.drift_tracking_hz, dt_s) * ((fp_matched_ - fs) - bias_);
  }
  core::Vec3 sel = select(fp, fs);
  if (!sel.allFinite()) sel = out_;  // both sensors bad: hold rather than emit NaN
  if (p_.smoothing_hz > 0.0 && dt_s > 0.0 && out_init_) {
    const double al = 1.0 - std::exp(-2.0 * std::numbers::pi * p_.smoothing_hz * dt_s);
    out_ += al * (sel - out_);
  } else {
    out_ = sel;
  }
  out_init_ = true;
  if (finite) {
    fp_prev_ = fp;
    have_prev_ = true;
  }
  fs_prev_ = fs;
  ++k_;
  return out_;
}

void RedundantForce::update_source(const core::Vec3& fp, const core::Vec3& fs, double dt_s) {
  const bool finite = fp.allFinite();
  bool a = !finite, b = false;
  if (finite) {
    if (!have_prev_ || p_.match_lowpass_hz <= 0.0 || !(dt_s > 0.0)) {
      fp_matched_ = fp;
    } else {
      fp_matched_ += (1.0 - std::exp(-2.0 * std::numbers::pi * p_.match_lowpass_hz * dt_s)) * (fp - fp_matched_);
    }
    a = ((fp_matched_ - fs).cwiseAbs().array() > p_.error_abs_N).any();
    if (have_prev_) b = (((fp - fp_prev_) - (fs - fs_prev_)).cwiseAbs().array() > p_.error_rate_N).any();
  }
  if (a || b) {
    clean_ = 0;
    if (source_ == ForceSource::Primary) {
      source_ = ForceSource::Secondary;
      event_ = true;
      fault_sample_ = k_;
      cause_ = b ? FaultCause::RateMismatch : FaultCause::Disagreement;
    }
  } else if (source_ == ForceSource::Secondary && p_.recover_samples > 0) {
    if (++clean_ >= p_.recover_samples) {
      source_ = ForceSource::Primary;
      clean_ = 0;
    }
  }
}

void RedundantForce::update_contact(const core::Vec3& fs, double dt_s) {
  if (!fs.allFinite()) return;  // keep the last decision
  // Starts at 0 (no contact assumed): starting at the first noisy sample would declare contact.
  if (dt_s > 0.0) fs_det_ += lowpass_gain(p_.contact_lowpass_hz, dt_s) * (fs - fs_det_);
  const double l0 = zero_band_N(dt_s), l_fast = fast_band_N(dt_s);
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double d = std::abs(fs_det_(i));
    if (std::abs(fs(i)) > l_fast || d > l0) {
      contact_[u] = true;
    } else if (d < p_.contact_release_fraction * l0) {
      contact_[u] = false;
    }
  }
}

core::Vec3 RedundantForce::select(const core::Vec3& fp, const core::Vec3& fs) const {
  core::Vec3 sel;
  for (int i = 0; i < 3; ++i) {
    if (!contact_[static_cast<std::size_t>(i)]) {
      // eq. 13 line 1 (|fp| > |fs|, |fs| < l0: primary drift, no contact) and the case eq. 13 leaves
      // open (|fp| ≤ |fs| < l0: both in the zero band, line 2 needs |fp| > l0): zero either way; also
      // on the secondary, so its noise stays off the axes without contact.
      sel(i) = 0.0;
    } else if (source_ == ForceSource::Secondary) {
      sel(i) = fs(i);
    } else {
      sel(i) = fp(i) - bias_(i);
    }
  }
  return sel;
}

}  // namespace teleop::control
