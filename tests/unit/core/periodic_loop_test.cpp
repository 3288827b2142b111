#include "teleop/core/periodic_loop.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "teleop/core/error.hpp"

namespace core = teleop::core;

TEST(PeriodicLoop, RateIsValidatedByKey) {
  for (double bad : {0.0, -1.0, 100001.0, std::nan(""), HUGE_VAL}) {
    try {
      core::PeriodicLoop loop(bad);
      FAIL() << "accepted rate " << bad;
    } catch (const core::ParamError& e) {
      EXPECT_EQ(e.key(), "rate_hz");
    }
  }
  EXPECT_EQ(core::PeriodicLoop(100000.0).period_ns(), 10'000);
  EXPECT_EQ(core::PeriodicLoop(1000.0).period_ns(), 1'000'000);
  EXPECT_DOUBLE_EQ(core::PeriodicLoop(250.0).period_s(), 0.004);
}

TEST(PeriodicLoop, RunsExactlyTheCyclesTheBodyAsksFor) {
  constexpr std::uint64_t kN = 50;
  core::PeriodicLoop loop(2000.0);
  std::vector<core::Tick> ticks;
  ticks.reserve(kN);
  const auto st = loop.run([&](const core::Tick& t) {
    ticks.push_back(t);
    return t.cycle + 1 < kN;
  });
  ASSERT_EQ(ticks.size(), kN);
  EXPECT_EQ(st.cycles, kN);
  EXPECT_EQ(loop.stats().cycles, kN);
  EXPECT_DOUBLE_EQ(st.period_s, 0.0005);
  EXPECT_EQ(ticks[0].t_s, 0.0);
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const auto& t = ticks[i];
    EXPECT_EQ(t.cycle, i);
    EXPECT_GE(t.woke_ns, t.scheduled_ns);  // an absolute sleep never returns early
    EXPECT_EQ(t.lateness_ns, t.woke_ns - t.scheduled_ns);
    EXPECT_DOUBLE_EQ(t.t_s, core::ns_to_s(t.scheduled_ns - ticks[0].scheduled_ns));
    if (i > 0) {
      // Deadlines stay on the grid (no drift); a gap is only ever whole periods (skip-ahead).
      const auto step = t.scheduled_ns - ticks[i - 1].scheduled_ns;
      EXPECT_GE(step, loop.period_ns());
      EXPECT_EQ(step % loop.period_ns(), 0);
    }
  }
}

TEST(PeriodicLoop, RecordsLatenessOfEveryCycle) {
  core::PeriodicLoop loop(1000.0);
  std::int64_t max_seen = 0;
  const auto st = loop.run([&](const core::Tick& t) {
    max_seen = std::max(max_seen, t.lateness_ns);
    return t.cycle < 19;
  });
  EXPECT_EQ(st.cycles, 20u);
  EXPECT_EQ(st.lateness_max_ns, max_seen);  // the maximum is exact
  EXPECT_GE(st.lateness_p50_ns, 0);
  EXPECT_LE(st.lateness_p50_ns, st.lateness_p99_ns);
  EXPECT_LE(st.lateness_p99_ns, st.lateness_max_ns);
}

TEST(PeriodicLoop, StopFlagEndsTheLoopBeforeTheNextBody) {
  std::atomic<bool> stop{false};
  core::PeriodicLoop loop(5000.0, &stop);
  std::uint64_t calls = 0;
  loop.run([&](const core::Tick& t) {
    ++calls;
    if (t.cycle == 5) stop.store(true);
    return t.cycle < 100000;  // bound in case the flag were ignored
  });
  EXPECT_EQ(calls, 6u);
}

TEST(PeriodicLoop, StopFlagFromAnotherThread) {
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> calls{0};
  core::PeriodicLoop loop(5000.0);
  loop.set_stop_flag(&stop);
  std::thread stopper([&] {
    while (calls.load() < 10) std::this_thread::yield();
    stop.store(true);
  });
  const auto st = loop.run([&](const core::Tick& t) {
    calls.store(t.cycle + 1);
    return t.cycle < 1'000'000;
  });
  stopper.join();
  EXPECT_GE(st.cycles, 10u);
  EXPECT_LT(st.cycles, 1'000'000u);
}

