// Micromanipulation acceptance (paper 000, docs/schemes.md): PHANToM master + MMS slave with the
// reconstructed passivity scheme, measured through `teleop run` as a user runs it — virtual time
// for the bulk, two short live runs over DDS (direct and through the teleop-netem relay).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "harness.hpp"
#include "teleop/metrics/metrics.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace {

constexpr double kAx = 1200.0;      // scheme.a_x of the examples
constexpr double kKeAf = 1e4;       // K_e * a_f
constexpr double kSurface = 20e-6;  // slave.environment.surface_m
constexpr double kObjectK = 100.0;  // slave.environment.stiffness_N_per_m

// The free-space variant of the contact example: object removed, ±72 mm / ±24 mm sine at 0.5 Hz
// on the master (±60 µm / ±20 µm at the slave, fig. 13).
std::vector<std::string> free_space_args() {
  return {"--set", "slave.environment.kind=free", "--set", "master.operator.kind=sine", "--set",
          "master.operator.amplitude_m=[0.072, 0.024, 0]", "--set", "master.operator.frequency_hz=0.5"};
}

// Live on a shared 2-core machine: a process can stall ~100 ms; the 50 ms lease would (correctly)
// fault the run. The safety tests cover the short timeouts.
std::vector<std::string> tolerant_live_args() {
  return {"--set", "dds.lease_ms=500", "--set", "dds.deadline_ms=200", "--set", "master.stale_timeout_ms=500",
          "--set", "slave.stale_timeout_ms=500"};
}

harness::Result teleop_run(const std::string& example, const std::string& out, std::vector<std::string> extra,
                           bool is_virtual, double timeout_s = 120) {
  std::vector<std::string> a = {bin("teleop"), "run", src(example), "--out", out};
  if (is_virtual) a.push_back("--virtual");
  a.insert(a.end(), extra.begin(), extra.end());
  return harness::run(a, timeout_s);
}

std::vector<std::string> delay(int ms) {
  const std::string d = "delay " + std::to_string(ms) + "ms";
  return {"--set", "network.m2s=" + d, "--set", "network.s2m=" + d};
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

double column_max_abs(const teleop::metrics::CsvTable& t, const std::string& c, double from_s = 0.0) {
  const int ci = t.col(c), ti = t.col("t_s");
  double m = 0;
  for (const auto& r : t.rows) {
    if (r[static_cast<std::size_t>(ti)] >= from_s) m = std::max(m, std::abs(r[static_cast<std::size_t>(ci)]));
  }
  return m;
}

}  // namespace

TEST(Mms, FreeSpaceSlaveFollowsTheScaledMasterVirtual) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = teleop_run("examples/mms_passivity.yaml", out, free_space_args(), true);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m["tracking"]["rms"].is_number()) << m.dump(2);
  const double rms = m["tracking"]["rms"].get<double>(), mx = m["tracking"]["max"].get<double>();
  const auto s = teleop::metrics::read_csv(out + "/slave.csv");
  const double peak = column_max_abs(s, "x0");
  std::printf("[mms] free space, virtual, no delay: slave peak %.1f um, tracking rms %.3f um, max %.3f um\n", peak * 1e6,
              rms * 1e6, mx * 1e6);
  EXPECT_EQ(m["scheme"], "passivity");
  EXPECT_GT(peak, 55e-6);  // the ±60 µm motion of fig. 13
  // "Almost perfect" (fig. 13): the curves coincide at the plot's scale, a line width ≈ 1 % of the
  // ±60 µm range. Bound: rms ≤ 1.2 µm (2 % of the amplitude; the whole run, start included).
  EXPECT_LT(rms, 1.2e-6) << m.dump(2);
  EXPECT_TRUE(m["stable"].get<bool>());
}

