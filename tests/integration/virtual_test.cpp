// Virtual time as a user runs it (`teleop run CONFIG --virtual`): deterministic for a config and
// seed whatever session id `teleop run` draws, the same flags as a live run, and the same answer
// as a live run of the same experiment.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace {

std::string session_of(const std::string& run_dir) {
  const std::string cfg = harness::slurp(run_dir + "/config.yaml");
  const auto p = cfg.find("session_id:");
  return p == std::string::npos ? "" : cfg.substr(p, cfg.find('\n', p) - p);
}

}  // namespace

TEST(Virtual, SameConfigAndSeedGiveByteIdenticalMetrics) {
  harness::TempDir tmp;
  // Jitter, loss and duplication draw from the channel RNG: determinism has something to prove.
  const std::vector<std::string> args = {"--virtual", "--duration", "6", "--netem-m2s",
                                         "delay 100ms 20ms distribution normal loss 2% duplicate 1%", "--netem-s2m",
                                         "delay 50ms 10ms loss 1%", "--set", "master.stale_timeout_ms=1000", "--set",
                                         "slave.stale_timeout_ms=1000", "--quiet"};
  for (const char* d : {"a", "b"}) {
    std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str(d)};
    argv.insert(argv.end(), args.begin(), args.end());
    const auto r = harness::run(argv, 120);
    ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;  // 1 = ran, judged unstable/faulted
    ASSERT_TRUE(std::filesystem::exists(tmp.str(d) + "/metrics.json")) << r.output;
  }
  EXPECT_NE(session_of(tmp.str("a")), session_of(tmp.str("b"))) << "teleop run draws a fresh session id per run";
  const std::string a = harness::slurp(tmp.str("a/metrics.json"));
  const std::string b = harness::slurp(tmp.str("b/metrics.json"));
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b) << "metrics.json must not depend on the session id";
  EXPECT_EQ(harness::slurp(tmp.str("a/slave.csv")), harness::slurp(tmp.str("b/slave.csv")));
  EXPECT_EQ(harness::slurp(tmp.str("a/netem_m2s.csv")), harness::slurp(tmp.str("b/netem_m2s.csv")));

  // Another seed: another draw of the channel (same config otherwise).
  std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("c"),
                                   "--set", "experiment.seed=2"};
  argv.insert(argv.end(), args.begin(), args.end());
  const auto r = harness::run(argv, 120);
  ASSERT_TRUE(std::filesystem::exists(tmp.str("c/metrics.json"))) << r.output;
  EXPECT_NE(harness::slurp(tmp.str("c/netem_m2s.csv")), harness::slurp(tmp.str("a/netem_m2s.csv")));
}

TEST(Virtual, AcceptsTheLiveRunFlagsIncludingNetem) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--virtual",
                               "--duration", "4", "--netem-m2s", "delay 80ms", "--netem-s2m", "delay 30ms loss 10%",
                               "--set", "master.stale_timeout_ms=500", "--set", "slave.stale_timeout_ms=500"},
                              120);
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("virtual time"));
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m.is_object()) << r.output;
  EXPECT_EQ(m["virtual"], true);
  EXPECT_DOUBLE_EQ(m["duration_s"].get<double>(), 4.0) << "--duration";
  EXPECT_EQ(m["cycles"]["master"], 4000);
  // One-way delay = the emulated delay + the modelled DDS hop + waiting for the receiver's next cycle.
  const double m2s = m["one_way_ms"]["m2s"]["p50"].get<double>();
  const double s2m = m["one_way_ms"]["s2m"]["p50"].get<double>();
  EXPECT_GE(m2s, 80.0);
  EXPECT_LE(m2s, 82.0);
  EXPECT_GE(s2m, 30.0);
  EXPECT_LE(s2m, 32.0);
  EXPECT_NEAR(m["loss"]["s2m"].get<double>(), 0.10, 0.03) << m["loss"].dump();
  EXPECT_NEAR(m["loss"]["m2s"].get<double>(), 0.0, 1e-12);
  EXPECT_TRUE(std::filesystem::exists(out + "/netem.json"));
  const auto cfg = harness::slurp(out + "/config.yaml");
  EXPECT_THAT(cfg, HasSubstr("delay 30ms loss 10%")) << "the resolved config records the flags";
  EXPECT_THAT(cfg, HasSubstr("stale_timeout_ms: 500"));

  // A bad netem spec through the flag: exit 2 naming the key, nothing written.
  const auto bad = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("bad"),
                                 "--virtual", "--netem-m2s", "delay soon"},
                                30);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_THAT(bad.output, HasSubstr("network.m2s"));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("bad")));
}

// The SCARA experiment at 100 ms each way, 8 s, once live (three processes, DDS, teleop-netem) and
// once in virtual time: the tracking RMS agrees within 10 %.
TEST(Virtual, AgreesWithALiveRunAt100msEachWay) {
  harness::TempDir tmp;
  const std::vector<std::string> common = {"--duration", "8", "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms",
                                           "--set", "master.stale_timeout_ms=1000", "--set",
                                           "slave.stale_timeout_ms=1000"};
  auto run = [&](const std::string& dir, bool is_virtual) {
    std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str(dir)};
    argv.insert(argv.end(), common.begin(), common.end());
    if (is_virtual) argv.push_back("--virtual");
    const auto r = harness::run(argv, 180);
    const auto m = harness::read_json(tmp.str(dir) + "/metrics.json");
    EXPECT_TRUE(m.is_object()) << dir << " run left no metrics.json (exit " << r.exit_code << "):\n"
                               << r.output << harness::slurp(tmp.str(dir) + "/FAILED");
    return m;
  };
  const auto live = run("live", false);
  const auto virt = run("virtual", true);
  ASSERT_TRUE(live.is_object() && virt.is_object());
  ASSERT_TRUE(live["tracking"]["rms"].is_number()) << live.dump(2);
  ASSERT_TRUE(virt["tracking"]["rms"].is_number()) << virt.dump(2);
  const double l = live["tracking"]["rms"].get<double>();
  const double v = virt["tracking"]["rms"].get<double>();
  EXPECT_LT(std::abs(l - v), 0.10 * l) << "live " << l << " rad vs virtual " << v << " rad";
  // The delays the two runs saw agree too (live adds DDS latency and scheduling, about a ms).
  const double lr = live["rtt_ms"]["p50"].get<double>(), vr = virt["rtt_ms"]["p50"].get<double>();
  EXPECT_NEAR(lr, vr, 5.0);
  EXPECT_EQ(live["stable"], virt["stable"]) << live["stability_reason"] << " / " << virt["stability_reason"];
}
