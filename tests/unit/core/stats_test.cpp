#include "teleop/core/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "teleop/core/error.hpp"

namespace core = teleop::core;

TEST(Percentile, LinearInterpolationBetweenClosestRanks) {
  const std::vector<double> v{4, 1, 3, 2};  // sorted: 1 2 3 4
  EXPECT_DOUBLE_EQ(core::percentile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(core::percentile(v, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(core::percentile(v, 0.5), 2.5);        // h = 1.5
  EXPECT_DOUBLE_EQ(core::percentile(v, 0.25), 1.75);      // h = 0.75
  EXPECT_DOUBLE_EQ(core::percentile(v, 0.99), 3.97);      // h = 2.97
  EXPECT_DOUBLE_EQ(core::percentile({7.0}, 0.3), 7.0);
}

TEST(Percentile, MatchesNumpyOnALargerSample) {
  // numpy.percentile(np.arange(1, 101), [50, 90, 99]) == [50.5, 90.1, 99.01]
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  EXPECT_NEAR(core::percentile(v, 0.50), 50.5, 1e-12);
  EXPECT_NEAR(core::percentile(v, 0.90), 90.1, 1e-12);
  EXPECT_NEAR(core::percentile(v, 0.99), 99.01, 1e-12);
  const std::vector<double> qs{0.5, 0.9, 0.99};
  const auto p = core::percentiles(v, qs);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[1], 90.1, 1e-12);
}

TEST(Percentile, IgnoresNanAndReportsEmptyAsNan) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_DOUBLE_EQ(core::percentile({nan, 1.0, 3.0, nan}, 0.5), 2.0);
  EXPECT_TRUE(std::isnan(core::percentile({}, 0.5)));
  EXPECT_TRUE(std::isnan(core::percentile({nan}, 0.5)));
}

TEST(Percentile, RejectsFractionOutsideUnitInterval) {
  try {
    core::percentile({1.0}, 99.0);  // a caller who meant "99th" gets told
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "q");
  }
  EXPECT_THROW(core::percentile({1.0}, -0.1), core::ParamError);
  EXPECT_THROW(core::percentile({1.0}, std::nan("")), core::ParamError);
}

TEST(Rms, OfKnownSignals) {
  const std::vector<double> c{-3, 3, -3, 3};
  EXPECT_DOUBLE_EQ(core::rms(c), 3.0);
  // A sampled sine over whole periods has RMS amplitude / sqrt(2).
  std::vector<double> s;
  for (int i = 0; i < 1000; ++i) s.push_back(2.0 * std::sin(2 * M_PI * i / 100.0));
  EXPECT_NEAR(core::rms(s), 2.0 / std::sqrt(2.0), 1e-9);
  EXPECT_EQ(core::rms({}), 0.0);
  EXPECT_TRUE(std::isnan(core::rms(std::vector<double>{1.0, std::nan("")})));
}

TEST(MaxAbs, PicksLargestMagnitude) {
  EXPECT_EQ(core::max_abs(std::vector<double>{1, -7, 3}), 7.0);
  EXPECT_EQ(core::max_abs({}), 0.0);
  EXPECT_TRUE(std::isnan(core::max_abs(std::vector<double>{1, std::nan(""), 9})));
}

TEST(Welford, MeanAndStddevOfKnownSample) {
  const std::vector<double> v{2, 4, 4, 4, 5, 5, 7, 9};  // mean 5, population sd 2
  EXPECT_DOUBLE_EQ(core::mean(v), 5.0);
  EXPECT_NEAR(core::stddev(v), std::sqrt(32.0 / 7.0), 1e-12);  // sample sd
  core::RunningStats rs;
  for (double x : v) rs.add(x);
  EXPECT_EQ(rs.count(), 8u);
  EXPECT_NEAR(rs.variance_population(), 4.0, 1e-12);
  EXPECT_EQ(rs.min(), 2.0);
  EXPECT_EQ(rs.max(), 9.0);
  rs.reset();
  EXPECT_EQ(rs.count(), 0u);
  EXPECT_EQ(rs.mean(), 0.0);
  EXPECT_EQ(rs.variance(), 0.0);
  EXPECT_EQ(core::stddev(std::vector<double>{3.0}), 0.0);
}

TEST(Welford, StableForLargeOffset) {
  // The naive sum-of-squares formula loses every digit here; Welford does not.
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> v;
  for (int i = 0; i < 100000; ++i) v.push_back(1e9 + n(rng));
  EXPECT_NEAR(core::stddev(v), 1.0, 0.02);
  EXPECT_NEAR(core::mean(v), 1e9, 0.02);
}

