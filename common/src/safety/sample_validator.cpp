#include "teleop/safety/sample_validator.hpp"

#include <cmath>

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"
#include "teleop/safety/types.hpp"

namespace teleop::safety {

namespace {
// > 0 and not NaN; +inf means "no limit".
void require_limit(const char* key, double v) {
  if (std::isnan(v) || !(v > 0.0)) {
    throw core::ParamError(key, "value " + core::fmt_value(v) + " must be > 0 (inf = no limit)");
  }
}

bool finite3(const core::Arr3& a) noexcept {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}
bool within3(const core::Arr3& a, double lim) noexcept {
  return std::abs(a[0]) <= lim && std::abs(a[1]) <= lim && std::abs(a[2]) <= lim;
}
}  // namespace

SampleValidator::SampleValidator(const ValidatorParams& p) : p_(p) {
  require_limit("max_abs_position", p_.max_abs_position);
  require_limit("max_abs_velocity", p_.max_abs_velocity);
  require_limit("max_abs_force", p_.max_abs_force);
  require_limit("max_abs_wave", p_.max_abs_wave);
  require_limit("max_abs_energy_J", p_.max_abs_energy_J);
  core::require_positive("max_age_s", p_.max_age_s);
  core::require_range("max_age_s", p_.max_age_s, 0.0, 1e6);  // keeps the ns value inside int64
  core::require_range("max_future_s", p_.max_future_s, 0.0, 1e6);
  max_age_ns_ = core::s_to_ns(p_.max_age_s);
  max_future_ns_ = core::s_to_ns(p_.max_future_s);
}

std::uint64_t SampleValidator::rejected_total() const noexcept {
  std::uint64_t n = 0;
  for (auto r : rejected_) n += r;
  return n;
}

std::optional<Reject> SampleValidator::classify(const core::StateMsg& m, std::int64_t recv_ns) const noexcept {
  if (m.hdr.session_id != p_.session_id) return Reject::WrongSession;
  if (!finite3(m.position) || !finite3(m.velocity) || !finite3(m.force) || !finite3(m.wave) ||
      !std::isfinite(m.energy_J)) {
    return Reject::NotFinite;
  }
  if (!within3(m.position, p_.max_abs_position) || !within3(m.velocity, p_.max_abs_velocity) ||
      !within3(m.force, p_.max_abs_force) || !within3(m.wave, p_.max_abs_wave) ||
      !(std::abs(m.energy_J) <= p_.max_abs_energy_J) || m.node_state >= kNodeStateCount) {
    return Reject::OutOfRange;
  }
  if (m.hdr.seq <= last_seq_) return Reject::OldSequence;
  if (p_.check_age) {
    // Differences in unsigned-safe form: stamps are arbitrary int64 from the wire, so compare
    // without overflowing (a garbage stamp must be rejected, not wrap around into "fresh").
    const std::int64_t t = m.hdr.t_mono_ns;
    if (t < recv_ns) {
      const auto age = static_cast<std::uint64_t>(recv_ns) - static_cast<std::uint64_t>(t);
      if (age > static_cast<std::uint64_t>(max_age_ns_)) return Reject::TooOld;
    } else {
      const auto ahead = static_cast<std::uint64_t>(t) - static_cast<std::uint64_t>(recv_ns);
      if (ahead > static_cast<std::uint64_t>(max_future_ns_)) return Reject::FutureStamp;
    }
  }
  return std::nullopt;
}

bool SampleValidator::accept(const core::StateMsg& m, std::int64_t recv_ns) noexcept {
  const std::optional<Reject> r = classify(m, recv_ns);
  if (r) {
    ++rejected_[static_cast<std::size_t>(*r)];
    last_reject_ = *r;
    return false;
  }
  ++accepted_;
  last_seq_ = m.hdr.seq;
  return true;
}

}  // namespace teleop::safety
