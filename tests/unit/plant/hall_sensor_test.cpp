#include "teleop/plant/hall_sensor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "param_key.hpp"

using namespace teleop::plant;

TEST(HallSensor, InverseUndoesEq7OverTheWorkspace) {
  const HallCoefficients c{};
  double worst = 0.0;
  for (double y = -40; y <= 40; y += 2.5) {
    for (double z = -30; z <= 30; z += 2.5) {
      const HallEstimate e = hall_invert(c, hall_field_mT(c, y, z));
      ASSERT_TRUE(e.valid) << y << " " << z;
      worst = std::max({worst, std::abs(e.y_um - y), std::abs(e.z_um - z)});
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(HallSensor, InverseIsInvalidOutsideTheWorkspaceAndForNaN) {
  const HallCoefficients c{};
  EXPECT_FALSE(hall_invert(c, hall_field_mT(c, 80.0, 0.0)).valid);
  EXPECT_FALSE(hall_invert(c, Eigen::Vector2d(std::nan(""), 0.0)).valid);
  const HallEstimate e = hall_invert(c, Eigen::Vector2d(1e9, -1e9));
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.y_um, 0.0);
}

TEST(HallSensor, PureLinearSensorInvertsToo) {
  HallCoefficients c{};
  c.C = 0.0;
  c.G = 0.0;  // a2 = 0: the linear branch
  const HallEstimate e = hall_invert(c, hall_field_mT(c, 12.0, -7.0));
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.y_um, 12.0, 1e-12);
  EXPECT_NEAR(e.z_um, -7.0, 1e-12);
}

TEST(HallSensor, CalibrationRecoversCoefficientsFromNoiselessData) {
  HallSensorParams sp;
  sp.noise_mT = 0.0;
  HallSensor s(sp);
  CalibrationPattern pat;
  pat.laser_noise_um = 0.0;
  const CalibrationResult r = fit_hall(collect_calibration(s, pat));
  const auto want = sp.coefficients.as_vector();
  const auto got = r.coefficients.as_vector();
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(got(i), want(i), 1e-6 * std::abs(want(i))) << "coefficient " << i;
  }
  EXPECT_EQ(r.points, 63);
  EXPECT_LT(r.position_rms_um, 1e-6);
}

TEST(HallSensor, CalibrationWithConfiguredNoiseReportsEstimationError) {
  HallSensorParams sp;  // default noise 0.02 mT per sample
  HallSensor s(sp);
  CalibrationPattern pat;  // 20 samples per point, laser 10 nm
  const CalibrationResult r = fit_hall(collect_calibration(s, pat));
  // Estimation error of single (un-averaged) noisy readings at random points of the workspace.
  SensorRng rng(99);
  double se = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double y = (2 * rng.uniform() - 1) * 35.0, z = (2 * rng.uniform() - 1) * 25.0;
    const HallEstimate e = hall_invert(r.coefficients, s.read(y, z));
    ASSERT_TRUE(e.valid);
    se += (e.y_um - y) * (e.y_um - y) + (e.z_um - z) * (e.z_um - z);
  }
  const double rms = std::sqrt(se / n);
  std::printf("[hall] calibration: %d points, field rms %.4f mT, position rms %.4f um (max %.4f um); "
              "single-sample estimation rms %.4f um (noise %.3f mT)\n",
              r.points, r.field_rms_mT, r.position_rms_um, r.position_max_um, rms, sp.noise_mT);
  // Noise 0.02 mT over a gain of ~0.1 mT/µm per axis: ~0.2 µm per axis per sample, 0.3 µm total.
  EXPECT_LT(rms, 0.5);
  EXPECT_GT(rms, 0.1);  // the noise is really there
  EXPECT_LT(r.position_rms_um, 0.1);  // averaged over 20 samples
}

TEST(HallSensor, TooFewOrDegeneratePointsAreAClearError) {
  HallSensor s(HallSensorParams{});
  std::vector<CalibrationSample> three(3);
  EXPECT_EQ(key_of([&] { fit_hall(three); }), "calibration.points");
  std::vector<CalibrationSample> line;
  for (int i = 0; i < 10; ++i) {  // all on δz = 0: C, F, G cannot be seen
    CalibrationSample c;
    c.delta_um = {i * 3.0, 0.0};
    c.field_mT = s.read(i * 3.0, 0.0);
    line.push_back(c);
  }
  EXPECT_EQ(key_of([&] { fit_hall(line); }), "calibration.points");
  CalibrationPattern p;
  p.points_z = 1;
  EXPECT_EQ(key_of([&] { calibration_points(p); }), "points_z");
  p = {};
  p.samples_per_point = 0;
  EXPECT_EQ(key_of([&] { calibration_points(p); }), "samples_per_point");
  HallSensorParams bad;
  bad.coefficients.A = 0.0;
  bad.coefficients.B = 0.0;
  EXPECT_EQ(key_of([&] { HallSensor x(bad); }), "coefficients.F");
}

TEST(HallSensor, PatternIsABoustrophedonOverTheWorkspace) {
  CalibrationPattern p;
  p.points_y = 3;
  p.points_z = 2;
  const auto pts = calibration_points(p);
  ASSERT_EQ(pts.size(), 6u);
  EXPECT_DOUBLE_EQ(pts[0](0), -35.0);
  EXPECT_DOUBLE_EQ(pts[2](0), 35.0);
  EXPECT_DOUBLE_EQ(pts[3](0), 35.0);  // second row runs back
  EXPECT_DOUBLE_EQ(pts[5](1), 25.0);
}
