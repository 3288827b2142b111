#pragma once
// Wall and CPU time of a stretch of code, e.g. a node's control loop: where an emulated or loaded
// machine cannot keep the rate, what one cycle costs (`cpu` in <role>.json, docs/metrics.md).
//
// Over the span from the constructor to read():
//   wall_s         CLOCK_MONOTONIC;
//   process_cpu_s  CLOCK_PROCESS_CPUTIME_ID: user + system time of every thread of the process
//                  (DDS's receive threads, the CSV logger's, threads that ended meanwhile);
//   thread_cpu_s   user + system time of the thread that constructed the meter alone (its CPU
//                  clock from pthread_getcpuclockid, so read() may run on another thread while that
//                  one lives).
// All three come from the scheduler's runtime accounts (ns), not from tick sampling.
#include <pthread.h>

#include <cstdint>
#include <ctime>

namespace teleop::core {

struct CpuUse {
  double wall_s = 0, process_cpu_s = 0, thread_cpu_s = 0;
};

class CpuMeter {
 public:
  /// Starts now, for the calling thread.
  CpuMeter() noexcept;
  /// Wall and CPU time since construction.
  CpuUse read() const noexcept;

 private:
  clockid_t thread_clock_ = CLOCK_THREAD_CPUTIME_ID;
  std::int64_t wall0_ = 0, process0_ = 0, thread0_ = 0;
};

}  // namespace teleop::core
