// Force sensors (plant/force_sensors.hpp): portable PRNG, A/D, drift, noise and filtering, faults.
#include "teleop/plant/force_sensors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "teleop/core/error.hpp"

namespace teleop::plant {
namespace {

using core::Vec3;

TEST(SensorRng, MatchesReferenceXoshiro256StarStar) {
  // Reference values computed independently (Python) for SplitMix64-seeded xoshiro256**, seed 1.
  SensorRng r(1);
  EXPECT_EQ(r.next(), 0xb3f2af6d0fc710c5ull);
  EXPECT_EQ(r.next(), 0x853b559647364ceaull);
  EXPECT_EQ(r.next(), 0x92f89756082a4514ull);
}

TEST(SensorRng, NormalHasUnitMoments) {
  SensorRng r(7);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
}

TEST(Converter, ClampsAndQuantises) {
  ConverterParams a{12, -0.5, 0.5};
  const double lsb = 1.0 / 4095;
  EXPECT_DOUBLE_EQ(quantize(a, 3.0), 0.5);
  EXPECT_DOUBLE_EQ(quantize(a, -3.0), -0.5);
  EXPECT_LE(std::abs(quantize(a, 0.1234) - 0.1234), 0.5 * lsb + 1e-15);
  ConverterParams bad{12, 1.0, -1.0};
  try {
    validate(bad, "adc.");
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "adc.max_V");
  }
}

TEST(ForceSensor, StrainGaugeReadsForceAndDrifts) {
  ForceSensor s(ForceSensorParams::strain_gauge());
  const double dt = 1e-3;
  double mean_early = 0, mean_late = 0;
  for (int k = 0; k < 20000; ++k) {
    const double f = s.sample(Vec3(1e-4, 0, 0), k * dt, dt)(0);
    if (k < 1000) mean_early += f / 1000;
    if (k >= 19000) mean_late += f / 1000;
  }
  std::printf("[force] strain gauge: mean reading of 1e-4 N at 0-1 s %.3e N, at 19-20 s %.3e N\n", mean_early,
              mean_late);
  EXPECT_NEAR(mean_early, 1e-4, 1e-5);
  // drift 2.5e-6 N/s for 19 s ≈ 4.75e-5 N, plus a walk of σ ≈ 1.1e-5 N
  EXPECT_GT(mean_late - mean_early, 1.5e-5);
  EXPECT_LT(mean_late - mean_early, 1.0e-4);
}

TEST(ForceSensor, CapacitiveLowPassReducesNoise) {
  ForceSensorParams raw = ForceSensorParams::capacitive();
  raw.lowpass_hz = 0;
  ForceSensor a(raw), b(ForceSensorParams::capacitive());
  double sa = 0, sb = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double fa = a.sample(Vec3::Zero(), k * 1e-3, 1e-3)(0);
    const double fb = b.sample(Vec3::Zero(), k * 1e-3, 1e-3)(0);
    if (k > 100) {
      sa += fa * fa;
      sb += fb * fb;
    }
  }
  const double ra = std::sqrt(sa / n), rb = std::sqrt(sb / n);
  std::printf("[force] capacitive noise rms: raw %.2e N, after 20 Hz low-pass %.2e N\n", ra, rb);
  EXPECT_NEAR(ra, 4.5e-5, 0.5e-5);
  EXPECT_LT(rb, 0.35 * ra);
}

TEST(ForceSensor, SeededRunsAreIdentical) {
  ForceSensor a(ForceSensorParams::capacitive()), b(ForceSensorParams::capacitive());
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(a.sample(Vec3(1e-4, 2e-4, 0), k * 1e-3, 1e-3), b.sample(Vec3(1e-4, 2e-4, 0), k * 1e-3, 1e-3));
  }
}

TEST(ForceSensor, FaultsAtTheirTime) {
  ForceSensorParams p = ForceSensorParams::strain_gauge();
  p.noise_V = 0;
  p.drift_V_per_s = 0;
  p.drift_walk_V_per_sqrt_s = 0;
  ForceSensor s(p);
  s.inject(FaultSpec{FaultKind::BiasJump, 0.5, 0.2, 1e-3});
  s.inject(FaultSpec{FaultKind::Stuck, 1.0, 0.1, 0});
  s.inject(FaultSpec{FaultKind::NoiseBurst, 1.5, 0.1, 1e-3});
  const double dt = 1e-3;
  double stuck_val = 0, burst_ss = 0;
  for (int k = 1; k <= 2000; ++k) {
    const double t = k * dt;
    const double f_true = 1e-4 * t;  // a ramp so that "stuck" is visible
    const double f = s.sample(Vec3(f_true, 0, 0), t, dt)(0);
    if (t < 0.499) {
      EXPECT_NEAR(f, f_true, 1e-5);
    }
    if (t > 0.5005 && t < 0.699) {
      EXPECT_NEAR(f, f_true + 1e-3, 1e-5);
    }
    if (t > 0.7005 && t < 0.999) {
      EXPECT_NEAR(f, f_true, 1e-5);
    }
    if (k == 1000) stuck_val = f;
    if (t > 1.0005 && t < 1.099) {
      EXPECT_EQ(f, stuck_val);
    }
    if (t > 1.1005 && t < 1.499) {
      EXPECT_NEAR(f, f_true, 1e-5);
    }
    if (t > 1.5005 && t < 1.599) burst_ss += (f - f_true) * (f - f_true);
  }
  EXPECT_NEAR(std::sqrt(burst_ss / 99), 1e-3, 3e-4);
  EXPECT_TRUE(s.fault_active(0.55));
  EXPECT_FALSE(s.fault_active(0.75));
}

TEST(ForceSensor, ValidationNamesTheKey) {
  ForceSensorParams p;
  p.sensitivity_N_per_V = -1;
  try {
    ForceSensor s(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "sensitivity_N_per_V");
  }
  ForceSensor s(ForceSensorParams{});
  EXPECT_THROW(s.inject(FaultSpec{FaultKind::BiasJump, 1.0, 0.0, 1.0}), core::ParamError);
}

}  // namespace
}  // namespace teleop::plant