TEST(Mms, ContactForceHasTheSignAndScaleOfAfVirtual) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = teleop_run("examples/mms_passivity.yaml", out, {}, true);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m["force"]["rms"].is_number()) << m.dump(2);
  EXPECT_DOUBLE_EQ(m["force"]["master_per_slave"].get<double>(), -kKeAf);
  const auto s = teleop::metrics::read_csv(out + "/slave.csv");
  const auto ms = teleop::metrics::read_csv(out + "/master.csv");
  ASSERT_EQ(s.rows.size(), ms.rows.size());  // virtual: both on the same 1 kHz grid
  const int t = s.col("t_s"), sx = s.col("x0"), sy = s.col("x1"), sf = s.col("f0"), mu = ms.col("u0"), my = ms.col("x1");
  // Press window (3–6.5 s): rendered master force against the slave's sensed force.
  double su = 0, sfs = 0, pen = 0;
  int n = 0;
  double y_err = 0, x_end = -1;
  for (std::size_t k = 0; k < s.rows.size(); ++k) {
    const auto& a = s.rows[k];
    pen = std::max(pen, a[sx] - kSurface);
    if (a[t] > 3.0 && a[t] < 6.5) {
      su += ms.rows[k][mu];
      sfs += a[sf];
      ++n;
    }
    if (a[t] < 2.0) y_err = std::max(y_err, std::abs(a[sy] - ms.rows[k][my] / kAx));
    if (a[t] > 11.9) x_end = std::max(x_end, a[sx]);
  }
  ASSERT_GT(n, 0);
  su /= n;
  sfs /= n;
  const double ratio = su / sfs;
  std::printf("[mms] contact, virtual: press 3-6.5 s mean f_s %.3e N, master force %.3f N, ratio %.0f (-K_e a_f = %.0f); "
              "max penetration %.2f um; y error 0-2 s max %.2f um; slave x at the end %.2f um; metrics force rms %.3f N\n",
              sfs, su, ratio, -kKeAf, pen * 1e6, y_err * 1e6, x_end * 1e6, m["force"]["rms"].get<double>());
  EXPECT_GT(sfs, 0.0);  // the probe pushes +x
  EXPECT_LT(su, 0.0);   // the operator is pushed back
  EXPECT_NEAR(ratio, -kKeAf, 0.1 * kKeAf);
  // Penetration bound: static δ = K_s λ Δ/(k_e + K_s λ) ≤ 0.46 µm for the 40 µm commanded overshoot,
  // plus the impact: the sliding term pushes with K_s ẋ_md ≤ 10 · 30 µm/s = 3e-4 N -> 3 µm.
  EXPECT_LT(pen, 4e-6);
  EXPECT_LT(y_err, 2e-6);       // free motion before the approach (was ~6 µm off, docs/schemes.md)
  EXPECT_LT(x_end, kSurface);   // released when the master retreats (was stuck pressing)
  EXPECT_TRUE(m["stable"].get<bool>());
}

