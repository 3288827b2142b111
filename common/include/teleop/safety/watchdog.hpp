#pragma once
// Link watchdog: decides each cycle whether the remote link is usable, from the time the last
// *valid* sample was received and the DDS status counters (plain integers, so this stays DDS-free;
// teleop::dds::Reader::deadline_missed_total() / liveliness() provide them).
//
// Trips (edge-triggered on the counters, level on the clock), in this priority:
//   LivelinessLost  liveliness_lost_total or liveliness_not_alive increased since the last step
//   DeadlineMissed  deadline_missed_total increased since the last step
//   Stale           now − last_valid_recv > stale_timeout_s (only once a first sample was seen)
// A trip latches: step() keeps returning its cause until the link has been healthy — a valid
// sample received after the trip, not stale, no new counter increments — for recovery_s.
//
// Detection bound (stated, tested with a simulated clock). Let t_last be the reception time of the
// last valid sample before the link fails (or starts delivering only invalid samples) and dt the
// period at which step() is called. The stale test alone trips at the first cycle with
// now − t_last > stale_timeout_s, hence
//     t_detect − t_last <= stale_timeout_s + dt.
// The DDS causes can only trip earlier (a reader misses its deadline after deadline_s of silence,
// a writer is declared not alive after lease_s), so in every case
//     t_detect − t_last <= max(stale_timeout_s, deadline_s + lease_s) + dt = detection_bound_s(dt).
// Counters are read once per cycle: a status the DDS reports late trips late, but never later than
// the stale test.
//
// Counters that go down (a reader re-created) are taken as a new baseline, never as a trip; the
// first step() takes the counters it sees as the baseline. No allocation, no exceptions in step().
#include <array>
#include <cstdint>
#include <limits>

#include "teleop/safety/types.hpp"

namespace teleop::safety {

/// The DDS reader status counters of the remote-state reader.
struct LinkCounters {
  std::uint64_t deadline_missed_total = 0;  ///< REQUESTED_DEADLINE_MISSED total_count
  std::uint32_t liveliness_not_alive = 0;   ///< LIVELINESS_CHANGED not_alive_count (current)
  std::uint64_t liveliness_lost_total = 0;  ///< alive -> not-alive transitions seen so far
};

struct WatchdogParams {
  double stale_timeout_s = 0.05;  ///< > 0: no valid sample for longer -> Stale
  double deadline_s = 0.02;       ///< >= 0: the reader's DDS deadline; 0 = deadline counter ignored
  double lease_s = 0.05;          ///< >= 0: the writer's liveliness lease; 0 = liveliness ignored
  double recovery_s = 0.0;        ///< >= 0: healthy this long before a trip is cleared
};

class Watchdog {
 public:
  /// Pass as last_valid_recv_ns while no valid sample has been received yet.
  static constexpr std::int64_t kNoSample = std::numeric_limits<std::int64_t>::min();

  /// Keys: "stale_timeout_s", "deadline_s", "lease_s", "recovery_s".
  explicit Watchdog(const WatchdogParams& p = {});

  /// One cycle. Returns LinkLoss::None while the link is healthy, else the (latched) cause.
  LinkLoss step(std::int64_t now_ns, std::int64_t last_valid_recv_ns, const LinkCounters& c) noexcept;

  /// The link is healthy and the last valid sample is fresh (as of the last step()): the
  /// StateMachine's remote_valid input.
  bool link_ok() const noexcept { return fresh_ && cause_ == LinkLoss::None; }
  LinkLoss cause() const noexcept { return cause_; }
  /// True only in the step() that tripped.
  bool just_tripped() const noexcept { return just_tripped_; }
  /// Time of the latest trip (ns, the caller's clock), kNoSample before any.
  std::int64_t trip_ns() const noexcept { return trip_ns_; }
  std::uint64_t trips(LinkLoss l) const noexcept { return trips_[static_cast<std::size_t>(l)]; }
  std::uint64_t trips_total() const noexcept;

  /// Take `c` as the new counter baseline (e.g. after re-creating the reader); keeps any trip.
  void rebase(const LinkCounters& c) noexcept;
  /// Back to the initial state: no trip, no baseline, counts kept.
  void reset() noexcept;

  /// max(stale_timeout_s, deadline_s + lease_s) + dt_s: the bound stated above.
  double detection_bound_s(double dt_s) const noexcept;
  const WatchdogParams& params() const noexcept { return p_; }

 private:
  WatchdogParams p_;
  std::int64_t stale_ns_;
  std::int64_t recovery_ns_;
  bool based_ = false;
  LinkCounters base_{};
  bool fresh_ = false;
  LinkLoss cause_ = LinkLoss::None;
  bool just_tripped_ = false;
  std::int64_t trip_ns_ = kNoSample;
  std::int64_t healthy_since_ns_ = kNoSample;
  std::array<std::uint64_t, static_cast<std::size_t>(LinkLoss::Count)> trips_{};
};

}  // namespace teleop::safety
