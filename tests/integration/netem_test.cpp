// Delay/loss emulator acceptance: master, teleop-netem and slave as three processes on localhost
// (`teleop run` with a network condition), the realized delay and loss read back from what the run
// wrote, and bad network conditions refused with exit 2 before anything starts.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iostream>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace {

struct LiveRun {
  harness::Result r;
  nlohmann::json m;
  std::string out;
};

LiveRun teleop_run(const harness::TempDir& tmp, const std::string& name, const std::string& config,
                   const std::vector<std::string>& extra) {
  LiveRun run;
  run.out = tmp.str(name);
  std::vector<std::string> argv = {bin("teleop"), "run", config, "--out", run.out};
  argv.insert(argv.end(), extra.begin(), extra.end());
  run.r = harness::run(argv, 120);
  run.m = harness::read_json(run.out + "/metrics.json");
  return run;
}

// A live run these tests can read (harness::live_run_ok): exit 0, or exit 1 for faults that host
// stalls explain, or because the SCARA coupling's stability judgement (tuned elsewhere; these tests
// measure the emulator) said no. A process that failed (FAILED) or an unexplained fault fails.
::testing::AssertionResult completed(const LiveRun& run) {
  return harness::live_run_ok(run.r, run.out, harness::Stability::NotJudged);
}

double num(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

const std::vector<std::string> kLongStale = {"--set", "master.stale_timeout_ms=2000", "--set",
                                             "slave.stale_timeout_ms=2000", "--set", "dds.deadline_ms=2000",
                                             "--set", "dds.lease_ms=3000"};

}  // namespace

