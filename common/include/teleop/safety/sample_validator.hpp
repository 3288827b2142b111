#pragma once
// Validation of a received remote sample before the node uses it (docs/architecture.md "Safety"). A sample is
// rejected with exactly one cause, the first that applies in this order:
//   WrongSession  hdr.session_id != session_id
//   NotFinite     any of position, velocity, force, wave (3 each) or energy_J is NaN/Inf
//   OutOfRange    |position_i| > max_abs_position (likewise velocity, force, wave, |energy_J|),
//                 or node_state is not a safety::NodeState value
//   OldSequence   hdr.seq <= the last accepted seq (repeated or reordered; seq 0 is never valid,
//                 writers number from 1)
//   TooOld        check_age and recv − hdr.t_mono_ns > max_age_s
//   FutureStamp   check_age and hdr.t_mono_ns − recv > max_future_s
// The age checks compare the sender's monotonic stamp with the receiver's clock, so they only mean
// something when both run on one host (same CLOCK_MONOTONIC): enable check_age only then.
// Rejections are counted per cause; accept() never throws and never allocates.
#include <array>
#include <cstdint>
#include <optional>

#include "teleop/core/messages.hpp"

namespace teleop::safety {

/// Why a received sample was not used. WrongSession..TooOld keep teleop::node::Reject's numbering.
enum class Reject : std::uint8_t { WrongSession = 0, NotFinite, OutOfRange, OldSequence, TooOld, FutureStamp, Count };
inline constexpr std::size_t kRejectCount = static_cast<std::size_t>(Reject::Count);

constexpr const char* to_string(Reject r) noexcept {
  switch (r) {
    case Reject::WrongSession: return "wrong_session";
    case Reject::NotFinite: return "not_finite";
    case Reject::OutOfRange: return "out_of_range";
    case Reject::OldSequence: return "old_sequence";
    case Reject::TooOld: return "too_old";
    case Reject::FutureStamp: return "future_stamp";
    case Reject::Count: break;
  }
  return "?";
}

struct ValidatorParams {
  std::uint64_t session_id = 0;
  // Per-field limits on |value| (every axis). > 0; +inf allowed (= no limit).
  double max_abs_position = 1e3;
  double max_abs_velocity = 1e3;
  double max_abs_force = 1e3;
  double max_abs_wave = 1e3;
  double max_abs_energy_J = 1e9;
  bool check_age = false;      ///< only on one host (shared monotonic clock)
  double max_age_s = 5.0;      ///< > 0
  double max_future_s = 0.01;  ///< >= 0: tolerated stamp ahead of the receive time
};

class SampleValidator {
 public:
  /// Keys: "max_abs_position", "max_abs_velocity", "max_abs_force", "max_abs_wave",
  /// "max_abs_energy_J", "max_age_s", "max_future_s".
  explicit SampleValidator(const ValidatorParams& p = {});

  /// The cause `m` would be rejected with (nullopt = acceptable), without changing any state.
  std::optional<Reject> classify(const core::StateMsg& m, std::int64_t recv_ns) const noexcept;
  /// classify(), then count the verdict; an accepted sample advances the last accepted seq.
  bool accept(const core::StateMsg& m, std::int64_t recv_ns) noexcept;

  std::uint64_t rejected(Reject r) const noexcept { return rejected_[static_cast<std::size_t>(r)]; }
  const std::array<std::uint64_t, kRejectCount>& rejected_counts() const noexcept { return rejected_; }
  std::uint64_t rejected_total() const noexcept;
  std::uint64_t accepted() const noexcept { return accepted_; }
  /// Cause of the last rejection (meaningless before the first).
  Reject last_reject() const noexcept { return last_reject_; }
  /// Sequence number of the last accepted sample; 0 before the first.
  std::uint64_t last_seq() const noexcept { return last_seq_; }
  /// Forget the last accepted sequence (e.g. the remote writer was restarted); counts kept.
  void reset_sequence() noexcept { last_seq_ = 0; }
  const ValidatorParams& params() const noexcept { return p_; }

 private:
  ValidatorParams p_;
  std::int64_t max_age_ns_;
  std::int64_t max_future_ns_;
  std::uint64_t last_seq_ = 0;
  std::uint64_t accepted_ = 0;
  Reject last_reject_ = Reject::Count;
  std::array<std::uint64_t, kRejectCount> rejected_{};
};

}  // namespace teleop::safety
