#include "teleop/core/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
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
