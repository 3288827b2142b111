#pragma once
// Real-time setup of the calling thread: SCHED_FIFO, locked memory, timer slack, CPU affinity;
// and of the machine while a loop runs: a CPU wake-up latency request (CpuLatencyRequest).
// Every step is best effort: a refusal (no CAP_SYS_NICE, memlock limit, ...) does not throw, the
// loop just runs with worse wake-up lateness, and the report carries ONE human-readable warning
// that the caller logs once (docs/architecture.md "Live loops": "SCHED_FIFO and mlockall when permitted, a clear warning
// when not"). Call it at start-up on the thread that will run the PeriodicLoop, never in the loop.
#include <string>
#include <vector>

namespace teleop::core {

struct RealtimeOptions {
  bool fifo = true;          ///< request SCHED_FIFO for the calling thread (false: leave policy alone)
  int priority = 80;         ///< SCHED_FIFO priority, 1..99 (checked only when fifo)
  bool lock_memory = true;   ///< mlockall(MCL_CURRENT | MCL_FUTURE) and pre-fault some stack
  int cpu = -1;              ///< pin the calling thread to this CPU; -1 = leave affinity alone
  long timer_slack_ns = 1;   ///< PR_SET_TIMERSLACK for the calling thread; <= 0 leaves it alone
                             ///< (the kernel ignores slack for SCHED_FIFO threads anyway)
  /// CPU wake-up latency the process asks of the whole machine while it runs, microseconds
  /// (a CpuLatencyRequest the caller holds; apply_realtime does not read it); -1 = no request.
  int cpu_latency_us = 0;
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

/// The largest cpu_latency_us accepted (1 s: anything above asks for nothing a loop would notice).
inline constexpr int kMaxCpuLatency_us = 1'000'000;

/// A PM QoS CPU latency request, held for the object's lifetime: the kernel keeps every idle CPU
/// in states it can leave within `latency_us` (0: polling idle, no C-state and, in a VM, no HLT
/// exit to the hypervisor) until the file descriptor closes. Why: a thread woken from a deep
/// C-state, or from a halted vCPU, is hundreds of us late, which SCHED_FIFO does not change
/// (measured with cyclictest on a 2-vCPU VM: wake-up p99 228-270 us without, 50-70 us with a
/// request of 0; docs/delay.md "CPU wake-up latency"). The request is system-wide and lasts only
/// while the process lives (the kernel drops it when the descriptor closes, crash included); the
/// effective target is the minimum of all holders'. Cost: idle CPUs stay busy-polling.
///
/// Best effort like apply_realtime: a refusal (not root: EACCES; no PM QoS: ENOENT) is a warning,
/// never an error. Throws ParamError("cpu_latency_us") only for a value outside -1..kMaxCpuLatency_us.
class CpuLatencyRequest {
 public:
  CpuLatencyRequest() = default;  ///< holds nothing
  /// `latency_us` -1 holds nothing; `path` is the PM QoS device (another file only in tests).
  explicit CpuLatencyRequest(int latency_us, const std::string& path = "/dev/cpu_dma_latency");
  ~CpuLatencyRequest();
  CpuLatencyRequest(CpuLatencyRequest&& o) noexcept;
  CpuLatencyRequest& operator=(CpuLatencyRequest&& o) noexcept;
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;

  bool held() const noexcept { return fd_ >= 0; }
  int latency_us() const noexcept { return latency_us_; }  ///< the value asked for (-1: none)
  /// Empty when held or not asked for; otherwise one line: the refusal, its errno, consequence, fix.
  const std::string& warning() const noexcept { return warning_; }
  /// "cpu latency 0 us", "cpu latency not requested", "cpu latency refused" (for logs).
  std::string describe() const;

 private:
  int fd_ = -1;
  int latency_us_ = -1;
  std::string warning_;
};

/// Keeps the calling thread (and so every thread and process it creates meanwhile: they inherit its
/// mask) off `avoid_cpus` until destroyed, then restores its mask. Why: a helper's threads (the
/// live view's DDS and HTTP threads) must not share a CPU with a pinned control loop, where on a
/// non-preemptible kernel a SCHED_OTHER thread inside a system call delays the loop's wake-up.
/// Does nothing when `avoid_cpus` is empty or would leave no allowed CPU (then `applied()` is false).
class ScopedCpuAvoidance {
 public:
  explicit ScopedCpuAvoidance(const std::vector<int>& avoid_cpus);
  ~ScopedCpuAvoidance();
  ScopedCpuAvoidance(const ScopedCpuAvoidance&) = delete;
  ScopedCpuAvoidance& operator=(const ScopedCpuAvoidance&) = delete;
  bool applied() const noexcept { return applied_; }
  /// The CPUs the thread may use meanwhile, as a taskset list ("0,2-3"); the old mask's when not applied.
  const std::string& cpus() const noexcept { return cpus_; }

 private:
  bool applied_ = false;
  std::string cpus_;
  std::vector<unsigned char> old_;  // the saved cpu_set_t, as bytes (no <sched.h> in this header)
};

/// "EPERM", "ENOMEM", ... for an errno value (falls back to the number).
std::string errno_name(int err);

}  // namespace teleop::core
