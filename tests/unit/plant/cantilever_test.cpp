#include "teleop/plant/cantilever.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "param_key.hpp"

using namespace teleop::plant;
using teleop::core::Command;
using teleop::core::Vec3;

namespace {
std::complex<double> gy_direct(double w, bool printed) {
  const std::complex<double> s(0.0, w);
  return -0.4329 * (s - 6863.0) * (printed ? s - 30.0 : s + 30.0) * (s * s + 1.19 * s + 4.96e7) /
         ((s + 2913.0) * (s + 27.0) * (s * s + 457.0 * s + 1.5e7));
}
std::complex<double> gz_direct(double w, bool printed) {
  const std::complex<double> s(0.0, w);
  return (printed ? 1.78 : 2.5 * (1063.0 * 35.0 * 1.5e7) / (6838.0 * 39.0 * 2.17e7)) * (s + 6838.0) * (s + 39.0) * (s * s - 3304.0 * s + 2.17e7) /
         ((s + 1063.0) * (s + 35.0) * (s * s + 92.0 * s + 1.5e7));
}
CantileverParams quiet() {
  CantileverParams p;
  p.hall.noise_mT = 0.0;
  p.disturbance = {0.0, 0.0, 0.0, 1.0};
  return p;
}
}  // namespace

TEST(Cantilever, ModelsAreEq10InBothForms) {
  for (bool printed : {false, true}) {
    const auto form = printed ? CantileverForm::Printed : CantileverForm::Reconstructed;
    const StateSpace gy = cantilever_model(CantileverAxis::Y, form);
    const StateSpace gz = cantilever_model(CantileverAxis::Z, form);
    for (double w : {0.0, 10.0, 300.0, 3873.0, 2e4}) {
      EXPECT_LT(std::abs(frequency_response(gy, w)(0, 0) - gy_direct(w, printed)), 1e-9 * std::abs(gy_direct(w, printed)));
      EXPECT_LT(std::abs(frequency_response(gz, w)(0, 0) - gz_direct(w, printed)), 1e-9 * std::abs(gz_direct(w, printed)));
    }
  }
  // The DC gains the docs quote.
  EXPECT_NEAR(dc_gain(cantilever_model(CantileverAxis::Y, CantileverForm::Reconstructed))(0, 0), 3.747, 1e-3);
  EXPECT_NEAR(dc_gain(cantilever_model(CantileverAxis::Y, CantileverForm::Printed))(0, 0), -3.747, 1e-3);
  EXPECT_NEAR(dc_gain(cantilever_model(CantileverAxis::Z, CantileverForm::Reconstructed))(0, 0), 2.5, 1e-12);
  EXPECT_NEAR(dc_gain(cantilever_model(CantileverAxis::Z, CantileverForm::Printed))(0, 0), 18.46, 1e-2);
  EXPECT_NEAR(cantilever_fastest_mode_hz(CantileverForm::Reconstructed), std::sqrt(1.5e7) / (2 * M_PI), 1e-6);
}

TEST(Cantilever, ZohStepIsExactAgainstAFinerPeriod) {
  // Exact ZOH: 10 steps at 1e-4 s and 1 step... the same continuous response sampled on the same
  // instants whatever the period, so 20 kHz sampled every other step equals 10 kHz.
  CantileverParams p = quiet();
  CantileverPlant a(p);
  p.rate_hz = 20000.0;
  CantileverPlant b(p);
  Command u;
  u.effort = Vec3(5.0, -3.0, 0.0);
  for (int k = 0; k < 300; ++k) {
    a.step(u, Vec3::Zero(), 1e-4);
    b.step(u, Vec3::Zero(), 5e-5);
    b.step(u, Vec3::Zero(), 5e-5);
    ASSERT_NEAR(a.true_delta_um()(0), b.true_delta_um()(0), 1e-9);
    ASSERT_NEAR(a.true_delta_um()(1), b.true_delta_um()(1), 1e-9);
  }
  // After 2 s the step has settled on the DC gains.
  for (int k = 0; k < 20000; ++k) a.step(u, Vec3::Zero(), 1e-4);
  EXPECT_NEAR(a.true_delta_um()(0), 5.0 * 3.7466, 0.01);
  EXPECT_NEAR(a.true_delta_um()(1), -3.0 * 2.5, 0.01);
  // Noiseless Hall + exact estimator: the measurement is the truth, in metres.
  EXPECT_NEAR(a.measure().position(0), a.true_delta_um()(0) * 1e-6, 1e-15);
}

