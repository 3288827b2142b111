// The delay-robust schemes through the real factory and runner (`teleop run … --virtual`):
// examples/scara_wave.yaml (SCARA, soft operator grip, 250 ms each way) with wave variables, against
// the existing pid_coupling in the same setup. docs/schemes.md (## wave) has the numbers.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "harness.hpp"

using harness::bin;
using harness::src;

namespace {

nlohmann::json run_virtual(const harness::TempDir& tmp, const std::string& name, const std::vector<std::string>& extra) {
  std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_wave.yaml"), "--out", tmp.str(name), "--virtual",
                                   "--quiet"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  const auto r = harness::run(argv, 300);
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
  return nlohmann::json::parse(harness::slurp(tmp.str(name + "/metrics.json")));
}

}  // namespace

TEST(Schemes, WaveStaysBoundedWherePidCouplingFallsIntoALimitCycle) {
  harness::TempDir tmp;
  const auto wave = run_virtual(tmp, "wave", {});
  const auto pid = run_virtual(
      tmp, "pid", {"--set", "scheme={kind: pid_coupling, gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}}"});
  EXPECT_EQ(wave["scheme"], "wave");
  EXPECT_TRUE(wave["stable"].get<bool>()) << wave["stability_reason"];
  // The channel stayed passive: it holds the energy of the waves in transit (>= 0).
  ASSERT_TRUE(wave["energy"]["channel_J"].is_number());
  EXPECT_GE(wave["energy"]["channel_J"].get<double>(), 0.0);
  // 0.5/0.3 rad sine at 0.25 Hz: a follower lagging by the 250 ms delay alone is off by ≈0.22 rad rms.
  EXPECT_LT(wave["tracking"]["rms"].get<double>(), 0.6);
  // The PID coupling in the same setup swings the arms far beyond the operator's motion. The
  // classifier calls it "bounded" (the limit cycle is established before the second quarter and
  // the 12 V drive bounds it), so the comparison is on the tracking error.
  EXPECT_GT(pid["tracking"]["rms"].get<double>(), 3.0 * wave["tracking"]["rms"].get<double>());
}

TEST(Schemes, UnknownSchemeKeyAndMmsKindAreRejectedWithExit2) {
  harness::TempDir tmp;
  auto r = harness::run({bin("teleop"), "run", src("examples/scara_wave.yaml"), "--out", tmp.str("a"), "--virtual", "--set",
                         "scheme.b=0"},
                        60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scheme.b"), std::string::npos) << r.output;
  r = harness::run({bin("teleop"), "run", src("examples/mms_passivity.yaml"), "--out", tmp.str("b"), "--virtual", "--set",
                    "scheme.kind=wave"},
                   60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scheme.kind"), std::string::npos) << r.output;
}
