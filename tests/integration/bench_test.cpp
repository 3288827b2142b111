// The benchmarks' honesty rules (bench/verdict.hpp, docs/benchmarks.md), on each bench with small
// sample counts: a baseline that could not run (--skip-baseline, or its tool not in PATH) exits 1
// with the reason and a null ratio, never a ratio of 0; a missed target exits 1, the same run with
// a reachable target exits 0; --report-only turns a missed target (only) into exit 0.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "harness.hpp"

using harness::bin;
using testing::HasSubstr;

namespace {

/// The last line of the output that parses as a JSON object (the --json line).
nlohmann::json json_line(const std::string& out) {
  std::istringstream in(out);
  std::string line;
  nlohmann::json last;
  while (std::getline(in, line)) {
    if (line.empty() || line.front() != '{') continue;
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object()) last = j;
  }
  return last;
}

harness::Result bench(const std::string& name, std::vector<std::string> args, double timeout_s = 120) {
  args.insert(args.begin(), bin("bench-" + name));
  return harness::run(args, timeout_s);
}

void expect_contract(const nlohmann::json& j, const std::string& name) {
  ASSERT_TRUE(j.is_object()) << "no JSON line";
  EXPECT_EQ(j["bench"], name);
  for (const char* k : {"project", "baseline", "ratio"}) EXPECT_TRUE(j[k].is_object()) << k;
}

// Every ratio null (a missing baseline), none 0.
void expect_null_ratios(const nlohmann::json& j) {
  ASSERT_FALSE(j["ratio"].empty());
  for (const auto& [k, v] : j["ratio"].items()) EXPECT_TRUE(v.is_null()) << k << " = " << v;
}

bool have_ddsperf() { return harness::run({"/bin/sh", "-c", "command -v ddsperf"}, 10).exit_code == 0; }

