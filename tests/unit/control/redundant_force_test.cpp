// Fault-tolerant redundant force sensing (control/redundant_force.hpp, eq. 13, fig. 7–8) fed by the
// plant's strain-gauge and capacitive sensor models (plant/force_sensors.hpp), as in fig. 8.
#include "teleop/control/redundant_force.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>

#include "teleop/core/error.hpp"
#include "teleop/plant/force_sensors.hpp"

namespace teleop::control {
namespace {

using core::Vec3;
using plant::FaultKind;
using plant::FaultSpec;
using plant::ForceSensor;
using plant::ForceSensorParams;

// Fig. 8-like force: no contact, then contact from 0.4 s rising to 5e-5 N at 0.6 s, slow wobble.
double true_force(double t) {
  if (t < 0.4) return 0.0;
  if (t < 0.6) return 5e-5 * (t - 0.4) / 0.2;
  return 5e-5 + 1e-5 * std::sin(2.0 * t);
}

struct Outcome {
  std::optional<std::uint64_t> detected;
  std::uint64_t fault_sample = 0;
  double max_err_before = 0;  ///< max |out − f| before the fault (after 50 ms of settling)
  double max_err_after = 0;   ///< max |out − f| in the 100 ms after the fault
  double max_out_zero = 0;    ///< max |out| with no contact (drift compensation)
  bool on_secondary_at_end = false;
  int events = 0;
};

using ForceFn = double (*)(double);

Outcome run(const FaultSpec* fault, double duration_s, RedundantForceParams rp = {}, ForceFn force = true_force) {
  ForceSensor fp(ForceSensorParams::strain_gauge()), fs(ForceSensorParams::capacitive());
  if (fault != nullptr) fp.inject(*fault);
  RedundantForce rf(rp);
  const double dt = 1e-3;
  Outcome r;
  const int n = static_cast<int>(std::lround(duration_s / dt));
  for (int k = 1; k <= n; ++k) {
    const double t = k * dt;
    const double f = force(t);
    const Vec3 F(f, 0, 0);
    const Vec3& a = fp.sample(F, t, dt);
    const Vec3& b = fs.sample(F, t, dt);
    const double out = rf.step(a, b, dt)(0);
    const std::uint64_t idx = rf.samples() - 1;
    if (fault != nullptr && r.fault_sample == 0 && t >= fault->t_s) r.fault_sample = idx;
    if (rf.fault_detected_this_step()) {
      ++r.events;
      if (!r.detected) r.detected = rf.fault_detected_sample();
    }
    const double err = std::abs(out - f);
    const bool before = fault == nullptr || t < fault->t_s;
    if (before && t > 0.05) r.max_err_before = std::max(r.max_err_before, err);
    if (fault != nullptr && t >= fault->t_s && t < fault->t_s + 0.1) r.max_err_after = std::max(r.max_err_after, err);
    if (t < 0.4 && t > 0.05) r.max_out_zero = std::max(r.max_out_zero, std::abs(out));
  }
  r.on_secondary_at_end = rf.source() == ForceSource::Secondary;
  return r;
}

TEST(RedundantForce, NoFalseAlarmAndDriftIsZeroedWithoutContact) {
  const Outcome r = run(nullptr, 20.0);
  std::printf("[redundant] no fault, 20 s: events %d, max |f_out| without contact %.2e N, max |f_out - f| %.2e N\n",
              r.events, r.max_out_zero, r.max_err_before);
  EXPECT_EQ(r.events, 0);
  EXPECT_LT(r.max_out_zero, 1.5e-5);  // eq. 13 line 1 removes the primary's drift
  EXPECT_LT(r.max_err_before, 8e-5);  // in contact the primary carries its drift: ≈5e-5 N after 20 s
}

TEST(RedundantForce, BiasJumpSwitchesToSecondaryWithinTwoSamples) {
  const FaultSpec f{FaultKind::BiasJump, 0.75, std::numeric_limits<double>::infinity(), 5e-4};
  const Outcome r = run(&f, 1.5);
  ASSERT_TRUE(r.detected.has_value());
  const auto lag = static_cast<long>(*r.detected) - static_cast<long>(r.fault_sample);
  std::printf("[redundant] bias jump 5e-4 N at sample %llu: detected at sample %llu (lag %ld), "
              "max |f_out - f| in the 100 ms after: %.2e N (before the fault %.2e N)\n",
              static_cast<unsigned long long>(r.fault_sample), static_cast<unsigned long long>(*r.detected), lag,
              r.max_err_after, r.max_err_before);
  EXPECT_GE(lag, 0);
  EXPECT_LE(lag, 2);
  EXPECT_TRUE(r.on_secondary_at_end);
  // Spike bound: the faulty sample never reaches the output (detected on the same sample), so the
  // transient is the primary–secondary disagreement at the switch through the 30 Hz smoothing:
  // ≤ capacitive noise (≈1.1e-5 N rms after its filter, 3σ) + quantisation ≈ 4e-5 N, ≪ the 5e-4 N fault.
  EXPECT_LT(r.max_err_after, 4e-5);
}

double ramp_force(double t) { return t < 0.4 ? 0.0 : 1e-3 * (t - 0.4); }  // 1e-3 N/s

TEST(RedundantForce, StuckPrimaryIsCaughtOnceTheForceMoves) {
  const FaultSpec f{FaultKind::Stuck, 0.6, std::numeric_limits<double>::infinity(), 0};
  const Outcome r = run(&f, 1.2, RedundantForceParams{}, ramp_force);
  ASSERT_TRUE(r.detected.has_value());
  const auto lag = static_cast<long>(*r.detected) - static_cast<long>(r.fault_sample);
  // A stuck channel is visible only once the true force has moved by error_abs_N: 1e-4 N at
  // 1e-3 N/s = 150 samples (± noise, drift and the capacitive filter's 8 ms lag).
  std::printf("[redundant] stuck primary on a 1e-3 N/s ramp: detected after %ld samples (expected ≈150)\n", lag);
  EXPECT_GT(lag, 100);
  EXPECT_LT(lag, 190);
  EXPECT_TRUE(r.on_secondary_at_end);
}

TEST(RedundantForce, NoiseBurstTripsTheRateRule) {
  const FaultSpec f{FaultKind::NoiseBurst, 0.8, 0.1, 3e-4};
  RedundantForceParams rp;
  rp.recover_samples = 200;
  const Outcome r = run(&f, 1.5, rp);
  ASSERT_TRUE(r.detected.has_value());
  const auto lag = static_cast<long>(*r.detected) - static_cast<long>(r.fault_sample);
  std::printf("[redundant] noise burst (3e-4 N rms) at 0.8 s: detected after %ld samples; back on primary at end: %s\n",
              lag, r.on_secondary_at_end ? "no" : "yes");
  EXPECT_LE(lag, 2);
  EXPECT_FALSE(r.on_secondary_at_end);  // burst over at 0.9 s, 200 clean samples later back on primary
}

TEST(RedundantForce, EquationThirteenSelection) {
  RedundantForceParams rp;
  rp.smoothing_hz = 0;       // see the selection itself
  rp.drift_tracking_hz = 0;  // and the primary uncorrected
  RedundantForce rf(rp);
  // |fp| > |fs| and |fs| < l0 -> 0
  EXPECT_EQ(rf.step(Vec3(2e-5, 0, 0), Vec3(1e-5, 0, 0), 1e-3)(0), 0.0);
  // contact seen by both (the secondary above the fast band, 6.2e-5 N at 1 kHz) -> fp
  EXPECT_NEAR(rf.fast_band_N(1e-3), 5.5 * 4.5e-5 * std::sqrt(0.1181 / (2 - 0.1181)), 1e-7);
  EXPECT_EQ(rf.step(Vec3(9e-5, 0, 0), Vec3(8e-5, 0, 0), 1e-3)(0), 9e-5);
  EXPECT_TRUE(rf.in_contact(0));
  EXPECT_FALSE(rf.in_contact(1));
  EXPECT_FALSE(rf.fault_detected_this_step());
  // a jump the secondary does not share -> error, fs, event at this sample
  EXPECT_EQ(rf.step(Vec3(9e-4, 0, 0), Vec3(8e-5, 0, 0), 1e-3)(0), 8e-5);
  EXPECT_TRUE(rf.fault_detected_this_step());
  EXPECT_EQ(rf.fault_detected_sample().value(), 2u);
  EXPECT_EQ(rf.fault_cause(), FaultCause::RateMismatch);
  rf.step(Vec3(9e-4, 0, 0), Vec3(8e-5, 0, 0), 1e-3);
  EXPECT_FALSE(rf.fault_detected_this_step());  // an event is an edge, not a level
  EXPECT_TRUE(rf.error());
}

TEST(RedundantForce, ZeroBandIsDerivedFromTheSecondaryNoise) {
  RedundantForceParams rp;
  RedundantForce rf(rp);
  // 2 Hz detector at 1 kHz: α = 1 − e^{−2π·2·1e-3} = 0.01249, σ = 4.5e-5·√(α/(2 − α)) = 3.57e-6 N.
  const double a = 1 - std::exp(-2 * 3.14159265358979 * 2 * 1e-3);
  EXPECT_NEAR(rf.zero_band_N(1e-3), 5 * 4.5e-5 * std::sqrt(a / (2 - a)), 1e-12);
  EXPECT_LT(rf.zero_band_N(1e-3), 2e-5);  // below a 20 µm press's static force (K_s λ Δ = 2e-5 N)
  // Check σ against the capacitive model itself: the detector's std with no force, 20 s.
  ForceSensor fs(ForceSensorParams::capacitive());
  double lp = 0, s2 = 0;
  int n = 0;
  for (int k = 1; k <= 20000; ++k) {
    lp += a * (fs.sample(Vec3::Zero(), k * 1e-3, 1e-3)(0) - lp);
    if (k > 1000) {
      s2 += lp * lp;
      ++n;
    }
  }
  const double sigma = std::sqrt(s2 / n);
  std::printf("[redundant] derived zero band %.3e N (5 sigma); detector std measured on the capacitive model %.3e N "
              "(derived %.3e N)\n", rf.zero_band_N(1e-3), sigma, rf.zero_band_N(1e-3) / 5);
  EXPECT_NEAR(sigma, rf.zero_band_N(1e-3) / 5, 0.25 * rf.zero_band_N(1e-3) / 5);
  rp.zero_band_N = 4e-5;  // the paper's fixed form
  EXPECT_EQ(RedundantForce(rp).zero_band_N(1e-3), 4e-5);
}

TEST(RedundantForce, StaticContactBelowTheOldBandIsPassedAndDriftCorrected) {
  // A 2e-5 N static contact (a 20 µm press) held 10 s: the fixed 4e-5 N band zeroed it.
  auto run_static = [&](RedundantForceParams rp) {
    ForceSensor a(ForceSensorParams::strain_gauge()), b(ForceSensorParams::capacitive());
    RedundantForce rf(rp);
    double sum = 0;
    int n = 0;
    for (int k = 1; k <= 12000; ++k) {
      const double t = k * 1e-3;
      const double f = t < 1.0 ? 0.0 : t < 2.0 ? 2e-5 * (t - 1.0) : 2e-5;
      const double out = rf.step(a.sample(Vec3(f, 0, 0), t, 1e-3), b.sample(Vec3(f, 0, 0), t, 1e-3), 1e-3)(0);
      if (t > 10.0) {
        sum += out;
        ++n;
      }
    }
    return sum / n;
  };
  const double now = run_static(RedundantForceParams{});
  RedundantForceParams old;
  old.zero_band_N = 4e-5;
  old.drift_tracking_hz = 0;
  const double paper = run_static(old);
  RedundantForceParams nodrift;
  nodrift.drift_tracking_hz = 0;
  const double uncorrected = run_static(nodrift);
  std::printf("[redundant] 2e-5 N static contact, mean output 10-12 s: %.3e N (fixed 4e-5 N band: %.3e N; derived "
              "band without drift tracking: %.3e N)\n", now, paper, uncorrected);
  EXPECT_NEAR(now, 2e-5, 2e-6);
  EXPECT_EQ(paper, 0.0);
}

TEST(RedundantForce, SecondaryNoiseStaysOffAxesWithoutContact) {
  const FaultSpec f{FaultKind::BiasJump, 0.75, std::numeric_limits<double>::infinity(), 5e-4};
  ForceSensor fp(ForceSensorParams::strain_gauge()), fs(ForceSensorParams::capacitive());
  fp.inject(f);
  RedundantForce rf(RedundantForceParams{});
  double s2 = 0;
  int n = 0;
  for (int k = 1; k <= 5000; ++k) {
    const double t = k * 1e-3;
    const Vec3 F(true_force(t), 0, 0);
    const Vec3 out = rf.step(fp.sample(F, t, 1e-3), fs.sample(F, t, 1e-3), 1e-3);
    if (t > 0.8) {
      s2 += out(1) * out(1) + out(2) * out(2);
      n += 2;
    }
  }
  const double rms = std::sqrt(s2 / n);
  std::printf("[redundant] on the secondary after a fault: rms force on the axes without contact %.2e N (x 1e4 = %.4f N)\n",
              rms, rms * 1e4);
  EXPECT_TRUE(rf.error());
  EXPECT_LT(rms * 1e4, 0.02);  // what the operator would feel through K_e a_f = 1e4
}

TEST(RedundantForce, NanPrimaryIsAFault) {
  RedundantForce rf(RedundantForceParams{});
  rf.step(Vec3::Zero(), Vec3::Zero(), 1e-3);
  const Vec3 out = rf.step(Vec3(std::nan(""), 0, 0), Vec3(1e-5, 0, 0), 1e-3);
  EXPECT_TRUE(out.allFinite());
  EXPECT_TRUE(rf.fault_detected_this_step());
}

TEST(RedundantForce, ValidationNamesTheKey) {
  RedundantForceParams rp;
  rp.error_abs_N = 0;
  try {
    RedundantForce rf(rp);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "error_abs_N");
  }
}

}  // namespace
}  // namespace teleop::control
