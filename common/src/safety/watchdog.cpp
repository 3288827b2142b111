#include "teleop/safety/watchdog.hpp"

#include <algorithm>

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"

namespace teleop::safety {

Watchdog::Watchdog(const WatchdogParams& p) : p_(p) {
  core::require_positive("stale_timeout_s", p_.stale_timeout_s);
  core::require_nonnegative("deadline_s", p_.deadline_s);
  core::require_nonnegative("lease_s", p_.lease_s);
  core::require_nonnegative("recovery_s", p_.recovery_s);
  // 1e6 s is far beyond any sensible timeout and keeps the ns conversion inside int64.
  core::require_range("stale_timeout_s", p_.stale_timeout_s, 0.0, 1e6);
  core::require_range("recovery_s", p_.recovery_s, 0.0, 1e6);
  stale_ns_ = core::s_to_ns(p_.stale_timeout_s);
  recovery_ns_ = core::s_to_ns(p_.recovery_s);
}

std::uint64_t Watchdog::trips_total() const noexcept {
  std::uint64_t n = 0;
  for (auto t : trips_) n += t;
  return n;
}

void Watchdog::rebase(const LinkCounters& c) noexcept {
  base_ = c;
  based_ = true;
}

void Watchdog::reset() noexcept {
  based_ = false;
  fresh_ = false;
  cause_ = LinkLoss::None;
  just_tripped_ = false;
  trip_ns_ = kNoSample;
  healthy_since_ns_ = kNoSample;
}

double Watchdog::detection_bound_s(double dt_s) const noexcept {
  return std::max(p_.stale_timeout_s, p_.deadline_s + p_.lease_s) + dt_s;
}

LinkLoss Watchdog::step(std::int64_t now_ns, std::int64_t last_valid_recv_ns, const LinkCounters& c) noexcept {
  just_tripped_ = false;
  if (!based_) rebase(c);
  // Rising edges only; a counter that went down is a re-created reader: new baseline, no trip.
  const bool new_deadline = p_.deadline_s > 0.0 && c.deadline_missed_total > base_.deadline_missed_total;
  const bool new_lost = p_.lease_s > 0.0 && (c.liveliness_lost_total > base_.liveliness_lost_total ||
                                             c.liveliness_not_alive > base_.liveliness_not_alive);
  base_ = c;

  const bool have = last_valid_recv_ns != kNoSample;
  // Written as a subtraction bound so a sample stamped after `now` (clock step) counts as fresh.
  const bool stale = have && now_ns - last_valid_recv_ns > stale_ns_;
  fresh_ = have && !stale;

  LinkLoss trip = LinkLoss::None;
  if (new_lost) {
    trip = LinkLoss::LivelinessLost;
  } else if (new_deadline) {
    trip = LinkLoss::DeadlineMissed;
  } else if (stale) {
    trip = LinkLoss::Stale;
  }

  if (cause_ == LinkLoss::None) {
    if (trip != LinkLoss::None) {
      cause_ = trip;
      just_tripped_ = true;
      trip_ns_ = now_ns;
      healthy_since_ns_ = kNoSample;
      ++trips_[static_cast<std::size_t>(trip)];
    }
    return cause_;
  }

  // Latched: recover only on evidence that the link works again.
  const bool healthy = trip == LinkLoss::None && fresh_ && last_valid_recv_ns > trip_ns_;
  if (!healthy) {
    healthy_since_ns_ = kNoSample;
    return cause_;
  }
  if (healthy_since_ns_ == kNoSample) healthy_since_ns_ = now_ns;
  if (now_ns - healthy_since_ns_ >= recovery_ns_) {
    cause_ = LinkLoss::None;
    healthy_since_ns_ = kNoSample;
  }
  return cause_;
}

}  // namespace teleop::safety
