// Virtual time as a user runs it (`teleop run CONFIG --virtual`): deterministic for a config and
// seed whatever session id `teleop run` draws, the same flags as a live run, and the same answer
// as a live run of the same experiment.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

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
// once in virtual time: the tracking RMS and the round trip agree.
TEST(Virtual, AgreesWithALiveRunAt100msEachWay) {
  harness::TempDir tmp;
  // 100 ms each way: stale only after 1 s, and the DDS deadline/lease as long (their defaults,
  // 20/50 ms, would trip on a host stall; timing is the safety tests' subject).
  const std::vector<std::string> common = {"--duration", "8", "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms",
                                           "--set", "master.stale_timeout_ms=1000", "--set",
                                           "slave.stale_timeout_ms=1000", "--set", "dds.deadline_ms=1000", "--set",
                                           "dds.lease_ms=2000"};
  auto run = [&](const std::string& dir, bool is_virtual) {
    std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str(dir)};
    argv.insert(argv.end(), common.begin(), common.end());
    if (is_virtual) argv.push_back("--virtual");
    return harness::run(argv, 180);
  };
  const auto rl = run("live", false);
  ASSERT_TRUE(harness::live_run_ok(rl, tmp.str("live"), harness::Stability::NotJudged));
  const auto rv = run("virtual", true);
  ASSERT_TRUE(rv.exit_code == 0 || rv.exit_code == 1) << rv.output;  // 1 = ran, judged unstable
  const auto live = harness::read_json(tmp.str("live/metrics.json"));
  const auto virt = harness::read_json(tmp.str("virtual/metrics.json"));
  ASSERT_TRUE(virt.is_object()) << rv.output;
  ASSERT_TRUE(live["tracking"]["rms"].is_number()) << live.dump(2);
  ASSERT_TRUE(virt["tracking"]["rms"].is_number()) << virt.dump(2);
  // The round trip: live adds what virtual time models only on average, the DDS hops (four through
  // the relay, each well under 1 ms on loopback) and the relay's release timing: 1-3 ms measured.
  // The median of 8000 samples does not move with a few stalls. Bound 5 ms.
  const double lr = live["rtt_ms"]["p50"].get<double>(), vr = virt["rtt_ms"]["p50"].get<double>();
  EXPECT_NEAR(lr, vr, 5.0);
  if (harness::faulted(tmp.str("live"))) {
    std::cout << "[ not judged ] tracking: the live run faulted during a host stall (reported above)\n";
    return;
  }
  // Tracking: the error of a follower lagging tau behind a sine of frequency f is proportional to
  // sin(pi f tau), so a relative change of the lag moves it by about the same fraction (x cot x =
  // 0.93 at pi f tau = pi 0.5 Hz 0.3 s). The live lag is longer by half the RTT difference (<= 2.5
  // ms of >= 200 ms: 1.3 %); the loops' measured stalls add harness::stall_tracking_rms (at the
  // operator's peak joint speed 2 pi 0.5 Hz 0.5 rad = 1.6 rad/s). Bound: 10 % of the live value
  // (7x the lag term: the live start-up, DDS discovery, shifts the operator's phase against the
  // slave's settling) plus the stall term.
  const double l = live["tracking"]["rms"].get<double>();
  const double v = virt["tracking"]["rms"].get<double>();
  const double stall = harness::stall_tracking_rms(tmp.str("live"), 1.6);
  EXPECT_LT(std::abs(l - v), 0.10 * l + stall) << "live " << l << " rad vs virtual " << v << " rad; stalls allow "
                                               << stall << " rad";
  EXPECT_EQ(live["stable"], virt["stable"]) << live["stability_reason"] << " / " << virt["stability_reason"];
}
