#pragma once
// Real-time setup of the calling thread: SCHED_FIFO, locked memory, timer slack, CPU affinity.
// Every step is best effort: a refusal (no CAP_SYS_NICE, memlock limit, ...) does not throw, the
// loop just runs with worse wake-up lateness, and the report carries ONE human-readable warning
// that the caller logs once (docs/architecture.md "Live loops": "SCHED_FIFO and mlockall when permitted, a clear warning
// when not"). Call it at start-up on the thread that will run the PeriodicLoop, never in the loop.
#include <string>

namespace teleop::core {

struct RealtimeOptions {
  bool fifo = true;          ///< request SCHED_FIFO for the calling thread (false: leave policy alone)
  int priority = 80;         ///< SCHED_FIFO priority, 1..99 (checked only when fifo)
  bool lock_memory = true;   ///< mlockall(MCL_CURRENT | MCL_FUTURE) and pre-fault some stack
  int cpu = -1;              ///< pin the calling thread to this CPU; -1 = leave affinity alone
  long timer_slack_ns = 1;   ///< PR_SET_TIMERSLACK for the calling thread; <= 0 leaves it alone
                             ///< (the kernel ignores slack for SCHED_FIFO threads anyway)
};

/// What apply_realtime actually achieved (read back from the kernel, not assumed).
struct RealtimeReport {
  bool fifo_applied = false;
  int policy = 0;                 ///< SCHED_* of the calling thread after the call
  int priority = 0;               ///< its sched_priority after the call
  bool memory_locked = false;
  bool timer_slack_applied = false;
  long timer_slack_ns = 0;        ///< PR_GET_TIMERSLACK after the call
  bool affinity_applied = false;
  int cpu = -1;                   ///< the CPU pinned to, -1 when not pinned
  /// Empty when everything requested succeeded; otherwise one line naming each refusal, its errno,
  /// the consequence and the fix, e.g. "SCHED_FIFO refused (EPERM): running SCHED_OTHER; ...".
  std::string warning;

  bool ok() const noexcept { return warning.empty(); }
  /// "SCHED_FIFO/80", "SCHED_OTHER", ... (for logs and the bench's "policy" field).
  std::string policy_string() const;
};

/// Applies `opt` to the calling thread (and, for mlockall, the process). Throws ParamError
/// ("priority", "cpu") only for options that can never work (priority outside 1..99, cpu < -1);
/// every refusal by the kernel is reported, not thrown.
RealtimeReport apply_realtime(const RealtimeOptions& opt);

/// "EPERM", "ENOMEM", ... for an errno value (falls back to the number).
std::string errno_name(int err);

}  // namespace teleop::core
