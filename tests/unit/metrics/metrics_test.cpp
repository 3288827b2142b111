// metrics: the stability classifier (thresholds of metrics.hpp), percentiles, the CSV reader's
// crash tolerance, and compute_metrics on a small synthetic run directory.
#include "teleop/core/stats.hpp"
#include "teleop/metrics/metrics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "node_log.hpp"
#include "temp_dir.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>

#include "teleop/core/error.hpp"
#include "teleop/setup/experiment.hpp"

namespace teleop::metrics {
namespace {

namespace fs = std::filesystem;
using testing::HasSubstr;

struct TmpDir : teleop::test_support::TempDir {
  TmpDir() : TempDir("metrics") {}
};

StabilityInput ramp_input(std::size_t n, double q2_level, double q4_level, double amplitude) {
  StabilityInput in;
  in.motion_amplitude = amplitude;
  for (std::size_t i = 0; i < n; ++i) {
    in.t_s.push_back(static_cast<double>(i) * 1e-3);
    in.error_norm.push_back(i < 3 * n / 4 ? q2_level : q4_level);
  }
  in.max_abs_position = 0.5;
  return in;
}

// ---- classify_stability -----------------------------------------------------------------------

TEST(ClassifyStability, BoundedErrorIsStable) {
  const auto v = classify_stability(ramp_input(1000, 0.1, 0.1, 0.5));
  EXPECT_TRUE(v.stable);
  EXPECT_EQ(v.reason, "bounded");
}

TEST(ClassifyStability, GrowthThresholdIsTwiceTheSecondQuarterPlusFivePercentOfAmplitude) {
  // second-quarter max 0.1, amplitude 0.5: unstable iff last-quarter max > 2*0.1 + 0.025 = 0.225.
  EXPECT_TRUE(classify_stability(ramp_input(1000, 0.1, 0.224, 0.5)).stable);
  const auto v = classify_stability(ramp_input(1000, 0.1, 0.226, 0.5));
  EXPECT_FALSE(v.stable);
  EXPECT_THAT(v.reason, HasSubstr("tracking error growing"));
}

TEST(ClassifyStability, FloorKeepsTinyErrorsFromCountingAsGrowth) {
  // Error 1e-4 rad growing to 1e-2: ten-fold, but under 5 % of a 0.5 rad motion (0.025).
  EXPECT_TRUE(classify_stability(ramp_input(1000, 1e-4, 1e-2, 0.5)).stable);
}

TEST(ClassifyStability, GrowingOscillationIsUnstable) {
  StabilityInput in;
  in.motion_amplitude = 0.5;
  for (int i = 0; i < 4000; ++i) {
    const double t = i * 1e-3;
    in.t_s.push_back(t);
    in.error_norm.push_back(std::abs(0.01 * std::exp(1.5 * t) * std::sin(2 * std::numbers::pi * 2 * t)));
  }
  EXPECT_FALSE(classify_stability(in).stable);
}

TEST(ClassifyStability, NonFiniteIsUnstableWhateverTheError) {
  auto in = ramp_input(1000, 0.1, 0.1, 0.5);
  in.non_finite = true;
  const auto v = classify_stability(in);
  EXPECT_FALSE(v.stable);
  EXPECT_THAT(v.reason, HasSubstr("non-finite"));
}

TEST(ClassifyStability, BeyondDivergenceBoundIsUnstable) {
  auto in = ramp_input(1000, 0.1, 0.1, 0.5);
  in.divergence_bound = 50;
  in.max_abs_position = 49.9;
  EXPECT_TRUE(classify_stability(in).stable);
  in.max_abs_position = 50.1;
  const auto v = classify_stability(in);
  EXPECT_FALSE(v.stable);
  EXPECT_THAT(v.reason, HasSubstr("divergence bound 50"));
}

TEST(ClassifyStability, TooShortToJudgeGrowthCountsAsStable) {
  const auto v = classify_stability(ramp_input(7, 0.0, 100.0, 0.5));
  EXPECT_TRUE(v.stable);
  EXPECT_THAT(v.reason, HasSubstr("too short"));
}

// ---- percentiles ------------------------------------------------------------------------------

TEST(Percentiles, LinearInterpolationBetweenOrderStatistics) {
  std::vector<double> v;
  for (int i = 100; i >= 0; --i) v.push_back(i);  // 0..100, unsorted
  const auto p = core::percentile_summary(v);
  EXPECT_EQ(p.n, 101u);
  EXPECT_DOUBLE_EQ(p.p50, 50.0);
  EXPECT_DOUBLE_EQ(p.p99, 99.0);
  EXPECT_DOUBLE_EQ(p.max, 100.0);
  const auto q = core::percentile_summary({1.0, 2.0});
  EXPECT_DOUBLE_EQ(q.p50, 1.5);
  EXPECT_DOUBLE_EQ(q.p99, 1.99);
}

TEST(Percentiles, IgnoresNonFiniteAndHandlesEmpty) {
  const auto p = core::percentile_summary({NAN, 3.0, INFINITY, 1.0, 2.0});
  EXPECT_EQ(p.n, 3u);
  EXPECT_DOUBLE_EQ(p.p50, 2.0);
  EXPECT_DOUBLE_EQ(p.max, 3.0);
  const auto e = core::percentile_summary({NAN});
  EXPECT_EQ(e.n, 0u);
  const auto j = core::to_json(e);
  EXPECT_TRUE(j["p50"].is_null()) << "no samples: null, not 0";
  EXPECT_EQ(core::to_json(p)["p99"].get<double>(), p.p99);
}

// ---- read_csv ---------------------------------------------------------------------------------

TEST(ReadCsv, ReadsHeaderRowsAndSpecialValues) {
  TmpDir d;
  const auto t = read_csv(d.file("a.csv", "t_s,x0,x1\n0,1.5,nan\n0.001,-inf,2e-3\n"));
  ASSERT_EQ(t.columns.size(), 3u);
  EXPECT_EQ(t.col("x1"), 2);
  EXPECT_EQ(t.col("nope"), -1);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_TRUE(std::isnan(t.rows[0][2]));
  EXPECT_EQ(t.rows[1][1], -INFINITY);
  EXPECT_DOUBLE_EQ(t.rows[1][2], 2e-3);
}

TEST(ReadCsv, IgnoresATruncatedLastLine) {
  TmpDir d;
  // A crash cut the last row mid-number (no newline, too few cells).
  const auto t = read_csv(d.file("a.csv", "t_s,x0,x1\n0,1,2\n0.001,1,2\n0.002,1."));
  EXPECT_EQ(t.rows.size(), 2u);
  // Cut inside a cell: "2e" does not parse.
  const auto u = read_csv(d.file("b.csv", "t_s,x0,x1\n0,1,2\n0.001,1,2e"));
  EXPECT_EQ(u.rows.size(), 1u);
}

TEST(ReadCsv, ReportsACorruptMiddleLineWithFileAndLine) {
  TmpDir d;
  const std::string path = d.file("bad.csv", "t_s,x0,x1\n0,1,2\n0.001,oops,2\n0.002,1,2\n");
  try {
    (void)read_csv(path);
    FAIL() << "expected ConfigError";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
    EXPECT_THAT(e.what(), HasSubstr("line 3"));
  }
  const std::string short_row = d.file("short.csv", "t_s,x0,x1\n0,1\n0.001,1,2\n");
  EXPECT_THROW((void)read_csv(short_row), core::ConfigError);
}

TEST(ReadCsv, MissingOrEmptyFileNamesIt) {
  TmpDir d;
  try {
    (void)read_csv((d.path / "none.csv").string());
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("none.csv"));
  }
  EXPECT_THROW((void)read_csv(d.file("empty.csv", "")), core::ConfigError);
}

// ---- compute_metrics ---------------------------------------------------------------------------

/// Writes a run directory with a master moving x0 = 0.5 sin(2 pi t) and a slave at `slave(t)`.
void write_run(const TmpDir& d, const std::function<double(double)>& slave, double engage_at_s) {
  for (const char* role : {"master", "slave"}) {
    const bool is_master = std::string(role) == "master";
    test_support::write_node_log((d.path / (std::string(role) + ".csv")).string(), 2000,
                                 [&](int k, const test_support::CellSetter& set) {
                                   const double t = k * 1e-3;
                                   set("t_s", t);
                                   set("t_mono_s", 1.0 + t);
                                   set("state", t >= engage_at_s ? static_cast<double>(node::NodeState::Engaged)
                                                                 : static_cast<double>(node::NodeState::Idle));
                                   set("x0", is_master ? 0.5 * std::sin(2 * std::numbers::pi * t) : slave(t));
                                 });
  }
}

setup::ExperimentConfig scara_config() {
  return setup::load_experiment(std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid.yaml", {"experiment.duration_s=2"});
}

TEST(ComputeMetrics, TrackingRmsFromTheFirstEngagedCycle) {
  TmpDir d;
  // Slave off by a constant 0.1 rad once engaged at 0.5 s; before that it is far off (ignored).
  write_run(d, [](double t) { return t < 0.5 ? 5.0 : 0.5 * std::sin(2 * std::numbers::pi * t) + 0.1; }, 0.5);
  const auto m = compute_metrics(d.path.string(), scara_config(), true);
  EXPECT_EQ(m["scheme"], "pid_coupling");
  EXPECT_EQ(m["virtual"], true);
  EXPECT_EQ(m["cycles"]["master"], 2000);
  EXPECT_NEAR(m["tracking"]["rms"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(m["tracking"]["max"].get<double>(), 0.1, 1e-9);
  EXPECT_EQ(m["tracking"]["unit"], "rad");
  EXPECT_TRUE(m["stable"].get<bool>()) << m.dump(2);
  EXPECT_TRUE(m["faults"].is_array());
  EXPECT_TRUE(m["rtt_ms"].is_null()) << "no master.json: no RTT, not a made-up number";
}

TEST(ComputeMetrics, NeverEngagedIsNotStable) {
  TmpDir d;
  write_run(d, [](double) { return 0.0; }, 1e9);
  const auto m = compute_metrics(d.path.string(), scara_config(), true);
  EXPECT_FALSE(m["stable"].get<bool>());
  EXPECT_THAT(m["stability_reason"].get<std::string>(), HasSubstr("never engaged"));
}

TEST(ComputeMetrics, NanInTheSlaveLogIsUnstable) {
  TmpDir d;
  write_run(d, [](double t) { return t > 1.5 ? NAN : 0.0; }, 0.0);
  const auto m = compute_metrics(d.path.string(), scara_config(), true);
  EXPECT_FALSE(m["stable"].get<bool>());
  EXPECT_THAT(m["stability_reason"].get<std::string>(), HasSubstr("non-finite"));
}

}  // namespace
}  // namespace teleop::metrics

namespace teleop::metrics {
namespace {

// A limit cycle capped by the drive limits from the start never "grows", so rule 3 misses it;
// the master swinging far beyond what the operator asks is what gives it away.
TEST(ClassifyStability, AMasterSwingingBeyondThreeTimesTheReferenceIsALimitCycle) {
  auto in = ramp_input(1000, 0.1, 0.1, 0.5);
  in.reference_amplitude = 0.5;
  in.master_late_amplitude = 1.49;
  EXPECT_TRUE(classify_stability(in).stable);
  in.master_late_amplitude = 2.8;
  const auto v = classify_stability(in);
  EXPECT_FALSE(v.stable);
  EXPECT_THAT(v.reason, HasSubstr("limit cycle"));
  in.reference_amplitude = 0;  // no reference: not judged
  EXPECT_TRUE(classify_stability(in).stable);
}

}  // namespace
}  // namespace teleop::metrics

namespace teleop::metrics {
namespace {

// A run directory whose rows are filled by name: fill(role, t, set) with set(column, value).
using Setter = test_support::CellSetter;
void write_named_run(const TmpDir& d, double duration_s,
                     const std::function<void(const std::string& role, double t, const Setter&)>& fill) {
  for (const char* role : {"master", "slave"}) {
    const int n = static_cast<int>(std::lround(duration_s / 1e-3));
    test_support::write_node_log((d.path / (std::string(role) + ".csv")).string(), n, [&](int k, const Setter& set) {
      const double t = k * 1e-3;
      set("t_s", t);
      set("t_mono_s", 1.0 + t);
      set("state", static_cast<double>(node::NodeState::Engaged));
      set("ref0", 0.0);
      fill(role, t, set);
    });
  }
}

setup::ExperimentConfig mms_config() {
  return setup::load_experiment(std::string(TELEOP_SOURCE_DIR) + "/examples/mms_passivity.yaml", {"experiment.duration_s=4"});
}

TEST(Metrics, ForceComparesRenderedWithTheScaledSentForce) {
  // Hand calculation: the slave sends tx_f0 = 1e-4 N; passivity renders -K_e a_f = -1e4 times it,
  // -1 N; the master's command is off by +0.01 N on x and +0.02 N on y (tx_f1 = 0): rms per axis
  // 0.01 / 0.02 N, norm sqrt(0.01^2 + 0.02^2) = 0.02236 N. The primary sensor f0 reads a 1 mN fault,
  // which must not enter (it was what `force` compared before).
  TmpDir d;
  write_named_run(d, 4.0, [](const std::string& role, double, const Setter& set) {
    if (role == "slave") {
      set("tx_f0", 1e-4);
      set("f0", 1.1e-3);
      set("f_aux0", 1e-4);
    } else {
      set("u0", -1.0 + 0.01);
      set("u1", 0.02);
    }
  });
  const auto m = compute_metrics(d.path.string(), mms_config(), true);
  ASSERT_TRUE(m.contains("force")) << m.dump(2);
  EXPECT_EQ(m["force"]["master_per_slave"].get<double>(), -1e4);
  EXPECT_EQ(m["force"]["slave_column"], "tx_f");
  EXPECT_NEAR(m["force"]["rms_per_axis"][0].get<double>(), 0.01, 1e-9);
  EXPECT_NEAR(m["force"]["rms_per_axis"][1].get<double>(), 0.02, 1e-9);
  EXPECT_NEAR(m["force"]["rms"].get<double>(), std::sqrt(0.01 * 0.01 + 0.02 * 0.02), 1e-9);
  EXPECT_EQ(m["force"]["unit"], "N");
}

TEST(Metrics, ContactMetricsByHand) {
  // Object at 20 um on x (mms_passivity.yaml: k_e = 100 N/m). Slave x0: 0 until 0.5 s, 22 um
  // (delta 2 um) 0.5-1.5 s, 19 um (delta -1 um: a break) 1.5-1.6 s, 22 um 1.6-3.5 s, 0 after
  // (release). contacts 2, breaks 2, bounces 1 (the release does not count), penetration 2 um.
  // Steady window: longest contact 1.6-3.5 s -> 2.6-3.3 s; k_e delta = 2e-4 N; the master renders
  // -1e4 * 2e-4 + 0.05 = -1.95 N: steady error +0.05 N, relative 0.05 / 2 = 2.5 %.
  TmpDir d;
  write_named_run(d, 4.0, [](const std::string& role, double t, const Setter& set) {
    if (role == "slave") {
      set("x0", t < 0.5 ? 0.0 : t < 1.5 ? 22e-6 : t < 1.6 ? 19e-6 : t < 3.5 ? 22e-6 : 0.0);
    } else {
      set("x0", 1.2e3 * (t < 0.5 ? 0.0 : t < 3.5 ? 22e-6 : 0.0));
      set("u0", t >= 1.6 && t < 3.5 ? -1.95 : 0.0);
    }
  });
  const auto m = compute_metrics(d.path.string(), mms_config(), true);
  ASSERT_TRUE(m.contains("contact")) << m.dump(2);
  const auto& c = m["contact"];
  EXPECT_EQ(c["axis"], 0);
  EXPECT_NEAR(c["penetration_max"].get<double>(), 2e-6, 1e-12);
  EXPECT_EQ(c["contacts"], 2);
  EXPECT_EQ(c["breaks"], 2);
  EXPECT_EQ(c["bounces"], 1);
  EXPECT_NEAR(c["steady_force_error"].get<double>(), 0.05, 1e-9);
  EXPECT_NEAR(c["steady_force_error_rel"].get<double>(), 0.025, 1e-9);
  EXPECT_EQ(m["stability"]["rule"], "bounded");  // one bounce is below the rule's 3
}

TEST(ClassifyStability, SlaveSideLimitCycleAndBouncesAreNamed) {
  auto in = ramp_input(1000, 0.1, 0.1, 0.5);
  in.reference_amplitude = 0.5;
  in.master_late_amplitude = 0.55;
  in.slave_late_amplitude = 2.0;  // 4x: the SCARA slave at ±2 rad for a ±0.5 rad reference
  auto v = classify_stability(in);
  EXPECT_FALSE(v.stable);
  EXPECT_EQ(v.side, "slave");
  EXPECT_EQ(v.rule, "limit_cycle");
  in.slave_late_amplitude = 0.5;
  in.contact_bounces = 9;  // the passivity contact at 100 ms
  v = classify_stability(in);
  EXPECT_FALSE(v.stable);
  EXPECT_EQ(v.side, "slave");
  EXPECT_EQ(v.rule, "contact_bounce");
  in.contact_bounces = 2;
  EXPECT_TRUE(classify_stability(in).stable);
  in.master_late_amplitude = 2.0;
  in.slave_late_amplitude = 2.0;
  EXPECT_EQ(classify_stability(in).side, "both");
}

}  // namespace
}  // namespace teleop::metrics
