#include "teleop/plant/parallel_stage.hpp"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "param_key.hpp"

using namespace teleop::plant;

namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;
}

TEST(ParallelStage, InverseOfForwardIsIdentity) {
  for (auto sign : {BetaSign::Rotation, BetaSign::Printed}) {
    ParallelStageParams p;
    p.beta_sign = sign;
    for (const Eigen::Vector3d& dL : {Eigen::Vector3d(1e-6, -0.5e-6, 2e-6), Eigen::Vector3d(-2.4e-6, 2.4e-6, 0.0),
                                     Eigen::Vector3d(0.3e-6, 0.3e-6, 0.3e-6)}) {
      // Linear pair (eq. 16/17): exact inverses.
      EXPECT_LT((inverse_kinematics(p, forward_kinematics(p, dL)) - dL).norm(), 1e-9 * dL.norm());
      // Geometric (eq. 3–12) and its Newton inverse.
      const Eigen::Vector3d pose = forward_geometric(p, dL);
      EXPECT_LT((inverse_geometric(p, pose) - dL).norm(), 1e-9 * dL.norm());
      // The linear map is the small-motion limit of the geometric one (µm over mm: 1e-3 relative).
      EXPECT_LT((forward_kinematics(p, dL) - pose).cwiseQuotient(Eigen::Vector3d(1.0, 1.0 / p.R_m, 1.0 / p.R_m)).norm(),
                1e-3 * dL.norm());
    }
  }
}

TEST(ParallelStage, PrintedEq17InvertsPrintedEq16ButBetaSignIsOppositeToEq9) {
  ParallelStageParams p;
  p.beta_sign = BetaSign::Printed;
  const double R = p.R_m, s3 = std::sqrt(3.0);
  // Eq. 17 as printed (angles normalised by R): ΔL1 = ΔZc + β, ΔL2,3 = ΔZc − β/2 ± (√3/2) α.
  const Eigen::Vector3d pose(1e-6, 2e-4, -1e-4);
  const Eigen::Vector3d printed(pose(0) + R * pose(2), pose(0) - R * pose(2) / 2 + s3 / 2 * R * pose(1),
                                pose(0) - R * pose(2) / 2 - s3 / 2 * R * pose(1));
  EXPECT_LT((inverse_kinematics(p, pose) - printed).norm(), 1e-18);
  EXPECT_LT((forward_kinematics(p, printed) - pose).norm(), 1e-15);
  // Eq. 4–12 (rotation matrix eq. 9): link 1 up tilts the normal towards −X, β < 0.
  p.beta_sign = BetaSign::Rotation;
  EXPECT_LT(forward_geometric(p, Eigen::Vector3d(1e-6, 0, 0))(2), 0.0);
  EXPECT_LT(forward_kinematics(p, Eigen::Vector3d(1e-6, 0, 0))(2), 0.0);
}

TEST(ParallelStage, ForceMapIsEq18AndConservesPower) {
  ParallelStageParams p;
  p.beta_sign = BetaSign::Printed;
  p.R_m = 1.0;  // eq. 18 is normalised by R
  const double s3 = std::sqrt(3.0);
  Eigen::Matrix3d M18;
  M18 << 0, 2.0 / 3, 1.0 / 3, 1 / s3, -1.0 / 3, 1.0 / 3, -1 / s3, -1.0 / 3, 1.0 / 3;
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, 1),
                                  Eigen::Vector3d(0.3, -2, 5)}) {
    EXPECT_LT((link_forces(p, w) - M18 * w).norm(), 1e-12);
  }
  p = {};
  const Eigen::Vector3d w(1e-3, -2e-3, 0.5), q(1e-6, 3e-4, -2e-4);  // (Tx, Ty, Fz), (ΔZc, α, β)
  const double link_power = link_forces(p, w).dot(inverse_kinematics(p, q));
  EXPECT_NEAR(link_power, w(0) * q(1) + w(1) * q(2) + w(2) * q(0), 1e-18);
}

TEST(ParallelStage, LinkDynamicsHasUnitDcGainAndThePolesOfEq15) {
  const StateSpace d = link_dynamics();
  EXPECT_NEAR(dc_gain(d)(0, 0), 1.0, 1e-12);
  // The listed poles read as Hz: |−8.7739 ± j163.899| · 2π ≈ √b01.
  const Eigen::VectorXcd ev = d.A.eigenvalues();
  double wmin = 1e9;
  for (Eigen::Index i = 0; i < ev.size(); ++i) wmin = std::min(wmin, std::abs(ev(i)));
  EXPECT_NEAR(wmin / (2 * std::numbers::pi), std::hypot(8.7739, 163.899), 0.5);
}