TEST(WindowQuantile, TracksTheQuantileOfTheLastWindowOnly) {
  teleop::core::WindowQuantile wq(100, 0.1, 10);
  EXPECT_TRUE(std::isnan(wq.value()));
  wq.add(5.0);
  EXPECT_EQ(wq.value(), 5.0);  // first sample refreshes at once
  for (int i = 0; i < 100; ++i) wq.add(static_cast<double>(i));  // 0..99 fill the window
  // rank floor(0.1 * 99) = 9 of 0..99
  EXPECT_EQ(wq.value(), 9.0);
  for (int i = 0; i < 100; ++i) wq.add(1000.0 + i);  // the old samples leave the window
  EXPECT_EQ(wq.value(), 1009.0);
  wq.add(NAN);  // ignored
  EXPECT_EQ(wq.count(), 100u);
}

TEST(WindowQuantile, RejectsBadParameters) {
  EXPECT_THROW(teleop::core::WindowQuantile(0, 0.5, 1), teleop::core::ParamError);
  EXPECT_THROW(teleop::core::WindowQuantile(10, 1.5, 1), teleop::core::ParamError);
  EXPECT_THROW(teleop::core::WindowQuantile(10, 0.5, 11), teleop::core::ParamError);
}

TEST(PooledPercentile, EqualsPercentileOfTheConcatenationWithRepeatedGroups) {
  const std::vector<std::vector<double>> g{{1, 2}, {5, 3, 4}};
  std::vector<double> scratch;
  // picks {1, 1, 0}: the pool 5 3 4 5 3 4 1 2, sorted 1 2 3 3 4 4 5 5
  const std::vector<std::size_t> picks{1, 1, 0};
  EXPECT_DOUBLE_EQ(core::pooled_percentile(g, picks, 0.5, scratch), 3.5);    // h = 3.5: (3 + 4) / 2
  EXPECT_DOUBLE_EQ(core::pooled_percentile(g, picks, 0.99, scratch), 5.0);   // h = 6.93 between 5 and 5
  EXPECT_DOUBLE_EQ(core::pooled_percentile(g, picks, 0.2, scratch), 2.4);    // h = 1.4: 2 + 0.4 (3 - 2)
  EXPECT_DOUBLE_EQ(core::pooled_percentile(g, picks, 1.0, scratch), 5.0);
  EXPECT_TRUE(std::isnan(core::pooled_percentile(g, std::vector<std::size_t>{}, 0.5, scratch)));
  EXPECT_THROW(core::pooled_percentile(g, std::vector<std::size_t>{2}, 0.5, scratch), core::ParamError);

  // Bit for bit what percentile() gives on the concatenation, for random groups and picks.
  std::mt19937 gen(7);
  std::vector<std::vector<double>> r(6);
  for (auto& v : r) {
    for (int i = 0; i < 500; ++i) v.push_back(static_cast<double>(gen() % 100000) * 1e-3);
  }
  r[2].push_back(std::numeric_limits<double>::quiet_NaN());  // ignored, as by percentile()
  for (int t = 0; t < 20; ++t) {
    std::vector<std::size_t> p;
    std::vector<double> cat;
    for (int k = 0; k < 6; ++k) {
      p.push_back(gen() % 6);
      cat.insert(cat.end(), r[p.back()].begin(), r[p.back()].end());
    }
    for (double q : {0.0, 0.5, 0.9, 0.99, 0.999, 1.0}) {
      EXPECT_EQ(core::pooled_percentile(r, p, q, scratch), core::percentile(cat, q)) << "q " << q;
    }
  }
}

