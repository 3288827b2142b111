#include "param_key.hpp"
#include "teleop/safety/watchdog.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "alloc_probe.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"

using namespace teleop;
using namespace teleop::safety;

namespace {
constexpr std::int64_t kMs = 1'000'000;

WatchdogParams params(double stale_s, double deadline_s, double lease_s, double recovery_s = 0.0) {
  WatchdogParams p;
  p.stale_timeout_s = stale_s;
  p.deadline_s = deadline_s;
  p.lease_s = lease_s;
  p.recovery_s = recovery_s;
  return p;
}
}  // namespace

TEST(Watchdog, HealthyLinkStaysOk) {
  Watchdog w;
  LinkCounters c{3, 0, 1};  // counts from before the run are the baseline, not a trip
  for (std::int64_t t = 0; t < 1000 * kMs; t += kMs) {
    ASSERT_EQ(w.step(t, t, c), LinkLoss::None);
    ASSERT_TRUE(w.link_ok());
  }
  EXPECT_EQ(w.trips_total(), 0u);
}

TEST(Watchdog, NoSampleYetIsNotOkButNotATrip) {
  Watchdog w;
  for (std::int64_t t = 0; t < 500 * kMs; t += kMs) {
    ASSERT_EQ(w.step(t, Watchdog::kNoSample, {}), LinkLoss::None);
    ASSERT_FALSE(w.link_ok());
  }
  EXPECT_EQ(w.trips_total(), 0u);
}

TEST(Watchdog, StaleTripsAtTheFirstCycleBeyondTheTimeout) {
  Watchdog w(params(0.05, 0.0, 0.0));
  const std::int64_t last = 100 * kMs;
  std::int64_t t = 0;
  for (; t <= last; t += kMs) ASSERT_EQ(w.step(t, t, {}), LinkLoss::None);
  for (; t <= last + 50 * kMs; t += kMs) ASSERT_EQ(w.step(t, last, {}), LinkLoss::None) << t;  // == timeout: still ok
  EXPECT_EQ(w.step(t, last, {}), LinkLoss::Stale);
  EXPECT_TRUE(w.just_tripped());
  EXPECT_FALSE(w.link_ok());
  EXPECT_EQ(w.trip_ns(), last + 51 * kMs);
  EXPECT_EQ(w.trips(LinkLoss::Stale), 1u);
  t += kMs;
  EXPECT_EQ(w.step(t, last, {}), LinkLoss::Stale);  // latched, not re-counted
  EXPECT_FALSE(w.just_tripped());
  EXPECT_EQ(w.trips(LinkLoss::Stale), 1u);
}

TEST(Watchdog, DeadlineMissTripsOnTheCounterEdge) {
  Watchdog w(params(1.0, 0.02, 0.05));
  LinkCounters c;
  EXPECT_EQ(w.step(0, 0, c), LinkLoss::None);
  EXPECT_EQ(w.step(kMs, kMs, c), LinkLoss::None);
  c.deadline_missed_total = 1;
  EXPECT_EQ(w.step(2 * kMs, kMs, c), LinkLoss::DeadlineMissed);  // long before the 1 s stale timeout
  EXPECT_EQ(w.trips(LinkLoss::DeadlineMissed), 1u);
}

TEST(Watchdog, LivelinessTripsOnLostTotalOrNotAliveEdge) {
  {
    Watchdog w(params(1.0, 0.02, 0.05));
    LinkCounters c;
    w.step(0, 0, c);
    c.liveliness_lost_total = 1;
    EXPECT_EQ(w.step(kMs, 0, c), LinkLoss::LivelinessLost);
  }
  {
    Watchdog w(params(1.0, 0.02, 0.05));
    LinkCounters c;
    w.step(0, 0, c);
    c.liveliness_not_alive = 1;
    EXPECT_EQ(w.step(kMs, 0, c), LinkLoss::LivelinessLost);
  }
}

TEST(Watchdog, DisabledQosCountersAreIgnored) {
  Watchdog w(params(1.0, 0.0, 0.0));
  LinkCounters c;
  w.step(0, 0, c);
  c = {5, 2, 7};
  EXPECT_EQ(w.step(kMs, kMs, c), LinkLoss::None);
}

