// network.mode: inline (each receiving node emulates its direction with net::InlineLink: no
// emulator process, no extra DDS hop) and dds.phase_lock (the slave cycles on the master's
// sample, the master uses the reply in the same cycle): live `teleop run` on localhost, the
// realized delay, loss and round trip read back from metrics.json.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "harness.hpp"

using harness::bin;
using harness::src;

namespace {

struct LiveRun {
  harness::Result r;
  nlohmann::json m;
  std::string out;
};

LiveRun teleop_run(const harness::TempDir& tmp, const std::string& name, const std::vector<std::string>& extra) {
  LiveRun run;
  run.out = tmp.str(name);
  std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", run.out, "--quiet"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  run.r = harness::run(argv, 120);
  run.m = harness::read_json(run.out + "/metrics.json");
  return run;
}

// Completed: exit 0, or 1 only for the experiment's own checks (no FAILED marker).
::testing::AssertionResult completed(const LiveRun& run) {
  const bool failed_process = std::filesystem::exists(run.out + "/FAILED");
  if ((run.r.exit_code == 0 || (run.r.exit_code == 1 && !failed_process)) && run.m.is_object()) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "exit " << run.r.exit_code << "\n" << run.r.output;
}

double num(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

const std::vector<std::string> kLongStale = {"--set", "master.stale_timeout_ms=2000", "--set",
                                             "slave.stale_timeout_ms=2000", "--set", "dds.deadline_ms=2000",
                                             "--set", "dds.lease_ms=3000"};

}  // namespace

TEST(InlineMode, DelayAndLossRealizedWithoutAnEmulatorProcess) {
  harness::TempDir tmp;
  std::vector<std::string> args = {"--duration", "5", "--netem-m2s", "delay 50ms loss 20%", "--netem-s2m",
                                   "delay 50ms", "--set", "network.mode=inline"};
  args.insert(args.end(), kLongStale.begin(), kLongStale.end());
  // One run, no retry: the figures below are medians and a share over ~5000 samples, which a host
  // stall of some ms moves by far less than their bounds (stated at each).
  const LiveRun run = teleop_run(tmp, "inline", args);
  ASSERT_TRUE(completed(run));
  const auto& m = run.m;
  std::cout << "[ measured ] inline: one-way p50 m2s " << num(m["one_way_ms"]["m2s"]["p50"]) << " ms, s2m "
            << num(m["one_way_ms"]["s2m"]["p50"]) << " ms; rtt p50 " << num(m["rtt_ms"]["p50"]) << " ms; loss m2s "
            << num(m["loss"]["m2s"]) << "\n";
  // Two processes only: no relay, no emulator output.
  EXPECT_FALSE(std::filesystem::exists(run.out + "/netem.log"));
  EXPECT_FALSE(std::filesystem::exists(run.out + "/netem.json"));
  // The configured delay, counted from the sender's stamp, plus at most about a cycle of pick-up
  // (p50: 50 ms + half a 1 ms cycle on average; ±1.5 ms leaves a cycle of slack either way).
  EXPECT_NEAR(num(m["one_way_ms"]["m2s"]["p50"]), 50.5, 1.5) << m.dump(2);
  EXPECT_NEAR(num(m["one_way_ms"]["s2m"]["p50"]), 50.5, 1.5) << m.dump(2);
  EXPECT_NEAR(num(m["rtt_ms"]["p50"]), 101.0, 3.0) << m.dump(2);
  // Binomial: sd = sqrt(0.2 * 0.8 / 5000) = 0.0057, so ±0.03 is more than 5 sd.
  EXPECT_NEAR(num(m["loss"]["m2s"]), 0.20, 0.03) << m.dump(2);
  EXPECT_LT(num(m["loss"]["s2m"]), 0.01) << m.dump(2);
  // Each receiving node's account of its direction.
  const auto slave = harness::read_json(run.out + "/inline_slave.json");
  ASSERT_TRUE(slave.is_object());
  EXPECT_EQ(slave["mode"], "inline");
  EXPECT_GT(num(slave["m2s"]["received"]), 4000.0);
  EXPECT_NEAR(num(slave["m2s"]["dropped"]) / num(slave["m2s"]["received"]), 0.20, 0.03);
  EXPECT_NEAR(num(slave["m2s"]["delay_ms"]["p50"]), 50.0, 1e-6);  // drawn: exactly the configured delay
  const auto master = harness::read_json(run.out + "/inline_master.json");
  ASSERT_TRUE(master.is_object());
  EXPECT_EQ(num(master["s2m"]["dropped"]), 0.0);
}

TEST(PhaseLock, MasterUsesTheReplyWithinItsOwnCycle) {
  harness::TempDir tmp;
  // Without phase lock each side picks the other's sample up at its next cycle: the round trip a
  // node measures is about one period (1 ms) or more. Phase-locked, the reply to this cycle's
  // sample is used in this cycle: well under a period.
  // One run, no retry. A host stall longer than the 50 ms staleness limit trips the watchdog in
  // either mode; such a trip is reported, not failed (harness::audit_faults). Any other fault
  // (a trip without a measured stall: the lock starving a side) fails the test.
  const LiveRun run = teleop_run(tmp, "locked", {"--duration", "3", "--set", "dds.phase_lock=true"});
  ASSERT_TRUE(completed(run));
  std::cout << "[ measured ] phase-locked rtt p50 " << num(run.m["rtt_ms"]["p50"]) << " ms, p99 "
            << num(run.m["rtt_ms"]["p99"]) << " ms\n";
  // The median of ~3000 round trips: a stall moves a few hundred samples at most, not the median.
  EXPECT_LT(num(run.m["rtt_ms"]["p50"]), 0.9) << run.m.dump(2);
  const harness::FaultAudit audit = harness::audit_faults(run.out);
  EXPECT_TRUE(audit.all_explained()) << "a fault no host stall explains:\n" << audit.text() << run.m.dump(2);
  if (audit.faults() > 0) std::cout << "[ stalled  ] " << audit.faults() << " fault(s) during host stalls\n" << audit.text();
  EXPECT_GT(num(run.m["cycles"]["master"]), 2500.0) << run.m.dump(2);
}
