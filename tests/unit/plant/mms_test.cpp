// MMS plant (plant/mms.hpp): eq. 7 dynamics at 6 Hz / ζ 0.01, drive chain, travel clamp, sensors,
// the hysteresis loop in (voltage, displacement), and parameter validation.
#include "teleop/plant/mms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "teleop/core/error.hpp"

namespace teleop::plant {
namespace {

constexpr double kPi = std::numbers::pi;

core::Command volts(double v) {
  core::Command c;
  c.effort.setConstant(v);
  return c;
}

MmsParams linear_params() {
  MmsParams p;
  p.hysteresis.enabled = false;
  p.position_sensor.bits = 24;
  return p;
}

TEST(Mms, RestsAtZeroAtMidCommand) {
  MmsPlant m(MmsParams{});
  for (int k = 0; k < 100; ++k) m.step(volts(5.0), core::Vec3::Zero(), 1e-3);
  EXPECT_NEAR(m.true_position()(0), 0.0, 3.2e-9);  // ≤ 2 × half a D/A LSB of stroke (5 V is not a code; ζ = 0.01 overshoot)
  EXPECT_NEAR(m.measure().effort(0), 5.0, 10.0 / 65535);
}

TEST(Mms, NaturalFrequencyAndDampingFromStepResponse) {
  MmsPlant m(linear_params());
  const double dt = 1e-4;
  std::vector<double> peaks, tpk;
  double prev2 = 0, prev1 = 0;
  const double x_final = 15.0 * 100e-6 / 75.0;  // +1 V of D/A = +15 V of amplifier
  for (int k = 1; k <= 30000; ++k) {
    m.step(volts(6.0), core::Vec3::Zero(), dt);
    const double e = m.true_position()(0) - x_final;
    if (k > 2 && prev1 > prev2 && prev1 > e && prev1 > 0) {
      peaks.push_back(prev1);
      tpk.push_back((k - 1) * dt);
    }
    prev2 = prev1;
    prev1 = e;
  }
  ASSERT_GE(peaks.size(), 10u);
  const int n = 10;
  const double period = (tpk[n] - tpk[0]) / n;
  const double logdec = std::log(peaks[0] / peaks[n]) / n;
  const double zeta = logdec / std::sqrt(4 * kPi * kPi + logdec * logdec);
  const double fd = 1.0 / period;
  std::printf("[mms] damped frequency %.4f Hz, zeta %.5f, static gain %.3f um/V(D/A)\n", fd, zeta,
              x_final * 1e6);
  EXPECT_NEAR(fd, 6.0 * std::sqrt(1 - 0.01 * 0.01), 0.01);
  EXPECT_NEAR(zeta, 0.01, 0.0005);
}

TEST(Mms, StaticGainAndTravelClamp) {
  MmsPlant m(linear_params());
  // Heavily damped settle is slow (ζ = 0.01): just check the clamp holds over a long full-scale push.
  double xmax = 0;
  for (int k = 0; k < 3000; ++k) {
    m.step(volts(10.0), core::Vec3::Zero(), 1e-3);
    xmax = std::max(xmax, m.true_position()(0));
  }
  EXPECT_LE(xmax, 100e-6 + 1e-15);
  EXPECT_NEAR(xmax, 100e-6, 1e-12);  // full scale reaches the stop (and overshoot is stopped there)
  EXPECT_NEAR(m.amplifier_V()(0), 150.0, 1e-9);
}

TEST(Mms, DacClampsAndQuantises) {
  MmsParams p;
  EXPECT_DOUBLE_EQ(applied_dac_V(p, 12.0), 10.0);
  EXPECT_DOUBLE_EQ(applied_dac_V(p, -3.0), 0.0);
  const double lsb = 10.0 / 65535.0;
  const double q = applied_dac_V(p, 5.0 + 0.3 * lsb);
  EXPECT_NEAR(std::fmod(q / lsb, 1.0), 0.0, 1e-6);
  EXPECT_LE(std::abs(q - (5.0 + 0.3 * lsb)), 0.5 * lsb + 1e-12);
  // Force map inverse
  EXPECT_NEAR(actuator_force_N(p, dac_command_V(p, 1e-3)), 1e-3, 1e-12);
  EXPECT_DOUBLE_EQ(dac_command_V(p, 1e3), 10.0);
}

TEST(Mms, PositionSensorIs12Bit) {
  MmsPlant m(MmsParams{});
  const double lsb = 250e-6 / 4095.0;
  for (int k = 0; k < 200; ++k) m.step(volts(5.37), core::Vec3::Zero(), 1e-3);
  const double y = m.measure().position(0);
  EXPECT_LE(std::abs(y - m.true_position()(0)), 0.5 * lsb + 1e-15);
  EXPECT_NEAR(std::fmod((y + 125e-6) / lsb + 1e-9, 1.0), 0.0, 1e-6);
  EXPECT_EQ(m.measure().velocity, core::Vec3::Zero());  // no velocity sensor
}

TEST(Mms, ContactForceReachesBothSensors) {
  MmsPlant m(MmsParams{});
  core::Vec3 ext(-1e-4, 0, 0);  // the object pushes back: Fe = +1e-4 N on x
  for (int k = 0; k < 500; ++k) m.step(volts(5.0), ext, 1e-3);
  EXPECT_NEAR(m.contact_force_N()(0), 1e-4, 1e-15);
  EXPECT_NEAR(m.measure().force(0), 1e-4, 3e-5);      // strain gauge: LSB 1.2e-5, drift, noise
  EXPECT_NEAR(m.measure().force_aux(0), 1e-4, 3e-5);  // capacitive, filtered
}

TEST(Mms, HysteresisLoopIsSteadyUnderVoltageSine) {
  MmsPlant m(MmsParams{});
  const double dt = 1e-3;
  // width of x at the mid voltage crossing, cycles 3 and 20
  double up = 0, down = 0, pv = 0, px = 0, w3 = 0, w10 = 0, w20 = 0;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * dt;
    const double v = 3.0 * std::sin(2 * kPi * 1.0 * t);
    m.step(volts(5.0 + v), core::Vec3::Zero(), dt);
    const double x = m.true_position()(0);
    if (pv < 0 && v >= 0) up = px + (x - px) * (-pv) / (v - pv);
    if (pv > 0 && v <= 0) down = px + (x - px) * pv / (pv - v);
    if (k == 3000) w3 = std::abs(up - down);
    if (k == 10000) w10 = std::abs(up - down);
    if (k == 20000) w20 = std::abs(up - down);
    pv = v;
    px = x;
  }
  std::printf("[mms] open-loop loop width at mid voltage: cycle 3 %.2f um, cycle 10 %.2f, cycle 20 %.2f um\n",
              w3 * 1e6, w10 * 1e6, w20 * 1e6);
  // Cycle 3 still carries the decaying 6 Hz ringing (τ = 1/ζω = 2.7 s); from cycle 10 the loop is steady.
  EXPECT_GT(w20, 10e-6);
  EXPECT_NEAR(w20, w10, 0.02 * w10);
}

// Open-loop 1 Hz voltage sine of input-equivalent amplitude X (µm of stroke·ΔV_amp) around the mid
// command; signed loop width of the stage displacement at the mid-voltage crossing in cycle 20
// (+ = the displacement lags the voltage, the counter-clockwise loop of fig. 5).
double stage_lag_width(const MmsParams& p, double X_m) {
  MmsPlant m(p);
  const double dt = 1e-3;
  const double amp_V = X_m / p.stroke_m_per_V / p.amplifier.gain;  // D/A volts
  double up = 0, down = 0, pv = 0, px = 0;
  for (int k = 1; k <= 20250; ++k) {  // the window (last 1.25 cycles) holds one crossing each way
    const double v = amp_V * std::sin(2 * kPi * k * dt);
    m.step(volts(5.0 + v), core::Vec3::Zero(), dt);
    const double x = m.true_position()(0);
    if (k > 19000) {
      if (pv < 0 && v >= 0) up = px + (x - px) * (-pv) / (v - pv);
      if (pv > 0 && v <= 0) down = px + (x - px) * pv / (pv - v);
    }
    pv = v;
    px = x;
  }
  return down - up;
}

TEST(Mms, OpenLoopLoopKeepsDirectionAndGrowsWithStrokeToSaturation) {
  MmsParams p;
  double prev = 0.0, w40 = 0.0, w60 = 0.0, w80 = 0.0;
  std::printf("[mms] open-loop 1 Hz loop width at mid voltage, cycle 20 (+ = x lags v):");
  for (double X : {10e-6, 20e-6, 40e-6, 60e-6, 80e-6, 100e-6}) {
    const double w = stage_lag_width(p, X);
    std::printf(" ±%.0f um: %.2f um;", X * 1e6, w * 1e6);
    EXPECT_GT(w, prev) << "stroke " << X;
    if (X == 40e-6) w40 = w;
    if (X == 60e-6) w60 = w;
    if (X == 80e-6) w80 = w;
    prev = w;
  }
  std::printf("\n");
  const double sat = 2 * p.hysteresis.output_scale_m;
  EXPECT_LT(prev - w80, 0.5 * (w60 - w40));  // saturating towards the ±100 µm travel
  EXPECT_GT(prev, 0.75 * sat);
  EXPECT_LT(prev, sat);  // never beyond the saturated loop (the old form swung 3.8× its stated height)
}

TEST(Mms, OutputDrivenSecondOrderHysteresisSelfExcitesTheStage) {
  // Documents why hysteresis_drive defaults to input: the second-order form of eq. 8 (a resonator in
  // path) driven by ẋ_s, fed back through the ζ = 0.01 stage, sustains a 6 Hz oscillation under a
  // constant command after one kick.
  double amp[2] = {0, 0};
  for (int mode = 0; mode < 2; ++mode) {
    MmsParams p;
    p.hysteresis = DahlParams::second_order_path();
    p.hysteresis_drive = mode == 0 ? HysteresisDrive::Input : HysteresisDrive::Output;
    MmsPlant m(p);
    for (int k = 0; k < 50; ++k) m.step(volts(7.0), core::Vec3::Zero(), 1e-3);  // kick
    for (int k = 0; k < 20000; ++k) {
      m.step(volts(5.0), core::Vec3::Zero(), 1e-3);
      if (k >= 19000) amp[mode] = std::max(amp[mode], std::abs(m.true_velocity()(0)));
    }
  }
  std::printf("[mms] peak velocity 19-20 s after a kick, constant command: input drive %.3e m/s, output drive %.3e m/s\n",
              amp[0], amp[1]);
  EXPECT_LT(amp[0], 2e-5);   // rings down with ζ = 0.01 (τ = 2.7 s)
  EXPECT_GT(amp[1], 2e-4);   // limit cycle
}

TEST(Mms, OutputDrivenFirstOrderHysteresisRingsDown) {
  // The first-order form has no path resonance: driven by ẋ_s it only adds friction-like loss.
  MmsParams p;
  p.hysteresis_drive = HysteresisDrive::Output;
  MmsPlant m(p);
  for (int k = 0; k < 50; ++k) m.step(volts(7.0), core::Vec3::Zero(), 1e-3);
  double amp = 0;
  for (int k = 0; k < 20000; ++k) {
    m.step(volts(5.0), core::Vec3::Zero(), 1e-3);
    if (k >= 19000) amp = std::max(amp, std::abs(m.true_velocity()(0)));
  }
  std::printf("[mms] first-order form, output drive: peak velocity 19-20 s after a kick %.3e m/s\n", amp);
  EXPECT_LT(amp, 2e-5);
}

TEST(Mms, ParamErrorsNameTheKey) {
  auto key_of = [](const MmsParams& p) -> std::string {
    try {
      MmsPlant m(p);
    } catch (const core::ParamError& e) {
      return e.key();
    }
    return "";
  };
  MmsParams p;
  p.damping_ratio = 0.0;
  EXPECT_EQ(key_of(p), "damping_ratio");
  p.damping_ratio = -0.01;
  EXPECT_EQ(key_of(p), "damping_ratio");
  p = MmsParams{};
  p.natural_frequency_hz = -6;
  EXPECT_EQ(key_of(p), "natural_frequency_hz");
  p = MmsParams{};
  p.dac.min_V = 10;
  p.dac.max_V = 0;
  EXPECT_EQ(key_of(p), "dac.max_V");
  p = MmsParams{};
  p.amplifier.min_V = 150;
  p.amplifier.max_V = 0;
  EXPECT_EQ(key_of(p), "amplifier.max_V");
  p = MmsParams{};
  p.mass_kg = 0;
  EXPECT_EQ(key_of(p), "mass_kg");
  p = MmsParams{};
  p.primary.adc.max_V = -1;
  EXPECT_EQ(key_of(p), "primary.adc.max_V");
}

}  // namespace
}  // namespace teleop::plant
