#include "teleop/core/cpu_time.hpp"

#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <thread>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/time.hpp"

namespace core = teleop::core;
using namespace std::chrono_literals;

namespace {

// The independent accounts: getrusage (user + system, µs) and the scheduler's runtime of this
// thread in /proc/thread-self/schedstat (first field, ns).
double rusage_s(int who) {
  rusage ru{};
  if (getrusage(who, &ru) != 0) return std::numeric_limits<double>::quiet_NaN();
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6; };
  return s(ru.ru_utime) + s(ru.ru_stime);
}
double schedstat_s() {  // plain open/read: an ifstream's first use costs ~100s of µs of CPU
  char buf[128] = {};
  const int fd = open("/proc/thread-self/schedstat", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::numeric_limits<double>::quiet_NaN();
  const ssize_t n = read(fd, buf, sizeof buf - 1);
  close(fd);
  long long ns = -1;
  if (n <= 0 || std::sscanf(buf, "%lld", &ns) != 1 || ns < 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(ns) * 1e-9;
}

void spin_for(std::chrono::nanoseconds d) {
  const std::int64_t end = core::mono_ns() + d.count();
  while (core::mono_ns() < end) core::cpu_relax();
}

// Spins until this thread has had `cpu` of CPU (its own clock), at most 10 s of wall time (a
// machine too loaded: the caller's checks then fail), then sleeps 2 ms (see kBoundS).
void burn_cpu(std::chrono::nanoseconds cpu) {
  const std::int64_t give_up = core::mono_ns() + core::s_to_ns(10.0);
  const std::int64_t cpu0 = core::now_ns(CLOCK_THREAD_CPUTIME_ID);
  while (core::now_ns(CLOCK_THREAD_CPUTIME_ID) - cpu0 < cpu.count() && core::mono_ns() < give_up) core::cpu_relax();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

// Both kernel accounts read the scheduler's runtime as of the thread's last accounting update
// (getrusage keeps utime + stime equal to it, truncated to µs); CPU time run since then is not in
// them yet, while the meter's clocks include it. A voluntary sleep right before each group of
// readings updates the account, so what is missing is only the calls since waking.
// getrusage: per end of the span, the µs truncation plus the calls between its reading and the
// meter's (getrusage, clock_gettime: measured 8-30 µs in all, 2 vCPUs at load 5-6, nice 19) ->
// kBoundS = 2 x 125 µs, several times that, and about 1 % of the loop thread's ~20 ms below: a
// wrong clock (the process's has the burner's 30 ms more), wrong units or a span that misses the
// loop exceed it many times over.
constexpr double kBoundS = 250e-6;
// schedstat: its span also holds the open() and read() of the /proc file at each end (measured
// 62-146 µs in all): 2 x 125 µs more.
constexpr double kProcBoundS = kBoundS + 250e-6;

}  // namespace

// The meter around a node-like loop (1 kHz, 200 cycles, each spinning 100 µs) on this thread,
// while a second thread burns 30 ms of CPU: the loop thread's figure must be this thread's
// account alone, the process figure both threads'.
TEST(CpuMeter, MatchesTheKernelsAccountsOfTheSameLoop) {
  constexpr std::uint64_t kCycles = 200;
  (void)schedstat_s();  // the first read of a /proc file costs more (page cache, dentry): not in the span
  std::this_thread::sleep_for(2ms);  // see kBoundS
  const double boot0 = core::ns_to_s(core::now_ns(CLOCK_BOOTTIME));
  const double sched0 = schedstat_s(), self0 = rusage_s(RUSAGE_SELF), thread0 = rusage_s(RUSAGE_THREAD);
  const core::CpuMeter meter;

  double burner_s = 0;  // the burner's own account, read by it after it stopped (and slept)
  std::thread burner([&burner_s] {
    const double c0 = rusage_s(RUSAGE_THREAD);
    burn_cpu(30ms);
    burner_s = rusage_s(RUSAGE_THREAD) - c0;
  });
  core::PeriodicLoop loop(1000.0);
  const core::LoopStats ls = loop.run([&](const core::Tick& t) {
    spin_for(100us);
    return t.cycle + 1 < kCycles;
  });
  burner.join();  // its time is in the process's account now (a thread's runtime is added at exit)
  std::this_thread::sleep_for(2ms);

  const core::CpuUse u = meter.read();
  const double thread1 = rusage_s(RUSAGE_THREAD), self1 = rusage_s(RUSAGE_SELF), sched1 = schedstat_s();
  const double boot1 = core::ns_to_s(core::now_ns(CLOCK_BOOTTIME));
  ASSERT_EQ(ls.cycles, kCycles);
  ASSERT_GE(burner_s, 0.030 - kBoundS) << "the burner did not get 30 ms of CPU within 10 s";

  const double thread_ru = thread1 - thread0, self_ru = self1 - self0;
  std::printf("meter - getrusage: thread %+.1f us, process %+.1f us; meter - schedstat: %+.1f us (bounds %.0f, %.0f us)\n",
              (u.thread_cpu_s - thread_ru) * 1e6, (u.process_cpu_s - self_ru) * 1e6,
              (u.thread_cpu_s - (sched1 - sched0)) * 1e6, kBoundS * 1e6, kProcBoundS * 1e6);
  EXPECT_NEAR(u.thread_cpu_s, thread_ru, kBoundS) << "loop thread vs getrusage(RUSAGE_THREAD)";
  if (std::isfinite(sched0) && std::isfinite(sched1)) {
    EXPECT_NEAR(u.thread_cpu_s, sched1 - sched0, kProcBoundS) << "loop thread vs /proc/thread-self/schedstat";
  }
  EXPECT_NEAR(u.process_cpu_s, self_ru, kBoundS) << "process vs getrusage(RUSAGE_SELF)";
  // Attribution: the burner's work is in the process figure and not in the loop thread's.
  EXPECT_NEAR(u.process_cpu_s - u.thread_cpu_s, burner_s, 2 * kBoundS);
  // The loop spun 200 x 100 µs of wall time on this thread: CPU time, unless preempted meanwhile,
  // never more than the wall time.
  EXPECT_GT(u.thread_cpu_s, 0.0);
  EXPECT_LE(u.thread_cpu_s, u.wall_s);
  // Wall: at least the 200 cycles at 1 kHz (the first one period after the start), at most the
  // span of CLOCK_BOOTTIME (monotonic plus suspend) read around the meter's readings. Not closer:
  // wall time between the readings grows with any preemption on a loaded machine, CPU time does not.
  EXPECT_GE(u.wall_s, 0.200);
  EXPECT_LE(u.wall_s, boot1 - boot0);
}

// read() on another thread still reports the starter's CPU clock: the node reads the meter on
// its loop thread, but the figure must not depend on where it is read.
TEST(CpuMeter, ThreadFigureIsTheStartingThreadsWhereverReadFrom) {
  std::promise<const core::CpuMeter*> started;
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  double worker_s = 0;
  std::thread worker([&] {
    std::this_thread::sleep_for(2ms);  // see kBoundS
    const double c0 = rusage_s(RUSAGE_THREAD);
    const core::CpuMeter m;
    burn_cpu(20ms);
    worker_s = rusage_s(RUSAGE_THREAD) - c0;
    started.set_value(&m);
    released.wait();  // blocked, no CPU, while the other thread reads m
  });
  const core::CpuMeter* m = started.get_future().get();
  const double main0 = rusage_s(RUSAGE_THREAD);
  burn_cpu(10ms);  // this thread's CPU must not show up in the worker's figure
  const core::CpuUse u = m->read();
  const double main_s = rusage_s(RUSAGE_THREAD) - main0;
  release.set_value();
  worker.join();
  EXPECT_NEAR(u.thread_cpu_s, worker_s, kBoundS);
  EXPECT_GE(main_s, 0.010 - kBoundS);
  EXPECT_GE(u.process_cpu_s, worker_s + main_s - 2 * kBoundS);
}
