#include "teleop/control/parallel_stage_slave.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "param_key.hpp"

using namespace teleop::control;
using namespace teleop::plant;
using teleop::core::RemoteView;
using teleop::core::Vec3;

TEST(ParallelStageSlave, TracksAPoseCommandedByTheMaster) {
  ParallelStageSlaveParams p;
  ParallelStageSlave k(p);
  ParallelStagePlant s(p.stage);
  RemoteView rv;
  rv.valid = true;
  const Eigen::Vector3d want(1e-6, 1e-4, 1e-4);  // (ΔZc, α, β)
  const Eigen::Vector3d m = pose_to_metres(p.stage, want) / p.scale;
  rv.position = Vec3(m(0), m(1), m(2));
  double worst_late = 0.0;
  for (int i = 0; i < 3000; ++i) {  // 0.3 s at 10 kHz
    const auto c = k.step(s.measure(), rv, 1e-4);
    s.step(c, Vec3::Zero(), 1e-4);
    if (i > 2000) {
      const Eigen::Vector3d e = s.true_pose() - want;
      worst_late = std::max(worst_late, std::max(std::abs(e(0)) / 1e-6, std::max(std::abs(e(1)), std::abs(e(2))) / 1e-4));
    }
  }
  std::printf("[parallel stage] pose (1 um, 1e-4 rad, 1e-4 rad): worst relative error over the last 0.1 s %.4f\n", worst_late);
  EXPECT_LT(worst_late, 0.02);
  EXPECT_EQ(k.fault_event(), nullptr);
}

TEST(ParallelStageSlave, OutsideTheWorkspaceIsClampedAndFlagged) {
  ParallelStageSlaveParams p;
  ParallelStageSlave k(p);
  RemoteView rv;
  rv.valid = true;
  rv.position = Vec3(0.0, 0.0, 1.0);  // 10 µm of ΔZc: beyond the ±2.4 µm links
  const auto c = k.step(teleop::core::Measurement{}, rv, 1e-4);
  EXPECT_NE(k.fault_event(), nullptr);
  EXPECT_LE(c.effort.maxCoeff(), p.stage.max_V);
}

TEST(ParallelStageSlave, NoNaNReachesTheActuator) {
  ParallelStageSlaveParams p;
  ParallelStageSlave k(p);
  teleop::core::Measurement m;
  m.position = Vec3(std::nan(""), 0.0, 0.0);
  RemoteView rv;
  rv.valid = true;
  rv.position = Vec3(std::nan(""), 1e308, 0.0);
  for (int i = 0; i < 100; ++i) {
    const auto c = k.step(m, rv, 1e-4);
    ASSERT_TRUE(c.effort.allFinite());
  }
  EXPECT_NE(k.fault_event(), nullptr);
  p.ki_per_s = -1.0;
  EXPECT_EQ(key_of([&] { ParallelStageSlave x(p); }), "ki_per_s");
}