TEST(Mms, PrimarySensorFaultSwitchesToSecondaryVirtual) {
  // The paper's fig. 8 demonstration (examples/mms_sensor_fault.yaml): a 1 mN bias on the primary's
  // contact axis (x) only, 7.5-8.5 s, under the sustained press.
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = teleop_run("examples/mms_sensor_fault.yaml", out, {}, true);
  EXPECT_EQ(r.exit_code, 1) << "a run that faulted exits 1\n" << r.output;  // the contract
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m["faults"].is_array()) << m.dump(2);
  double t_fault = -1;
  int sensor_faults = 0;
  for (const auto& f : m["faults"]) {
    if (f["cause"].get<std::string>().find("scheme: primary force sensor fault") != std::string::npos) {
      if (t_fault < 0) t_fault = f["t_s"].get<double>();
      ++sensor_faults;
    }
  }
  ASSERT_GE(t_fault, 0.0) << m["faults"].dump(2);
  const double t_inj = 7.5, dt = 1e-3;  // examples/mms_sensor_fault.yaml
  const auto s = teleop::metrics::read_csv(out + "/slave.csv");
  const auto ms = teleop::metrics::read_csv(out + "/master.csv");
  const int t = s.col("t_s"), sx = s.col("x0"), tx = s.col("tx_f0"), f0 = s.col("f0"), f1 = s.col("f1");
  const int mt = ms.col("t_s"), u1 = ms.col("u1"), u2 = ms.col("u2");
  ASSERT_GE(tx, 0) << "the slave log carries the force it sent";
  double spike = 0, primary_jump = 0, other_axis = 0, in_contact_at_fault = 0;
  for (const auto& row : s.rows) {
    const double tk = row[t];
    const double fe = kObjectK * std::max(0.0, row[sx] - kSurface);
    if (tk >= t_inj && tk < t_inj + 0.1) {
      spike = std::max(spike, std::abs(row[tx] - fe));
      primary_jump = std::max(primary_jump, row[f0] - fe);
      other_axis = std::max(other_axis, std::abs(row[f1]));
      if (tk < t_inj + dt) in_contact_at_fault = fe;
    }
  }
  // What the operator feels on the axes without contact after the switch (y, z), rms.
  double s2 = 0;
  int n = 0;
  for (const auto& row : ms.rows) {
    if (row[mt] >= t_fault && row[mt] < t_inj + 1.0) {
      s2 += row[u1] * row[u1] + row[u2] * row[u2];
      n += 2;
    }
  }
  const double free_axes_rms = n ? std::sqrt(s2 / n) : 0.0;
  std::printf("[mms] sensor fault, virtual: injected %.3f s (contact force then %.2e N), logged %.3f s (%.0f samples), "
              "primary x off by %.2e N, primary y |f| <= %.2e N, max |f_s - k_e d| within 100 ms %.2e N, rendered rms on "
              "y/z after the switch %.4f N, %d sensor fault event(s), exit %d\n",
              t_inj, in_contact_at_fault, t_fault, (t_fault - t_inj) / dt, primary_jump, other_axis, spike, free_axes_rms,
              sensor_faults, r.exit_code);
  EXPECT_GT(in_contact_at_fault, 1e-5);       // under sustained contact
  EXPECT_GE(t_fault, t_inj);
  EXPECT_LE(t_fault, t_inj + 2 * dt + 1e-9);  // within two samples
  EXPECT_GT(primary_jump, 5e-4);              // the fault was really there, on x
  EXPECT_LT(other_axis, 1e-4);                // and only on x
  EXPECT_LT(spike, 5e-5);
  EXPECT_LT(free_axes_rms, 0.02);  // the secondary's noise stays off the axes without contact

  // The fault-free run: `force` is the real rendering error (rendered vs scaled sent force).
  const auto out2 = tmp.str("nofault");
  const auto r2 = teleop_run("examples/mms_sensor_fault.yaml", out2, {"--set", "slave.device.faults=[]"}, true);
  const auto m2 = harness::read_json(out2 + "/metrics.json");
  ASSERT_TRUE(m2["force"]["rms"].is_number()) << r2.output;
  std::printf("[mms] sensor fault example without the fault: force rms %.4f N (rendered vs -K_e a_f x sent), with the "
              "fault %.4f N\n", m2["force"]["rms"].get<double>(), m["force"]["rms"].get<double>());
  EXPECT_LT(m2["force"]["rms"].get<double>(), 0.05);
}

TEST(Mms, DelayOutcomeIsRecordedVirtual) {
  // The scheme has no delay compensation (docs/schemes.md): free space must stay stable; contact
  // under delay bounces on the object, which the classifier now calls a slave-side limit cycle
  // (rule contact_bounce, exit 1); at zero delay the contact holds (exit 0).
  for (int d : {0, 10, 100}) {
    for (int contact = 0; contact < 2; ++contact) {
      harness::TempDir tmp;
      const auto out = tmp.str("run");
      const auto r = teleop_run("examples/mms_passivity.yaml", out, (contact ? std::vector<std::string>{} : free_space_args()) + delay(d), true);
      const bool bounces = contact && d > 0;
      ASSERT_EQ(r.exit_code, bounces ? 1 : 0) << r.output;
      const auto m = harness::read_json(out + "/metrics.json");
      ASSERT_TRUE(m["stable"].is_boolean()) << m.dump(2);
      const auto s = teleop::metrics::read_csv(out + "/slave.csv");
      double pen = 0;  // max penetration into the object (contact runs)
      for (const auto& row : s.rows) pen = std::max(pen, row[static_cast<std::size_t>(s.col("x0"))] - kSurface);
      std::printf("[mms] one-way %3d ms, %s: stable %s (%s); tracking rms %.2f um (delay-compensated %.2f um); "
                  "force rms %.3f N; max penetration %.2f um\n",
                  d, contact ? "contact   " : "free space", m["stable"].get<bool>() ? "yes" : "no",
                  m["stability_reason"].get<std::string>().c_str(), m["tracking"]["rms"].get<double>() * 1e6,
                  m["tracking_delay_compensated"]["rms"].get<double>() * 1e6, m["force"]["rms"].get<double>(), contact ? pen * 1e6 : 0.0);
      if (!bounces) {
        EXPECT_TRUE(m["stable"].get<bool>()) << d << " ms";
      } else {
        EXPECT_EQ(m["stability"]["rule"], "contact_bounce") << d << " ms";
        EXPECT_EQ(m["stability"]["side"], "slave") << d << " ms";
        EXPECT_GE(m["contact"]["bounces"].get<int>(), 3) << d << " ms";
      }
    }
  }
}

