#include "teleop/plant/lti.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include "param_key.hpp"

#include <cmath>
#include <functional>
#include <string>

using teleop::core::ParamError;
using namespace teleop::plant;


TEST(Lti, FirstOrderStepMatchesAnalytic) {
  const double K = 3.0, tau = 0.2, dt = 1e-3;
  LtiSystem g(tf_to_ss({K}, {tau, 1.0}), dt);
  for (int k = 1; k <= 1000; ++k) {
    const double y = g.step(1.0);
    EXPECT_NEAR(y, K * (1.0 - std::exp(-k * dt / tau)), 1e-12) << "k=" << k;
  }
  EXPECT_NEAR(dc_gain(tf_to_ss({K}, {tau, 1.0}))(0, 0), K, 1e-12);
}

TEST(Lti, UnderdampedSecondOrderStepMatchesAnalytic) {
  const double wn = 20.0, z = 0.3, dt = 2e-3;
  LtiSystem g(tf_to_ss({wn * wn}, {1.0, 2 * z * wn, wn * wn}), dt);
  const double wd = wn * std::sqrt(1 - z * z), phi = std::acos(z);
  for (int k = 1; k <= 1000; ++k) {
    const double t = k * dt;
    const double y = g.step(1.0);
    const double ya = 1.0 - std::exp(-z * wn * t) / std::sqrt(1 - z * z) * std::sin(wd * t + phi);
    EXPECT_NEAR(y, ya, 1e-10) << "t=" << t;
  }
}

TEST(Lti, BiproperHasFeedThroughAndDcGain) {
  const StateSpace s = tf_to_ss({1.0, 2.0}, {1.0, 1.0});  // (s+2)/(s+1) = 1 + 1/(s+1)
  EXPECT_DOUBLE_EQ(s.D(0, 0), 1.0);
  EXPECT_NEAR(dc_gain(s)(0, 0), 2.0, 1e-12);
  LtiSystem g(s, 0.01);
  EXPECT_NEAR(g.step(1.0), 1.0 + (1 - std::exp(-0.01)), 1e-12);
}

TEST(Lti, Eq9DcGain) {
  const StateSpace s = tf_to_ss({1458.0}, {1.0, 34.08, 480.2});
  EXPECT_NEAR(dc_gain(s)(0, 0), 1458.0 / 480.2, 1e-12);
}

TEST(Lti, ZohOfIntegratorIsExact) {
  StateSpace s{Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
               Eigen::MatrixXd::Zero(1, 1)};
  const auto d = discretize_zoh(s, 0.25);
  EXPECT_NEAR(d.Ad(0, 0), 1.0, 1e-14);
  EXPECT_NEAR(d.Bd(0, 0), 0.25, 1e-14);
  EXPECT_EQ(key_of([&] { dc_gain(s); }), "A");
}

TEST(Lti, MimoShapes) {
  StateSpace s{Eigen::MatrixXd::Identity(2, 2) * -1.0, Eigen::MatrixXd::Identity(2, 2),
               Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Zero(2, 2)};
  LtiSystem g(s, 0.1);
  Eigen::VectorXd u(2);
  u << 1.0, -2.0;
  const auto& y = g.step(u);
  EXPECT_NEAR(y(0), 1 - std::exp(-0.1), 1e-12);
  EXPECT_NEAR(y(1), -2 * (1 - std::exp(-0.1)), 1e-12);
}

TEST(DeadTime, RoundsToWholeStepsAndDelays) {
  DeadTime d(0.0234, 0.01);  // rounds to 2 steps = 0.02 s
  EXPECT_EQ(d.steps(), 2u);
  EXPECT_DOUBLE_EQ(d.effective_delay_s(), 0.02);
  EXPECT_DOUBLE_EQ(d.push(1.0), 0.0);
  EXPECT_DOUBLE_EQ(d.push(2.0), 0.0);
  EXPECT_DOUBLE_EQ(d.push(3.0), 1.0);
  EXPECT_DOUBLE_EQ(d.push(4.0), 2.0);
  DeadTime z(0.004, 0.01);  // rounds to 0: pass-through
  EXPECT_DOUBLE_EQ(z.push(5.0), 5.0);
}

TEST(DeadTime, MultiChannel) {
  DeadTime d(0.01, 0.01, 2, 7.0);
  Eigen::Vector2d u(1.0, 2.0);
  auto y = d.push(u);
  EXPECT_DOUBLE_EQ(y(0), 7.0);
  y = d.push(Eigen::Vector2d(3.0, 4.0));
  EXPECT_DOUBLE_EQ(y(0), 1.0);
  EXPECT_DOUBLE_EQ(y(1), 2.0);
}

TEST(Lti, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] { tf_to_ss({1.0}, {0.0, 1.0}); }), "den");
  EXPECT_EQ(key_of([] { tf_to_ss({1.0, 2.0, 3.0}, {1.0, 1.0}); }), "num");
  EXPECT_EQ(key_of([] { tf_to_ss({NAN}, {1.0, 1.0}); }), "num");
  EXPECT_EQ(key_of([] { LtiSystem(tf_to_ss({1.0}, {1.0, 1.0}), 0.0); }), "dt_s");
  EXPECT_EQ(key_of([] { DeadTime(-1.0, 0.01); }), "delay_s");
  StateSpace bad{Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Zero(3, 1), Eigen::MatrixXd::Zero(1, 2),
                 Eigen::MatrixXd::Zero(1, 1)};
  EXPECT_EQ(key_of([&] { validate(bad); }), "B");
}

TEST(Lti, SectionsAndSeriesMatchTheTransferFunction) {
  // (s + 30)/(s + 27) · (s² + 1.19 s + 4.96e7)/(s² + 457 s + 1.5e7) evaluated directly.
  const StateSpace g = series(first_order_section(30.0, 27.0), second_order_section(1.19, 4.96e7, 457.0, 1.5e7));
  EXPECT_EQ(g.states(), 3);
  for (double w : {0.0, 1.0, 100.0, 3873.0, 7000.0, 1e5}) {
    const std::complex<double> s(0.0, w);
    const std::complex<double> want = (s + 30.0) / (s + 27.0) * (s * s + 1.19 * s + 4.96e7) / (s * s + 457.0 * s + 1.5e7);
    const std::complex<double> got = frequency_response(g, w)(0, 0);
    EXPECT_NEAR(std::abs(got - want), 0.0, 1e-9 * std::abs(want)) << "w=" << w;
  }
  EXPECT_EQ(key_of([] { second_order_section(1.0, 1.0, 1.0, 0.0); }), "b0");
  EXPECT_EQ(key_of([] { series(tf_to_ss({1.0}, {1.0, 1.0}), StateSpace{Eigen::MatrixXd::Zero(0, 0), Eigen::MatrixXd::Zero(0, 2), Eigen::MatrixXd::Zero(1, 0), Eigen::MatrixXd::Ones(1, 2)}); }), "b");
}