TEST(Netem, Delay100msEachWayThreeProcesses) {
  harness::TempDir tmp;
  // The direct round trip of this machine, now: what the relay adds is compared against it.
  const LiveRun direct = teleop_run(tmp, "direct", src("examples/scara_pid.yaml"), {"--duration", "5"});
  ASSERT_TRUE(completed(direct));
  const double rtt_direct = num(direct.m["rtt_ms"]["p50"]);
  ASSERT_TRUE(std::isfinite(rtt_direct)) << direct.m.dump(2);
  EXPECT_FALSE(std::filesystem::exists(direct.out + "/netem.json")) << "no emulator without a network condition";

  std::vector<std::string> args = {"--duration", "6", "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms"};
  args.insert(args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun relayed = teleop_run(tmp, "relay", src("examples/scara_pid.yaml"), args);
  ASSERT_TRUE(completed(relayed));
  const auto& m = relayed.m;
  // Three processes: each wrote its own log and summary.
  for (const char* f : {"master.log", "slave.log", "netem.log", "master.json", "slave.json", "netem.json",
                        "netem_m2s.csv", "netem_s2m.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(relayed.out + "/" + f)) << f;
  }
  std::cout << "[ measured ] rtt p50 direct " << rtt_direct << " ms, relayed " << num(m["rtt_ms"]["p50"])
            << " ms; one-way p50 m2s " << num(m["one_way_ms"]["m2s"]["p50"]) << " ms, s2m "
            << num(m["one_way_ms"]["s2m"]["p50"]) << " ms\n";
  // Centres and tolerances from the direct round trip (harness::rtt_bound, one_way_bound: the
  // same as the link-mode test's).
  const auto rtt = harness::rtt_bound(100, 100, rtt_direct);
  EXPECT_NEAR(num(m["rtt_ms"]["p50"]), rtt.centre_ms, rtt.tol_ms) << "direct rtt p50 " << rtt_direct << " ms\n" << m.dump(2);
  const auto ow = harness::one_way_bound(100, rtt_direct);
  EXPECT_NEAR(num(m["one_way_ms"]["m2s"]["p50"]), ow.centre_ms, ow.tol_ms) << m.dump(2);
  EXPECT_NEAR(num(m["one_way_ms"]["s2m"]["p50"]), ow.centre_ms, ow.tol_ms) << m.dump(2);
  ASSERT_TRUE(m["netem"].is_object()) << m.dump(2);
  EXPECT_EQ(m["netem"]["m2s"]["netem"], "delay 100ms");
  EXPECT_EQ(m["netem"]["s2m"]["netem"], "delay 100ms");
  // 6 s at 1 kHz is 6000 samples; a node stall delays samples, it does not remove them (the
  // master sends one per cycle it runs), so 5000 leaves 1 s for start-up and stalls.
  EXPECT_GT(num(m["netem"]["m2s"]["received"]), 5000.0);
  // Relay mode counts loss at the relay (its own drops), exactly 0 with no loss condition.
  EXPECT_EQ(num(m["netem"]["m2s"]["dropped"]), 0.0);
  EXPECT_DOUBLE_EQ(num(m["loss"]["m2s"]), 0.0);
  EXPECT_DOUBLE_EQ(num(m["loss"]["s2m"]), 0.0);
}

TEST(Netem, Loss20PercentRealized) {
  harness::TempDir tmp;
  std::vector<std::string> args = {"--duration", "5", "--netem-m2s", "loss 20%"};
  args.insert(args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun run = teleop_run(tmp, "loss", src("examples/scara_pid.yaml"), args);
  ASSERT_TRUE(completed(run));
  const double n = num(run.m["netem"]["m2s"]["received"]);
  std::cout << "[ measured ] loss m2s " << num(run.m["loss"]["m2s"]) << " of " << n << " samples\n";
  // About 5000 samples: the binomial standard deviation sqrt(0.2 * 0.8 / 5000) is 0.6 points, the
  // bound 3 points (5 sigma). The draws are seeded (experiment.seed 1), but which samples meet
  // which draw depends on timing, so the realized fraction varies like a fresh draw.
  EXPECT_NEAR(num(run.m["loss"]["m2s"]), 0.20, 0.03) << run.m.dump(2);
  EXPECT_DOUBLE_EQ(num(run.m["loss"]["s2m"]), 0.0) << "s2m has no condition";
  EXPECT_EQ(run.m["netem"]["m2s"]["netem"], "loss 20%");
  // The relay released what it did not drop: about 80 % of what the master sent (same 5 sigma).
  EXPECT_NEAR(num(run.m["netem"]["m2s"]["released"]) / n, 0.80, 0.03);
}

TEST(Netem, ScaraPid1sExample) {
  harness::TempDir tmp;
  const LiveRun run = teleop_run(tmp, "s1", src("examples/scara_pid_1s.yaml"), {"--duration", "8"});
  ASSERT_TRUE(completed(run));
  const auto& m = run.m;
  EXPECT_THAT(run.r.output, HasSubstr("tracking"));
  EXPECT_TRUE(m["tracking"]["rms"].is_number()) << m.dump(2);
  std::cout << "[ measured ] tracking rms " << num(m["tracking"]["rms"]) << " rad; one-way p50 m2s "
            << num(m["one_way_ms"]["m2s"]["p50"]) << " ms, s2m " << num(m["one_way_ms"]["s2m"]["p50"]) << " ms; rtt p50 "
            << num(m["rtt_ms"]["p50"]) << " ms\n";
  // "delay 1000ms 20ms distribution normal order preserve": in order, so sample k leaves at the
  // running maximum max_j (d_j - (k - j) ms) of the draws d_j ~ N(1000, 20) ms before it. That is
  // >= d_k, whose median is 1000 ms (lower bound 990: 10 ms for the ms-grid of the release and the
  // pick-up). Only the last ~60 draws can beat d_k (a draw 60 ms ahead is 3 sigma), and the maximum
  // of 60 normals is about sigma * sqrt(2 ln 60) = 57 ms above the mean: median about 1057 ms,
  // upper bound 1100 ms (2 sigma more).
  for (const char* d : {"m2s", "s2m"}) {
    const double p50 = num(m["one_way_ms"][d]["p50"]);
    EXPECT_GE(p50, 990.0) << d << "\n" << m.dump(2);
    EXPECT_LE(p50, 1100.0) << d << "\n" << m.dump(2);
  }
  // Twice the one-way median (2 x ~1050 ms), +-120 ms: both directions anywhere in [1000, 1110].
  EXPECT_NEAR(num(m["rtt_ms"]["p50"]), 2000.0 + 100.0, 120.0) << m.dump(2);
}

// ---------------------------------------------------------------------------------------------

struct BadNet {
  const char* name;
  const char* m2s_words;  // nullptr: the case writes its own config
  std::vector<std::string> expect;
};

// Readable ctest names (gtest would print the struct's bytes).
void PrintTo(const BadNet& c, std::ostream* os) { *os << c.name; }

class NetemBadInput : public testing::TestWithParam<BadNet> {};

namespace {
std::string scara_with_network(const std::string& network_yaml) {
  std::string base = harness::slurp(src("examples/scara_pid.yaml"));
  return base + network_yaml;
}
}  // namespace

TEST_P(NetemBadInput, ExitsTwoNamingTheProblemAndWritesNothing) {
  const BadNet& c = GetParam();
  harness::TempDir tmp;
  std::vector<std::string> argv = {bin("teleop"), "run"};
  std::vector<std::string> expect = c.expect;
  if (c.m2s_words) {
    argv.insert(argv.end(), {src("examples/scara_pid.yaml"), "--netem-m2s", c.m2s_words});
  } else if (std::string(c.name) == "malformed_trace_line") {
    const std::string trace = tmp.str("link.csv");
    std::ofstream(trace) << "t_s,delay_ms\n0,10\n0.001,zz\n";
    const std::string cfg = tmp.str("bad.yaml");
    std::ofstream(cfg) << scara_with_network("network:\n  m2s: \"trace " + trace + "\"\n");
    argv.push_back(cfg);
    expect.push_back(trace + ":3:");  // file and line
  } else {
    const std::string cfg = tmp.str("bad.yaml");
    std::ofstream(cfg) << scara_with_network(
        "network:\n  m2s: [{t_s: 0, netem: \"delay 10ms\"}, {t_s: 10, netem: \"delay 100ms\"}, "
        "{t_s: 5, netem: \"delay 1ms\"}]\n");
    argv.push_back(cfg);
  }
  argv.insert(argv.end(), {"--out", tmp.str("out")});
  const auto r = harness::run(argv, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const auto& e : expect) EXPECT_THAT(r.output, HasSubstr(e));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("out"))) << "no output directory for a run that never started";
}

INSTANTIATE_TEST_SUITE_P(
    Table, NetemBadInput,
    testing::Values(
        BadNet{"negative_delay", "delay -5ms", {"network.m2s", "negative time", "'-5ms'"}},
        BadNet{"loss_above_100_percent", "loss 150%", {"network.m2s", "probability outside [0, 100]%", "'150%'"}},
        BadNet{"probability_negative", "duplicate -1%", {"network.m2s", "'-1%'"}},
        BadNet{"unknown_distribution", "delay 10ms 5ms distribution gaussian",
               {"network.m2s", "unknown distribution", "'gaussian'", "uniform, normal, pareto, paretonormal"}},
        BadNet{"unknown_loss_model", "loss bursty 1%", {"network.m2s", "unknown loss model 'bursty'"}},
        BadNet{"malformed_trace_line", nullptr, {"network.m2s", "delay_ms 'zz' is not a number"}},
        BadNet{"schedule_out_of_order", nullptr,
               {"network.m2s", "schedule[2].t_s = 5 is not after schedule[1].t_s = 10", "strictly increasing"}}),
    [](const testing::TestParamInfo<BadNet>& i) { return std::string(i.param.name); });
