#include "teleop/safety/aligner.hpp"

#include <algorithm>
#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::safety {

namespace {
void require_positive3(const char* key, const core::Vec3& v) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(v[i]) || !(v[i] > 0.0)) {
      throw core::ParamError(key, "axis " + std::to_string(i) + ": value " + core::fmt_value(v[i]) +
                                      " must be a finite number > 0");
    }
  }
}
}  // namespace

Aligner::Aligner(const AlignerParams& p) : p_(p) {
  require_positive3("max_speed", p_.max_speed);
  require_positive3("tolerance", p_.tolerance);
  core::require_nonnegative("settle_s", p_.settle_s);
}

void Aligner::reset() noexcept {
  started_ = false;
  aligned_ = false;
  in_tol_s_ = 0.0;
  elapsed_s_ = 0.0;
}

void Aligner::start(const core::Vec3& from) noexcept {
  reset();
  if (!from.allFinite()) return;  // start at the next finite measurement instead
  ref_ = from;
  started_ = true;
}

bool Aligner::within(const core::Vec3& a, const core::Vec3& b, const core::Vec3& tol) noexcept {
  for (int i = 0; i < 3; ++i) {
    const double d = std::abs(a[i] - b[i]);
    if (!(d <= tol[i])) return false;  // NaN compares false: not within
  }
  return true;
}

const core::Vec3& Aligner::step(const core::Vec3& measured, const core::Vec3& target, double dt_s) noexcept {
  if (!started_) {
    if (!measured.allFinite()) return ref_;
    ref_ = measured;
    started_ = true;
  }
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return ref_;
  elapsed_s_ += dt_s;
  if (!target.allFinite()) {
    // No usable target: hold the reference, and do not claim alignment.
    aligned_ = false;
    in_tol_s_ = 0.0;
    return ref_;
  }
  for (int i = 0; i < 3; ++i) {
    const double max_step = p_.max_speed[i] * dt_s;
    const double d = target[i] - ref_[i];
    // Landing exactly on the target when it is within reach avoids accumulating round-off.
    ref_[i] = std::abs(d) <= max_step ? target[i] : ref_[i] + std::copysign(max_step, d);
  }
  if (within(ref_, target, p_.tolerance) && within(measured, target, p_.tolerance)) {
    in_tol_s_ += dt_s;
    // Small epsilon so that settle_s = N·dt is reached after N steps despite round-off.
    aligned_ = in_tol_s_ >= p_.settle_s - 1e-12;
  } else {
    in_tol_s_ = 0.0;
    aligned_ = false;
  }
  return ref_;
}

bool Reanchor::anchor(const core::Vec3& master, const core::Vec3& slave) noexcept {
  if (!master.allFinite() || !slave.allFinite()) return false;
  offset_ = slave - master;
  anchored_ = true;
  return true;
}

void Reanchor::clear() noexcept {
  offset_.setZero();
  anchored_ = false;
}

}  // namespace teleop::safety
