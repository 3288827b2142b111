// The delay-robust schemes through the real factory and runner (`teleop run … --virtual`):
// examples/scara_wave.yaml (SCARA, soft operator grip, 250 ms each way) with wave variables, against
// the existing pid_coupling in the same setup; examples/mms_wave.yaml (PHANToM -> MMS contact,
// 100 ms each way) against the passivity scheme in the same condition. docs/schemes.md (## wave)
// has the numbers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "teleop/runner/virtual.hpp"
#include "teleop/metrics/metrics.hpp"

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
  // passivity, wave and tdpa exist for the MMS; anything else is rejected naming the key.
  r = harness::run({bin("teleop"), "run", src("examples/mms_passivity.yaml"), "--out", tmp.str("b"), "--virtual", "--set",
                    "scheme.kind=hinf"},
                   60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scheme.kind"), std::string::npos) << r.output;
  // The MMS wave scheme validates its own keys: b must be positive, passivity keys are unknown.
  r = harness::run({bin("teleop"), "run", src("examples/mms_wave.yaml"), "--out", tmp.str("c"), "--virtual", "--set", "scheme.b=0"},
                   60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scheme.b"), std::string::npos) << r.output;
  r = harness::run({bin("teleop"), "run", src("examples/mms_wave.yaml"), "--out", tmp.str("d"), "--virtual", "--set", "scheme.K_e=10"},
                   60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("K_e"), std::string::npos) << r.output;
}

namespace {

// Contact indicators of docs/schemes.md from slave.csv / master.csv: max penetration into the
// object (surface 20 µm), contact breaks in the hold (4–9 s: in contact = x > surface + 0.2 µm,
// broken = back below surface − 0.2 µm; the band keeps the 61 nm position LSB from counting), and
// the master's speed rms in the hold (the operator's hand shaken by the bouncing).
struct ContactIndicators {
  double penetration_m = 0.0;
  int breaks_in_hold = 0;
  double master_speed_rms_mps = 0.0;
};

ContactIndicators contact_indicators(const std::string& dir) {
  constexpr double kSurface_m = 20e-6, kBand_m = 0.2e-6;  // slave.environment.surface_m, hysteresis
  const auto s = teleop::metrics::read_csv(dir + "/slave.csv");
  const auto m = teleop::metrics::read_csv(dir + "/master.csv");
  ContactIndicators c;
  const int st = s.col("t_s"), sx = s.col("x0"), mt = m.col("t_s"), mv = m.col("v0");
  bool in = false;
  for (const auto& r : s.rows) {
    c.penetration_m = std::max(c.penetration_m, r[sx] - kSurface_m);
    if (r[sx] > kSurface_m + kBand_m) in = true;
    if (in && r[sx] < kSurface_m - kBand_m) {
      in = false;
      if (r[st] >= 4.0 && r[st] <= 9.0) ++c.breaks_in_hold;
    }
  }
  double v2 = 0;
  int n = 0;
  for (const auto& r : m.rows) {
    if (r[mt] < 4.0 || r[mt] > 9.0) continue;
    v2 += r[mv] * r[mv];
    ++n;
  }
  c.master_speed_rms_mps = n ? std::sqrt(v2 / n) : 0.0;
  return c;
}

}  // namespace

// Measured (virtual, 100 ms each way; docs/schemes.md "### wave for the micromanipulation setup"):
//   wave (example: b 5, 5 Hz filter): stable, channel_J +0.0062 J, max penetration 1.34 µm,
//     0 contact breaks in the hold, master speed 4.4 mm/s rms in the hold;
//   passivity (mms_passivity.yaml): stable (bounded) but bouncing: penetration 9.21 µm, 9 breaks,
//     93 mm/s.
// Bounds with margin: wave penetration < 0.5 x passivity's, no break in the hold against >= 3,
// master speed < 0.25 x passivity's.
TEST(Schemes, MmsWaveHoldsTheContactWherePassivityBouncesAt100ms) {
  harness::TempDir tmp;
  auto r = harness::run({bin("teleop"), "run", src("examples/mms_wave.yaml"), "--out", tmp.str("wave"), "--virtual", "--quiet"}, 300);
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
  r = harness::run({bin("teleop"), "run", src("examples/mms_passivity.yaml"), "--out", tmp.str("pass"), "--virtual", "--quiet",
                    "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms"},
                   300);
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
  const auto wave = harness::read_json(tmp.str("wave/metrics.json"));
  EXPECT_EQ(wave["scheme"], "wave");
  EXPECT_TRUE(wave["stable"].get<bool>()) << wave["stability_reason"];
  ASSERT_TRUE(wave["energy"]["channel_J"].is_number()) << wave.dump(2);
  EXPECT_GE(wave["energy"]["channel_J"].get<double>(), -1e-3);  // passive channel
  EXPECT_DOUBLE_EQ(wave["force"]["master_per_slave"].get<double>(), -1e4);  // -a_f
  const ContactIndicators w = contact_indicators(tmp.str("wave"));
  const ContactIndicators p = contact_indicators(tmp.str("pass"));
  std::printf("[schemes] mms contact, 100 ms each way: wave penetration %.2f um, %d breaks, %.1f mm/s; passivity %.2f um, "
              "%d breaks, %.1f mm/s\n",
              w.penetration_m * 1e6, w.breaks_in_hold, w.master_speed_rms_mps * 1e3, p.penetration_m * 1e6, p.breaks_in_hold,
              p.master_speed_rms_mps * 1e3);
  EXPECT_GT(w.penetration_m, 0.0);  // it did reach the object
  EXPECT_LT(w.penetration_m, 0.5 * p.penetration_m);
  EXPECT_EQ(w.breaks_in_hold, 0);
  EXPECT_GE(p.breaks_in_hold, 3);
  EXPECT_LT(w.master_speed_rms_mps, 0.25 * p.master_speed_rms_mps);
  EXPECT_EQ(harness::read_json(tmp.str("pass/metrics.json"))["stability"]["rule"], "contact_bounce");

  // TDPA (control::MmsTdpaSlave) holds it too, with a channel that stays passive.
  r = harness::run({bin("teleop"), "run", src("examples/mms_passivity.yaml"), "--out", tmp.str("tdpa"), "--virtual", "--quiet",
                    "--set", "scheme={kind: tdpa}", "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms"},
                   300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto td = harness::read_json(tmp.str("tdpa/metrics.json"));
  EXPECT_EQ(td["scheme"], "tdpa");
  ASSERT_TRUE(td["energy"]["channel_J"].is_number()) << td.dump(2);
  EXPECT_GE(td["energy"]["channel_J"].get<double>(), 0.0);
  const ContactIndicators t = contact_indicators(tmp.str("tdpa"));
  std::printf("[schemes] mms contact, 100 ms each way: tdpa penetration %.2f um, %d breaks, channel %.4f J\n",
              t.penetration_m * 1e6, t.breaks_in_hold, td["energy"]["channel_J"].get<double>());
  EXPECT_EQ(t.breaks_in_hold, 0);
  EXPECT_LT(t.penetration_m, 0.5 * p.penetration_m);
}