struct MmsBad {
  const char* name;
  std::vector<std::string> set;
  const char* key;
};

class MmsBadInput : public testing::TestWithParam<MmsBad> {};

TEST_P(MmsBadInput, ExitsTwoNamingTheKey) {
  harness::TempDir tmp;
  std::vector<std::string> extra;
  for (const auto& kv : GetParam().set) extra.insert(extra.end(), {"--set", kv});
  const auto r = teleop_run("examples/mms_passivity.yaml", tmp.str("run"), extra, true);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr(GetParam().key));
}

INSTANTIATE_TEST_SUITE_P(Mms, MmsBadInput,
                         testing::Values(MmsBad{"negative_stiffness", {"slave.environment.stiffness_N_per_m=-1"},
                                                "slave.environment.stiffness_N_per_m"},
                                         MmsBad{"zero_damping_ratio", {"slave.device.damping_ratio=0"}, "slave.device.damping_ratio"},
                                         MmsBad{"inverted_dac_range", {"slave.device.dac_min_V=10", "slave.device.dac_max_V=0"},
                                                "slave.device.dac_max_V"}),
                         [](const testing::TestParamInfo<MmsBad>& i) { return std::string(i.param.name); });

TEST(Mms, FreeSpaceLiveOverDds) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = teleop_run("examples/mms_passivity.yaml", out, free_space_args() + tolerant_live_args() + std::vector<std::string>{"--duration", "5"},
                            false, 90);
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::Required));
  const auto m = harness::read_json(out + "/metrics.json");
  EXPECT_EQ(m["virtual"], false);
  ASSERT_TRUE(m["tracking"]["rms"].is_number()) << m.dump(2);
  const double rms = m["tracking"]["rms"].get<double>();
  std::printf("[mms] free space, live DDS, no delay: tracking rms %.3f um, rtt p50 %.2f ms\n", rms * 1e6,
              m["rtt_ms"]["p50"].get<double>());
  // The fine bound (1.2 µm) is asserted in virtual time; live measures 0.6-1.2 µm on a quiet host.
  // Live adds the host's stalls of the loops: at the slave's peak speed (2 pi 0.5 Hz 60 µm = 190
  // µm/s) a stall of G s adds a ramp of error, harness::stall_tracking_rms of this run's measured
  // stalls (one 0.1 s stall: 1.5 µm over 5 s). Bound 3 µm (2.5x the virtual bound for DDS latency
  // and loop jitter) plus that: the slave follows; a scheme or wiring fault is >= 20 µm.
  const double stall_rms = harness::stall_tracking_rms(out, 190e-6);
  if (harness::faulted(out)) {
    std::cout << "[ not judged ] tracking: the run faulted during a host stall (reported above)\n";
  } else {
    EXPECT_LT(rms, 3e-6 + stall_rms) << "stalls allow " << stall_rms * 1e6 << " um\n" << m.dump(2);
  }
  EXPECT_TRUE(m["stable"].get<bool>());
}

TEST(Mms, TenMillisecondsLiveThroughTheRelay) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = teleop_run("examples/mms_passivity.yaml", out,
                            free_space_args() + tolerant_live_args() + delay(10) + std::vector<std::string>{"--duration", "5"}, false, 90);
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::Required));
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m["stable"].is_boolean()) << m.dump(2);
  ASSERT_TRUE(m["one_way_ms"]["m2s"]["p50"].is_number()) << m.dump(2);
  std::printf("[mms] free space, live through teleop-netem, 10 ms one-way: stable %s, one-way m2s p50 %.2f ms, "
              "tracking rms %.3f um (delay-compensated %.3f um)\n",
              m["stable"].get<bool>() ? "yes" : "no", m["one_way_ms"]["m2s"]["p50"].get<double>(),
              m["tracking"]["rms"].get<double>() * 1e6, m["tracking_delay_compensated"]["rms"].get<double>() * 1e6);
  // 10 ms plus the pick-up by the receiver's next 1 kHz cycle (<= 1 ms) and two DDS hops through
  // the relay (well under 1 ms each on loopback): 10-13 ms; +-3 ms keeps 1 ms below for the
  // release timing.
  EXPECT_NEAR(m["one_way_ms"]["m2s"]["p50"].get<double>(), 10.0, 3.0);
  EXPECT_TRUE(m["stable"].get<bool>());
}