TEST(ParallelStage, TableIIRotationsFor100VPerLink) {
  ParallelStageParams p;
  p.dynamics = false;
  p.gauge_noise_m = 0.0;
  const double g = link_gain_m_per_V(p);
  EXPECT_NEAR(g * 100.0, 5.0 / 18.0 * std::sin(std::numbers::pi / 3) * 13.5e-6, 1e-15);
  struct Row {
    double measured_deg, analytical_deg, alpha_deg, beta_deg;
  };
  const Row table[3] = {{-0.02142, -0.0227, 0.0, -0.0227}, {0.02539, 0.02806, 0.0247, 0.0143}, {0.01983, 0.02099, -0.0187, 0.01496}};
  double tilt[3];
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d dL = Eigen::Vector3d::Zero();
    dL(i) = g * 100.0;
    const Eigen::Vector3d pose = forward_kinematics(p, dL);
    tilt[i] = platform_tilt_rad(pose(1), pose(2)) * kDeg;
    std::printf("[table II] link %d, 100 V: ΔL %.3f um; model α %+.5f° β %+.5f° tilt %.5f°; paper analytical α %+.5f° "
                "β %+.5f° (%.5f°), measured %.5f°\n",
                i + 1, dL(i) * 1e6, pose(1) * kDeg, pose(2) * kDeg, tilt[i], table[i].alpha_deg, table[i].beta_deg,
                table[i].analytical_deg, table[i].measured_deg);
  }
  // R was chosen from link 1's analytical β: it matches by construction.
  EXPECT_NEAR(forward_kinematics(p, Eigen::Vector3d(g * 100, 0, 0))(2) * kDeg, -0.0227, 2e-5);
  // 120° symmetry: every single-link actuation tilts the platform by the same angle.
  EXPECT_NEAR(tilt[1], tilt[0], 1e-8);  // acos near 1: ~1e-10° of rounding
  EXPECT_NEAR(tilt[2], tilt[0], 1e-8);
  // Link 2's α/β ratio is the model's √3 (table: 1.727).
  const Eigen::Vector3d p2 = forward_kinematics(p, Eigen::Vector3d(0, g * 100, 0));
  EXPECT_NEAR(p2(1) / p2(2), std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(table[1].alpha_deg / table[1].beta_deg, std::sqrt(3.0), 0.01);
}

TEST(ParallelStage, PlantSettlesOnTheStrokeAndClampsTheVoltage) {
  ParallelStageParams p;
  p.gauge_noise_m = 0.0;
  ParallelStagePlant s(p);
  teleop::core::Command u;
  u.effort = teleop::core::Vec3(p.bias_V + 50.0, 500.0, std::nan(""));
  for (int k = 0; k < 5000; ++k) s.step(u, teleop::core::Vec3::Zero(), 1e-4);
  const double g = link_gain_m_per_V(p);
  EXPECT_DOUBLE_EQ(s.applied_V()(1), 150.0);
  EXPECT_DOUBLE_EQ(s.applied_V()(2), p.bias_V);
  EXPECT_NEAR(s.link_extension_m()(0), 50.0 * g, 1e-3 * 50.0 * g);
  EXPECT_NEAR(s.link_extension_m()(1), 75.0 * g, 1e-3 * 75.0 * g);
  EXPECT_TRUE(s.measure().position.allFinite());
}

TEST(ParallelStage, BadParamsAndWorkspace) {
  ParallelStageParams p;
  p.rate_hz = 1000.0;
  EXPECT_EQ(key_of([&] { ParallelStagePlant s(p); }), "rate_hz");
  p = {};
  p.R_m = 0.0;
  EXPECT_EQ(key_of([&] { ParallelStagePlant s(p); }), "R_m");
  p = {};
  EXPECT_TRUE(in_workspace(p, Eigen::Vector3d(1e-6, 0, 0)));
  EXPECT_FALSE(in_workspace(p, Eigen::Vector3d(5e-6, 0, 0)));  // ±2.4 µm per link
  EXPECT_FALSE(in_workspace(p, Eigen::Vector3d(std::nan(""), 0, 0)));
}

TEST(ParallelStage, MeasurementIsThePoseInMetres) {
  ParallelStageParams p;
  p.gauge_noise_m = 0.0;
  p.dynamics = false;
  ParallelStagePlant s(p);
  teleop::core::Command u;
  u.effort = teleop::core::Vec3(p.bias_V + 40.0, p.bias_V - 20.0, p.bias_V + 10.0);
  s.step(u, teleop::core::Vec3::Zero(), 1e-4);
  const Eigen::Vector3d pose = s.true_pose();
  EXPECT_LT((s.measure().position - pose_to_metres(p, pose)).norm(), 1e-18);
  EXPECT_NEAR(s.measure().position(1), p.R_m * pose(1), 1e-18);
  EXPECT_LT((pose_from_metres(p, pose_to_metres(p, pose)) - pose).norm(), 1e-18);
}