TEST(SplitMix64, ReferenceOutputs) {
  // The reference sequence for seed 0 (Vigna's splitmix64.c) and for seed 1234567.
  core::SplitMix64 a(0);
  EXPECT_EQ(a.next(), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(a.next(), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(a.next(), 0x06C45D188009454Full);
  core::SplitMix64 b(1234567);
  EXPECT_EQ(b.next(), 6457827717110365317ull);
  EXPECT_EQ(b.next(), 3203168211198807973ull);
  EXPECT_EQ(b.next(), 9817491932198370423ull);
}

TEST(PairedQuantileRatio, KnownAnswers) {
  // num = 2 x den in every pair: the estimate and every resample are exactly 2.
  std::vector<std::vector<double>> den(5), num(5);
  for (int k = 0; k < 5; ++k) {
    for (int i = 1; i <= 100; ++i) {
      den[k].push_back(i + 10.0 * k);
      num[k].push_back(2.0 * (i + 10.0 * k));
    }
  }
  auto r = core::paired_quantile_ratio(num, den, 0.99, 0.9, 500, 1);
  EXPECT_DOUBLE_EQ(r.estimate, 2.0);
  EXPECT_DOUBLE_EQ(r.lo, 2.0);
  EXPECT_DOUBLE_EQ(r.hi, 2.0);
  EXPECT_EQ(r.resamples, 500u);

  // Two pairs, medians: pools {0,0} -> 10/10, {1,1} -> 30/10, {0,1} or {1,0} -> 20/10. The
  // resampled ratios are 1, 2, 3 with probabilities 1/4, 1/2, 1/4: the 90 % interval is [1, 3],
  // the estimate (both pairs) 2.
  const std::vector<std::vector<double>> n2{{10}, {30}}, d2{{10}, {10}};
  r = core::paired_quantile_ratio(n2, d2, 0.5, 0.9, 2000, 42);
  EXPECT_DOUBLE_EQ(r.estimate, 2.0);
  EXPECT_DOUBLE_EQ(r.lo, 1.0);
  EXPECT_DOUBLE_EQ(r.hi, 3.0);

  // The pairs stay together: den moves with num pair by pair (the shared load), so every
  // resample's ratio is 1.5 although the pairs' levels differ by a factor 10.
  const std::vector<std::vector<double>> n3{{15, 30}, {150, 300}, {1.5, 3}}, d3{{10, 20}, {100, 200}, {1, 2}};
  r = core::paired_quantile_ratio(n3, d3, 1.0, 0.9, 300, 3);
  EXPECT_DOUBLE_EQ(r.lo, 1.5);
  EXPECT_DOUBLE_EQ(r.hi, 1.5);

  // A zero denominator gives no ratio, not a ratio of infinity.
  r = core::paired_quantile_ratio(std::vector<std::vector<double>>{{1}}, std::vector<std::vector<double>>{{0}}, 0.5, 0.9,
                                  10, 1);
  EXPECT_TRUE(std::isnan(r.estimate));
  EXPECT_EQ(r.resamples, 0u);
}

TEST(PairedQuantileRatio, CoversOneAtAboutTheNominalRateWhenBothArmsAreAlike) {
  // 40 data sets of 20 pairs x 500 exponential samples (mean 100) per arm, both arms from one
  // distribution: about 90 % of the 90 % intervals contain 1 (36 expected; fewer than 30 has a
  // binomial probability below 0.3 %), and their width is what the p99's sampling error predicts:
  // p99 = 100 ln 100, density there 1e-4, so its standard error over 10000 samples is
  // sqrt(0.99 * 0.01 / 10000) / 1e-4 = 9.95 (2.16 %), the ratio's 3.06 %, the interval's width
  // 2 x 1.645 x 3.06 % = 0.10.
  std::mt19937_64 gen(11);
  auto draw = [&gen] { return -100.0 * std::log((static_cast<double>(gen() >> 11) + 0.5) * 0x1.0p-53); };
  int covered = 0;
  double width = 0;
  for (int set = 0; set < 40; ++set) {
    std::vector<std::vector<double>> a(20), b(20);
    for (int k = 0; k < 20; ++k) {
      for (int i = 0; i < 500; ++i) {
        a[k].push_back(draw());
        b[k].push_back(draw());
      }
    }
    const auto r = core::paired_quantile_ratio(a, b, 0.99, 0.9, 200, 5 + set);
    EXPECT_LE(r.lo, r.estimate * 1.05);
    EXPECT_GE(r.hi, r.estimate * 0.95);
    covered += r.lo < 1.0 && r.hi > 1.0;
    width += (r.hi - r.lo) / 40;
  }
  std::printf("[paired bootstrap] %d of 40 intervals contain 1, mean width %.3f\n", covered, width);
  EXPECT_GE(covered, 30);
  EXPECT_NEAR(width, 0.10, 0.03);
  std::vector<std::vector<double>> a(3, {1.0}), b(2, {1.0});
  EXPECT_THROW(core::paired_quantile_ratio(a, b, 0.99, 0.9, 10, 1), core::ParamError);
  EXPECT_THROW(core::paired_quantile_ratio(a, a, 0.99, 1.0, 10, 1), core::ParamError);
  EXPECT_THROW(core::paired_quantile_ratio(a, a, 0.99, 0.9, 0, 1), core::ParamError);
}