TEST(Watchdog, SimultaneousCausesReportLivelinessThenDeadlineThenStale) {
  Watchdog w(params(0.01, 0.02, 0.05));
  w.step(0, 0, {});
  EXPECT_EQ(w.step(20 * kMs, 0, {1, 1, 1}), LinkLoss::LivelinessLost);
  Watchdog v(params(0.01, 0.02, 0.05));
  v.step(0, 0, {});
  EXPECT_EQ(v.step(20 * kMs, 0, {1, 0, 0}), LinkLoss::DeadlineMissed);
}

TEST(Watchdog, CountersGoingDownAreANewBaselineNotATrip) {
  Watchdog w(params(1.0, 0.02, 0.05));
  w.step(0, 0, {10, 1, 4});
  EXPECT_EQ(w.step(kMs, kMs, {0, 0, 0}), LinkLoss::None);  // reader re-created
  EXPECT_EQ(w.step(2 * kMs, 2 * kMs, {1, 0, 0}), LinkLoss::DeadlineMissed);
  Watchdog v(params(1.0, 0.02, 0.05));
  v.step(0, 0, {});
  v.rebase({7, 0, 3});
  EXPECT_EQ(v.step(kMs, kMs, {7, 0, 3}), LinkLoss::None);
}

TEST(Watchdog, RecoversOnlyOnASampleReceivedAfterTheTrip) {
  Watchdog w(params(0.01, 0.0, 0.0));
  w.step(0, 0, {});
  ASSERT_EQ(w.step(11 * kMs, 0, {}), LinkLoss::Stale);
  // A sample received before the trip (delivered late) is no evidence of recovery.
  EXPECT_EQ(w.step(12 * kMs, 11 * kMs, {}), LinkLoss::Stale);
  EXPECT_EQ(w.step(13 * kMs, 13 * kMs, {}), LinkLoss::None);
  EXPECT_TRUE(w.link_ok());
}

TEST(Watchdog, RecoveryTimeMustBeHealthyThroughout) {
  Watchdog w(params(0.05, 0.02, 0.05, 0.01));
  LinkCounters c;
  w.step(0, 0, c);
  c.deadline_missed_total = 1;
  ASSERT_EQ(w.step(kMs, 0, c), LinkLoss::DeadlineMissed);
  std::int64_t t = 2 * kMs;
  for (int k = 0; k < 5; ++k, t += kMs) ASSERT_EQ(w.step(t, t, c), LinkLoss::DeadlineMissed);
  c.deadline_missed_total = 2;  // a new miss restarts the recovery clock
  ASSERT_EQ(w.step(t, t, c), LinkLoss::DeadlineMissed);
  t += kMs;
  const std::int64_t healthy_from = t;
  for (; t < healthy_from + 10 * kMs; t += kMs) ASSERT_EQ(w.step(t, t, c), LinkLoss::DeadlineMissed) << t;
  EXPECT_EQ(w.step(t, t, c), LinkLoss::None);
  EXPECT_EQ(w.trips(LinkLoss::DeadlineMissed), 1u);
}

