#include "teleop/control/redundant_force.hpp"

#include <cmath>
#include <numbers>

#include "teleop/core/error.hpp"

namespace teleop::control {

RedundantForce::RedundantForce(const RedundantForceParams& p) : p_(p) {
  core::require_nonnegative("zero_band_N", p_.zero_band_N);
  core::require_positive("error_abs_N", p_.error_abs_N);
  core::require_positive("error_rate_N", p_.error_rate_N);
  core::require_nonnegative("smoothing_hz", p_.smoothing_hz);
  core::require_nonnegative("match_lowpass_hz", p_.match_lowpass_hz);
  core::require_range("recover_samples", p_.recover_samples, 0, 1e9);
}

void RedundantForce::reset() {
  k_ = 0;
  have_prev_ = false;
  fp_matched_.setZero();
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
  const bool err = a || b;
  if (err) {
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
  core::Vec3 sel;
  for (int i = 0; i < 3; ++i) {
    if (source_ == ForceSource::Secondary) {
      sel(i) = fs(i);
    } else if (std::abs(fs(i)) < p_.zero_band_N) {
      // eq. 13 line 1 (|fp| > |fs|, |fs| < l0: primary drift, no contact) and the case eq. 13 leaves
      // open (|fp| ≤ |fs| < l0: both in the zero band, line 2 needs |fp| > l0): zero either way.
      sel(i) = 0.0;
    } else {
      sel(i) = fp(i);
    }
  }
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

}  // namespace teleop::control