TEST(BenchLoop, SkippedBaselineExits1WithTheReasonAndNoRatio) {
  const auto r = bench("loop", {"--seconds", "0.2", "--skip-baseline", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("not measured: skipped (--skip-baseline)"));
  const auto j = json_line(r.output);
  expect_contract(j, "loop");
  expect_null_ratios(j);
}

TEST(BenchLoop, MissedTargetExits1ReachableTargetExits0ReportOnlyExits0) {
  auto r = bench("loop", {"--seconds", "0.3", "--target-p99-ratio", "0.001", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("MISSED"));
  EXPECT_EQ(json_line(r.output)["project"]["verdict"], "missed");
  r = bench("loop", {"--seconds", "0.3", "--target-p99-ratio", "0.001", "--report-only"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = bench("loop", {"--seconds", "0.3", "--target-p99-ratio", "1000", "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto j = json_line(r.output);
  expect_contract(j, "loop");
  EXPECT_GT(j["ratio"]["lateness_p99_project_over_bare"].get<double>(), 0.0);
}

TEST(BenchRtt, DdsperfNotInPathExits1WithTheReason) {
  // /usr/bin/env runs the bench with a PATH that holds no ddsperf; even --report-only exits 1.
  const auto r = harness::run({"/usr/bin/env", "PATH=/nonexistent", bin("bench-rtt"), "--seconds", "1", "--json",
                               "--report-only", "--no-phase-lock"},
                              60);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("ddsperf not found in PATH"));
  const auto j = json_line(r.output);
  expect_contract(j, "rtt");
  expect_null_ratios(j);
  EXPECT_GT(j["project"]["samples"].get<double>(), 0.0);  // the project side still ran
}

TEST(BenchRtt, SkippedBaselineExits1) {
  const auto r = bench("rtt", {"--seconds", "1", "--skip-baseline", "--json", "--no-phase-lock"}, 60);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("skipped (--skip-baseline)"));
  expect_null_ratios(json_line(r.output));
}

TEST(BenchRtt, MissedTargetExits1ReachableTargetExits0) {
  if (!have_ddsperf()) GTEST_SKIP() << "ddsperf not installed (cyclonedds-tools)";
  auto r = bench("rtt", {"--seconds", "1", "--target-rtt-ratio", "0.001", "--json", "--no-phase-lock"}, 60);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("MISSED"));
  auto j = json_line(r.output);
  expect_contract(j, "rtt");
  EXPECT_GT(j["ratio"]["rtt_p50_project_over_ddsperf"].get<double>(), 0.0);
  r = bench("rtt", {"--seconds", "1", "--target-rtt-ratio", "1000", "--target-rtt-p99-ratio", "1000", "--no-phase-lock"},
            60);
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(BenchRtt, PhaseLockPassHasItsTargetAndBaseline) {
  if (!have_ddsperf()) GTEST_SKIP() << "ddsperf not installed (cyclonedds-tools)";
  const auto r = bench("rtt", {"--seconds", "1", "--target-rtt-ratio", "1000", "--target-rtt-p99-ratio", "1000",
                               "--target-lock-ratio", "0.001", "--json"},
                       120);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("rtt_at_use_p50_project_over_ddsperf_1khz"));
  const auto j = json_line(r.output);
  expect_contract(j, "rtt");
  EXPECT_GT(j["ratio"]["rtt_at_use_p50_project_over_ddsperf_1khz"].get<double>(), 0.0);
  EXPECT_GT(j["baseline"]["ddsperf_1khz"]["samples"].get<double>(), 0.0);
  EXPECT_GT(j["project"]["phase_lock"]["rtt_at_use"]["samples"].get<double>(), 0.0);
  EXPECT_EQ(j["project"]["verdict"], "missed");
}

TEST(BenchNetem, SkippedBaselineExits1) {
  const auto r = bench("netem", {"--no-link", "--delays", "1", "--seconds", "0.2", "--skip-baseline", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("direct DDS round trip not measured: skipped (--skip-baseline)"));
  const auto j = json_line(r.output);
  expect_contract(j, "netem");
  EXPECT_TRUE(j["ratio"]["rtt_relay_0ms_p50_project_over_direct"].is_null());
  EXPECT_TRUE(j["ratio"]["rtt_inline_0ms_p50_project_over_direct"].is_null());
  // The stall columns and the run's length (docs/benchmarks.md, samples per delay phase).
  EXPECT_TRUE(j["project"]["err_inline_1ms_over_target"].is_number()) << j.dump();
  EXPECT_LE(j["project"]["err_inline_1ms_over_target_longest_run"].get<double>(),
            j["project"]["err_inline_1ms_over_target"].get<double>());
  EXPECT_DOUBLE_EQ(j["project"]["seconds_per_delay_phase"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(j["project"]["seconds_per_rtt_path"].get<double>(), 0.2);  // min(--seconds, 3)
  EXPECT_GT(j["project"]["bench_s"].get<double>(), 0.0);
}

TEST(BenchNetem, MissedTargetExits1ReachableTargetsExit0) {
  const std::vector<std::string> a = {"--no-link", "--delays", "1", "--seconds", "0.2", "--json"};
  auto args = a;
  args.insert(args.end(), {"--target-err-p99-us", "0.001", "--target-relay-rtt-ratio", "1000",
                            "--target-inline-rtt-ratio", "1000"});
  auto r = bench("netem", args);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("MISSED"));
  args = a;
  args.insert(args.end(), {"--target-err-p99-us", "1e7", "--target-relay-rtt-ratio", "1000",
                            "--target-inline-rtt-ratio", "1000"});
  r = bench("netem", args);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto j = json_line(r.output);
  expect_contract(j, "netem");
  EXPECT_GT(j["ratio"]["rtt_relay_0ms_p50_project_over_direct"].get<double>(), 0.0);
}

const std::vector<std::string> kSmallVirtual = {"--sim-s", "2", "--live-s", "1", "--points", "2",
                                                "--sweep-s", "1", "--reps", "1", "--json"};

TEST(BenchVirtual, SkippedBaselineExits1) {
  auto args = kSmallVirtual;
  args.push_back("--skip-baseline");
  const auto r = bench("virtual", args);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("live run not measured: skipped (--skip-baseline)"));
  expect_null_ratios(json_line(r.output));
}

TEST(BenchVirtual, MissedTargetExits1) {
  auto args = kSmallVirtual;
  args.insert(args.end(), {"--target-speed-x", "1e12"});
  const auto r = bench("virtual", args);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("MISSED"));
  const auto j = json_line(r.output);
  expect_contract(j, "virtual");
  EXPECT_GT(j["ratio"]["wall_per_sim_s_project_over_live"].get<double>(), 0.0);
  EXPECT_LT(j["ratio"]["wall_per_sim_s_project_over_live"].get<double>(), 1.0);  // virtual is faster than live
}

TEST(BenchPiezo, SkippedBaselineExits1) {
  const auto r = bench("piezo", {"--skip-baseline", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("not measured: skipped (--skip-baseline)"));
  const auto j = json_line(r.output);
  expect_contract(j, "piezo");
  expect_null_ratios(j);
}

// bench-view with a few short pairs: the verdict's figures equal an independent re-computation
// from its per-sample dump (bench_view_check.py: plain Python percentiles and the same SplitMix64
// bootstrap), a reachable target exits 0 (10 pairs: the interval's target is measured).
TEST(BenchView, ReachableTargetExits0AndFiguresMatchAnIndependentRecomputation) {
  harness::TempDir tmp;
  const auto r = bench("view", {"--pairs", "10", "--block-ms", "200", "--settle-ms", "50", "--resamples", "200",
                                "--target", "1000", "--json", "--dump", tmp.str("dump.csv")},
                       240);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto j = json_line(r.output);
  expect_contract(j, "view");
  for (const char* k : {"p99", "p99_pooled", "p99_ci90_lo", "p99_ci90_hi", "p99_pair_median", "p99_q25", "p99_q75",
                        "p99_min", "p99_max", "p50_median", "p50_pooled"}) {
    EXPECT_TRUE(j["ratio"][k].is_number()) << k;
  }
  EXPECT_LE(j["ratio"]["p99_ci90_lo"].get<double>(), j["ratio"]["p99_ci90_hi"].get<double>());
  EXPECT_EQ(j["project"]["pairs"], 10);
  EXPECT_GT(j["project"]["view_rows_min"].get<long>(), 0);
  {
    std::ofstream(tmp.str("out.txt")) << r.output;
  }
  const auto c = harness::run({"/usr/bin/python3", harness::src("tests/integration/bench_view_check.py"),
                               tmp.str("dump.csv"), tmp.str("out.txt")},
                              120);
  EXPECT_EQ(c.exit_code, 0) << c.output;
  std::printf("%s", c.output.c_str());
}

TEST(BenchView, MissedTargetExits1AndFewPairsLeaveTheIntervalUnmeasured) {
  auto r = bench("view", {"--pairs", "2", "--block-ms", "200", "--settle-ms", "50", "--target", "1000", "--json"}, 120);
  EXPECT_EQ(r.exit_code, 1) << r.output;  // 2 pairs: the interval's target is not measured, so missed
  EXPECT_THAT(r.output, HasSubstr("needs at least 10 pairs"));
  EXPECT_EQ(json_line(r.output)["project"]["verdict"], "missed");
  r = bench("view", {"--pairs", "2", "--block-ms", "200", "--settle-ms", "50", "--report-only"}, 120);
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

// The loop pinned to one CPU and the view (with its client) to another: the view still serves
// (rows seen in every with-block) and the run says where each ran; a bad CPU list is usage (2).
TEST(BenchView, LoopAndViewCanBeKeptOnSeparateCpus) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one CPU: nothing to separate";
  auto r = bench("view", {"--pairs", "2", "--block-ms", "200", "--settle-ms", "50", "--loop-cpu", "0", "--view-cpus", "1",
                          "--report-only", "--json"},
                 120);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("loop cpu 0, view cpus 1"));
  const auto j = json_line(r.output);
  EXPECT_EQ(j["project"]["loop_cpu"], 0);
  EXPECT_EQ(j["project"]["view_cpus"], "1");
  EXPECT_GT(j["project"]["view_rows_min"].get<long>(), 0);
  r = bench("view", {"--view-cpus", "1-x"}, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--view-cpus '1-x': not a CPU list"));
}

TEST(BenchView, ViewThatCannotRunOrSkippedBaselineExits1) {
  auto r = bench("view", {"--pairs", "2", "--block-ms", "200", "--teleop", "/nonexistent/teleop", "--report-only", "--json"},
                 60);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("the view did not start"));
  expect_null_ratios(json_line(r.output));
  r = bench("view", {"--pairs", "2", "--block-ms", "200", "--settle-ms", "50", "--skip-baseline", "--json"}, 120);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("not measured: skipped (--skip-baseline)"));
  const auto j = json_line(r.output);
  expect_null_ratios(j);
  EXPECT_GT(j["project"]["p99_us"].get<double>(), 0.0);  // the project side still ran
}

}  // namespace