// The stated bound, with a simulated clock: after the last valid sample (t_last) the watchdog
// trips within max(stale_timeout, deadline + lease) + dt — and in fact within stale_timeout + dt —
// whatever the failure: the writer crashes (all DDS statuses fire, possibly late), the network
// partitions (deadline misses, no liveliness news), or samples keep coming but are all invalid
// (DDS sees nothing wrong).
TEST(Watchdog, DetectionLatencyIsWithinTheStatedBoundForEveryFailureMode) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double dts[] = {1e-4, 5e-4, 1e-3, 2e-3};
  int counts[4] = {};
  for (int trial = 0; trial < 3000; ++trial) {
    const double dt = dts[trial % 4];
    const std::int64_t dt_ns = core::s_to_ns(dt);
    const double T = 0.005 + 0.2 * u01(rng);
    const double D = u01(rng) < 0.2 ? 0.0 : 0.002 + 0.1 * u01(rng);
    const double L = u01(rng) < 0.2 ? 0.0 : 0.005 + 0.2 * u01(rng);
    const int mode = trial % 3;  // 0 crash, 1 partition, 2 invalid samples only
    const std::int64_t lag_ns = core::s_to_ns(0.05 * u01(rng));  // DDS status reported late
    Watchdog w(params(T, D, L));
    const std::int64_t t_last = dt_ns * (1 + static_cast<std::int64_t>(u01(rng) * 500));
    const std::int64_t D_ns = core::s_to_ns(D), L_ns = core::s_to_ns(L);
    std::int64_t detect = -1;
    for (std::int64_t now = 0; now < t_last + core::s_to_ns(1.0); now += dt_ns) {
      const bool up = now <= t_last;
      const std::int64_t last = up ? now : t_last;
      LinkCounters c;
      const std::int64_t silent = now - t_last - lag_ns;  // as the DDS reports it
      if (!up && mode != 2 && D_ns > 0 && silent > 0) c.deadline_missed_total = static_cast<std::uint64_t>(silent / D_ns);
      if (!up && mode == 0 && L_ns > 0 && silent >= L_ns) {
        c.liveliness_lost_total = 1;
        c.liveliness_not_alive = 1;
      }
      const LinkLoss l = w.step(now, last, c);
      if (up) {
        ASSERT_EQ(l, LinkLoss::None) << "false trip, trial " << trial;
      }
      if (l != LinkLoss::None) {
        detect = now;
        break;
      }
    }
    ASSERT_GE(detect, 0) << "never detected, trial " << trial;
    const double latency = core::ns_to_s(detect - t_last);
    ASSERT_LE(latency, w.detection_bound_s(dt) + 1e-12) << "trial " << trial;
    ASSERT_LE(latency, T + dt + 1e-12) << "trial " << trial;
    ++counts[static_cast<int>(w.cause())];
  }
  // Every cause occurred in the sample, so the bound was checked for each path.
  EXPECT_GT(counts[static_cast<int>(LinkLoss::DeadlineMissed)], 100);
  EXPECT_GT(counts[static_cast<int>(LinkLoss::LivelinessLost)], 50);
  EXPECT_GT(counts[static_cast<int>(LinkLoss::Stale)], 100);
}

TEST(Watchdog, BoundFormula) {
  Watchdog w(params(0.05, 0.02, 0.05));
  EXPECT_DOUBLE_EQ(w.detection_bound_s(0.001), 0.071);
  Watchdog v(params(0.2, 0.02, 0.05));
  EXPECT_DOUBLE_EQ(v.detection_bound_s(0.001), 0.201);
}

TEST(Watchdog, ResetForgetsTheTripButKeepsCounts) {
  Watchdog w(params(0.01, 0.0, 0.0));
  w.step(0, 0, {});
  w.step(20 * kMs, 0, {});
  ASSERT_EQ(w.cause(), LinkLoss::Stale);
  w.reset();
  EXPECT_EQ(w.cause(), LinkLoss::None);
  EXPECT_EQ(w.trips(LinkLoss::Stale), 1u);
  EXPECT_EQ(w.step(21 * kMs, 21 * kMs, {}), LinkLoss::None);
}

TEST(Watchdog, ParamsAreValidatedByKey) {
  EXPECT_EQ(key_of([] { Watchdog w(params(-0.1, 0.02, 0.05)); }), "stale_timeout_s");
  EXPECT_EQ(key_of([] { Watchdog w(params(0.0, 0.02, 0.05)); }), "stale_timeout_s");
  EXPECT_EQ(key_of([] { Watchdog w(params(0.05, -1.0, 0.05)); }), "deadline_s");
  EXPECT_EQ(key_of([] { Watchdog w(params(0.05, 0.02, std::numeric_limits<double>::quiet_NaN())); }), "lease_s");
  EXPECT_EQ(key_of([] { Watchdog w(params(0.05, 0.02, 0.05, -0.01)); }), "recovery_s");
  EXPECT_EQ(key_of([] { Watchdog w; }), "<no throw>");
}

TEST(Watchdog, StepDoesNotAllocate) {
  Watchdog w;
  const std::uint64_t a0 = probe::allocations();
  LinkCounters c;
  for (std::int64_t k = 0; k < 5000; ++k) {
    if (k % 300 == 0) ++c.deadline_missed_total;
    w.step(k * kMs, k % 1000 < 900 ? k * kMs : Watchdog::kNoSample, c);
  }
  EXPECT_EQ(probe::allocations(), a0);
  EXPECT_GT(w.trips_total(), 0u);
}