TEST(Cantilever, SaturatesAtTenVoltsAndRejectsNaN) {
  CantileverPlant a(quiet());
  Command u;
  u.effort = Vec3(50.0, std::nan(""), 0.0);
  a.step(u, Vec3::Zero(), 1e-4);
  EXPECT_DOUBLE_EQ(a.applied_V()(0), 10.0);
  EXPECT_DOUBLE_EQ(a.applied_V()(1), 0.0);
  EXPECT_DOUBLE_EQ(a.measure().effort(0), 10.0);
  EXPECT_TRUE(a.true_delta_um().allFinite());
}

TEST(Cantilever, DisturbanceCouplesAndCreeps) {
  CantileverParams p = quiet();
  p.disturbance = {0.05, 0.0, 0.03, 0.5};
  CantileverPlant a(p);
  Command u;
  u.effort = Vec3(0.0, 10.0, 0.0);  // z only
  for (int k = 0; k < 50000; ++k) a.step(u, Vec3::Zero(), 1e-4);  // 5 s = 10 τ
  const double lz = 10.0 * dc_gain(cantilever_model(CantileverAxis::Z, CantileverForm::Reconstructed))(0, 0);
  EXPECT_NEAR(a.true_delta_um()(0), 0.05 * lz, 1e-3);           // coupling into y
  EXPECT_NEAR(a.true_delta_um()(1), lz * 1.03, 1e-3);            // creep settled at 3 %
}

TEST(Cantilever, RateTooLowForTheModesNamesTheKey) {
  CantileverParams p;
  p.rate_hz = 1000.0;  // a 1 kHz loop under the 616 Hz mode
  EXPECT_EQ(key_of([&] { CantileverPlant a(p); }), "rate_hz");
  p.rate_hz = 10000.0;
  EXPECT_EQ(key_of([&] { CantileverPlant a(p); }), "<no throw>");
  p.u_max_V = -1.0;
  EXPECT_EQ(key_of([&] { CantileverPlant a(p); }), "u_max_V");
  p = {};
  p.disturbance.creep_time_constant_s = 0.0;
  EXPECT_EQ(key_of([&] { CantileverPlant a(p); }), "disturbance.creep_time_constant_s");
  p = {};
  p.estimator.A = std::nan("");
  EXPECT_EQ(key_of([&] { CantileverPlant a(p); }), "estimator.A");
}

TEST(Cantilever, HallEstimateHoldsWhenOutsideTheWorkspace) {
  CantileverParams p = quiet();
  p.workspace = {5.0, 5.0};
  CantileverPlant a(p);
  Command u;
  u.effort = Vec3(1.0, 0.0, 0.0);
  for (int k = 0; k < 2000; ++k) a.step(u, Vec3::Zero(), 1e-4);  // 3.7 µm: inside
  ASSERT_TRUE(a.estimate_valid());
  u.effort = Vec3(10.0, 0.0, 0.0);
  for (int k = 0; k < 5000; ++k) a.step(u, Vec3::Zero(), 1e-4);  // 37 µm: outside
  EXPECT_FALSE(a.estimate_valid());
  EXPECT_LE(std::abs(a.estimate_um()(0)), 5.0);
  EXPECT_TRUE(a.measure().position.allFinite());
}
