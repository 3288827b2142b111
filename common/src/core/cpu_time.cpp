#include "teleop/core/cpu_time.hpp"

#include "teleop/core/time.hpp"

namespace teleop::core {

CpuMeter::CpuMeter() noexcept {
  // Cannot fail for the calling thread; should it, the calling thread's own clock still is right
  // whenever read() runs on this same thread.
  if (pthread_getcpuclockid(pthread_self(), &thread_clock_) != 0) thread_clock_ = CLOCK_THREAD_CPUTIME_ID;
  wall0_ = mono_ns();
  process0_ = now_ns(CLOCK_PROCESS_CPUTIME_ID);
  thread0_ = now_ns(thread_clock_);
}

CpuUse CpuMeter::read() const noexcept {
  const std::int64_t thread1 = now_ns(thread_clock_), process1 = now_ns(CLOCK_PROCESS_CPUTIME_ID), wall1 = mono_ns();
  return {ns_to_s(wall1 - wall0_), ns_to_s(process1 - process0_), ns_to_s(thread1 - thread0_)};
}

}  // namespace teleop::core
