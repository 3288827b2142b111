#pragma once
// Safety state machine of one node (docs/architecture.md "Safety"):
//
//     idle --remote_valid--> aligning --aligned--> engaged
//       aligning/engaged --remote_stale | link_lost(reason)--> safe
//       any (but fault) --device_fault--> fault --device_ok--> safe
//       safe --remote_valid--> aligning            (recovery always re-aligns: no jump)
//       any --estop--> safe, latched: remote_valid is ignored until reset()
//
// Full table (– = ignored, state unchanged, nothing logged):
//
//     state     | remote_valid | remote_stale, link_lost | aligned | device_fault | device_ok | estop        | reset
//     Idle      | Aligning*    | –                       | –       | Fault        | –         | Safe + latch | unlatch
//     Aligning  | –            | Safe                    | Engaged | Fault        | –         | Safe + latch | unlatch
//     Engaged   | –            | Safe                    | –       | Fault        | –         | Safe + latch | unlatch
//     Fault     | –            | –                       | –       | –            | Safe      | latch        | unlatch
//     Safe      | Aligning*    | –                       | –       | Fault        | –         | latch        | unlatch
//     (* only when the e-stop latch is clear)
//
// Fault is left only through Safe, so a node whose device recovers re-aligns before it engages.
// Every state change and every change of the e-stop latch (from == to then) is appended to a
// fixed-capacity ring (TransitionLog) with its time, cause enum and a static detail string.
// Nothing here allocates or throws after construction.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "teleop/safety/types.hpp"

namespace teleop::safety {

/// One log entry. `detail` has static storage duration (never owned, never freed).
struct Transition {
  double t_s = 0.0;
  NodeState from = NodeState::Idle;
  NodeState to = NodeState::Idle;
  Cause cause = Cause::RemoteValid;
  const char* detail = "";
};

/// Fixed-capacity ring of transitions; when full the oldest entry is overwritten (and counted).
class TransitionLog {
 public:
  /// Throws core::ParamError("log_capacity") when capacity == 0.
  explicit TransitionLog(std::size_t capacity);

  std::size_t capacity() const noexcept { return buf_.size(); }
  /// Entries currently held (<= capacity()).
  std::size_t size() const noexcept { return total_ < buf_.size() ? static_cast<std::size_t>(total_) : buf_.size(); }
  bool empty() const noexcept { return total_ == 0; }
  /// Entries ever recorded; entry number n (0-based, global) is held iff total()-size() <= n < total().
  std::uint64_t total() const noexcept { return total_; }
  /// Entries lost to overwriting.
  std::uint64_t overwritten() const noexcept { return total_ - size(); }
  /// i-th held entry, oldest first, 0 <= i < size() (unchecked).
  const Transition& operator[](std::size_t i) const noexcept;
  /// Global entry number n, or nullptr when not (or no longer) held. Lets a reader fetch only the
  /// entries recorded since it last looked: for (n = seen; n < total(); ++n) at(n).
  const Transition* at(std::uint64_t n) const noexcept;
  /// Newest entry (unchecked: requires !empty()).
  const Transition& back() const noexcept { return *at(total_ - 1); }

  void push(const Transition& t) noexcept;
  void clear() noexcept { total_ = 0; }

 private:
  std::vector<Transition> buf_;  // sized once in the constructor
  std::uint64_t total_ = 0;
};

struct StateMachineParams {
  std::size_t log_capacity = 256;  ///< >= 1
};

/// Everything the node observed this cycle, applied by StateMachine::step() in a fixed order.
struct CycleInputs {
  double t_s = 0.0;
  bool estop = false;            ///< e-stop requested (ControlCommand::Estop, a button, ...)
  bool reset = false;            ///< operator reset: clears the e-stop latch
  bool device_ok = true;         ///< device read/write status this cycle
  const char* device_detail = nullptr;  ///< static string (e.g. hw::to_string(status).data()); null = cause name
  LinkLoss link = LinkLoss::None;       ///< Watchdog::step() result
  bool remote_valid = false;     ///< a fresh, valid remote sample is available (Watchdog::link_ok())
  bool aligned = false;          ///< Aligner::aligned() from this cycle
};

class StateMachine {
 public:
  /// Keys: "log_capacity".
  explicit StateMachine(const StateMachineParams& p = {});

  // Single events. Each returns true when the state (or the e-stop latch) changed. `detail` must
  // be a NUL-terminated string with static storage duration; null means to_string(cause).
  bool remote_valid(double t_s) noexcept;
  bool remote_stale(double t_s) noexcept;
  bool aligned(double t_s) noexcept;
  bool device_fault(double t_s, const char* detail = nullptr) noexcept;
  bool device_ok(double t_s) noexcept;
  bool estop(double t_s, const char* detail = nullptr) noexcept;
  bool link_lost(double t_s, LinkLoss reason) noexcept;
  bool reset(double t_s) noexcept;

  /// One cycle's worth of events, in this order (earlier ones win a conflict):
  ///   reset, estop, device (device_fault if !device_ok else device_ok),
  ///   link (link_lost(link) if link != None, else remote_valid if remote_valid, else remote_stale),
  ///   aligned — honoured only if the state was already Aligning when step() was entered, so an
  ///   aligner flag left over from an earlier alignment can never skip a fresh one.
  /// Several transitions may happen in one call (e.g. fault -> safe -> aligning); all are logged.
  NodeState step(const CycleInputs& in) noexcept;

  NodeState state() const noexcept { return state_; }
  bool estop_latched() const noexcept { return latched_; }
  /// State changes since construction (latch-only log entries are not counted).
  std::uint64_t transitions() const noexcept { return transitions_; }
  /// Time of the last state change (0 before the first).
  double since_s() const noexcept { return since_s_; }
  const TransitionLog& log() const noexcept { return log_; }

 private:
  void go(NodeState to, double t_s, Cause c, const char* detail) noexcept;
  void note(double t_s, Cause c, const char* detail) noexcept;  // latch change, state unchanged

  NodeState state_ = NodeState::Idle;
  bool latched_ = false;
  std::uint64_t transitions_ = 0;
  double since_s_ = 0.0;
  TransitionLog log_;
};

}  // namespace teleop::safety