TEST(PeriodicLoop, OverrunSkipsAheadInsteadOfBursting) {
  core::PeriodicLoop loop(1000.0);
  std::vector<core::Tick> ticks;
  std::int64_t slow_end_ns = 0;
  const auto st = loop.run([&](const core::Tick& t) {
    ticks.push_back(t);
    if (t.cycle == 2) {  // take 3.5 periods: certainly past the next deadline
      core::sleep_until_ns(t.scheduled_ns + 3'500'000);
      slow_end_ns = core::mono_ns();
    }
    return t.cycle < 5;
  });
  ASSERT_EQ(ticks.size(), 6u);
  EXPECT_GE(st.overruns, 1u);
  EXPECT_GE(st.skipped_deadlines, 3u);
  const auto& slow = ticks[2];
  const auto& after = ticks[3];
  // The next cycle is the first grid point after the slow body finished, not a catch-up burst.
  EXPECT_GT(after.scheduled_ns, slow_end_ns);
  EXPECT_EQ((after.scheduled_ns - slow.scheduled_ns) % loop.period_ns(), 0);
  EXPECT_GE(after.scheduled_ns - slow.scheduled_ns, 4 * loop.period_ns());
  EXPECT_EQ(after.cycle, 3u);  // cycle counts bodies, without gaps
}

TEST(PeriodicLoop, StatisticsRestartWithEachRun) {
  core::PeriodicLoop loop(5000.0);
  loop.run([](const core::Tick& t) { return t.cycle < 9; });
  EXPECT_EQ(loop.stats().cycles, 10u);
  loop.run([](const core::Tick& t) { return t.cycle < 2; });
  EXPECT_EQ(loop.stats().cycles, 3u);
}

namespace {
std::atomic<int> g_signals{0};
void count_signal(int) { g_signals.fetch_add(1); }
}  // namespace

TEST(SleepUntil, SignalsDoNotShortenTheSleep) {
  // A handler installed without SA_RESTART makes clock_nanosleep return EINTR on every signal.
  struct sigaction sa {}, old {};
  sa.sa_handler = count_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  ASSERT_EQ(sigaction(SIGUSR1, &sa, &old), 0);
  g_signals = 0;

  std::atomic<bool> sleeping{false}, done{false};
  int rc = -1;
  std::int64_t deadline = 0, woke = 0;
  std::thread sleeper([&] {
    deadline = core::mono_ns() + 60'000'000;  // 60 ms
    sleeping = true;
    rc = core::sleep_until_ns(deadline);
    woke = core::mono_ns();
    done = true;
  });
  while (!sleeping) std::this_thread::yield();
  for (int i = 0; i < 200 && !done; ++i) {  // bounded
    pthread_kill(sleeper.native_handle(), SIGUSR1);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  sleeper.join();
  sigaction(SIGUSR1, &old, nullptr);
  EXPECT_EQ(rc, 0);
  EXPECT_GE(woke, deadline);
  EXPECT_GT(g_signals.load(), 0);
}

TEST(LatencyHistogram, PercentilesWithinBucketResolution) {
  core::LatencyHistogram h;
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.percentile_ns(0.5), 0);
  // 1..100 ns: exact region.
  for (int i = 1; i <= 100; ++i) h.record(i);
  EXPECT_EQ(h.percentile_ns(0.5), 50);
  EXPECT_EQ(h.percentile_ns(0.99), 99);
  EXPECT_EQ(h.percentile_ns(1.0), 100);
  EXPECT_EQ(h.max_ns(), 100);
  h.reset();
  // 1..10000 us in ns: log region, error <= 1/128 of the value.
  for (std::int64_t i = 1; i <= 10000; ++i) h.record(i * 1000);
  EXPECT_EQ(h.count(), 10000u);
  EXPECT_NEAR(static_cast<double>(h.percentile_ns(0.5)), 5000e3, 5000e3 / 128);
  EXPECT_NEAR(static_cast<double>(h.percentile_ns(0.99)), 9900e3, 9900e3 / 128);
  EXPECT_EQ(h.max_ns(), 10'000'000);
  EXPECT_LE(h.percentile_ns(1.0), h.max_ns());
  // Out-of-range inputs are clamped, never out of bounds.
  h.record(-5);
  h.record(std::int64_t{1} << 60);
  EXPECT_EQ(h.count(), 10002u);
  EXPECT_EQ(h.max_ns(), std::int64_t{1} << 60);
}
