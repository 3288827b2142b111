#include "param_key.hpp"
#include "teleop/plant/operator.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <fstream>
#include <functional>
#include <string>

using namespace teleop;
using namespace teleop::plant;

namespace {
std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/scara_operator_" + name;
  std::ofstream(path) << text;
  return path;
}
std::string config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "<no throw>";
}
}  // namespace

TEST(Reference, StepSwitchesAtStart) {
  ReferenceParams p;
  p.kind = ReferenceKind::Step;
  p.amplitude = core::Vec3(0.5, -0.2, 0.0);
  p.offset = core::Vec3(0.1, 0.0, 0.0);
  p.start_s = 1.0;
  ReferenceTrajectory r(p);
  EXPECT_NEAR(r.sample(0.99).position.x(), 0.1, 1e-15);
  EXPECT_NEAR(r.sample(1.0).position.x(), 0.6, 1e-15);
  EXPECT_NEAR(r.sample(2.0).position.y(), -0.2, 1e-15);
  EXPECT_EQ(r.sample(2.0).velocity, core::Vec3::Zero());
}

TEST(Reference, SineAmplitudePerAxisAndVelocity) {
  ReferenceParams p;
  p.kind = ReferenceKind::Sine;
  p.amplitude = core::Vec3(0.5, 0.3, 0.0);
  p.frequency_hz = 0.5;
  ReferenceTrajectory r(p);
  EXPECT_NEAR(r.sample(0.5).position.x(), 0.5, 1e-12);   // quarter period
  EXPECT_NEAR(r.sample(0.5).position.y(), 0.3, 1e-12);
  EXPECT_NEAR(r.sample(1.0).velocity.x(), -0.5 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(r.sample(3.7).position.z(), 0.0, 1e-15);
}

TEST(Reference, CircleHasConstantRadiusAndSpeed) {
  ReferenceParams p;
  p.kind = ReferenceKind::Circle;
  p.radius = 0.05;
  p.frequency_hz = 1.0;
  p.offset = core::Vec3(0.4, 0.1, 0.27);
  ReferenceTrajectory r(p);
  for (double t : {0.1, 0.33, 0.8}) {
    const auto s = r.sample(t);
    EXPECT_NEAR((s.position - p.offset).head<2>().norm(), 0.05, 1e-12);
    EXPECT_NEAR(s.velocity.head<2>().norm(), 2 * std::numbers::pi * 0.05, 1e-12);
    EXPECT_NEAR(s.position.z(), 0.27, 1e-15);
  }
}

TEST(Reference, TraceCsvInterpolatesLinearlyAndHoldsEnds) {
  const auto path = write_file("ok.csv", "t_s,x0,x1,x2\n# a comment\n0,0,0,0\n1,1,-2,0\n3,1,2,0.5\n");
  ReferenceParams p;
  p.kind = ReferenceKind::Trace;
  p.trace_path = path;
  ReferenceTrajectory r(p);
  ASSERT_EQ(r.trace().size(), 3u);
  EXPECT_NEAR(r.sample(0.25).position.x(), 0.25, 1e-12);
  EXPECT_NEAR(r.sample(0.25).velocity.y(), -2.0, 1e-12);
  EXPECT_NEAR(r.sample(2.0).position.y(), 0.0, 1e-12);
  EXPECT_NEAR(r.sample(-1.0).position.x(), 0.0, 1e-12);
  EXPECT_NEAR(r.sample(10.0).position.z(), 0.5, 1e-12);
  EXPECT_EQ(r.sample(10.0).velocity, core::Vec3::Zero());
}

TEST(Reference, TraceCsvErrorsNameFileAndLine) {
  ReferenceParams p;
  p.kind = ReferenceKind::Trace;
  p.trace_path = write_file("cols.csv", "t_s,x0,x1,x2\n0,0,0,0\n1,2,3\n");
  EXPECT_NE(config_error([&] { ReferenceTrajectory r(p); }).find("cols.csv:3: expected 4 columns"), std::string::npos);
  p.trace_path = write_file("nan.csv", "0,0,0,0\n1,abc,0,0\n");
  EXPECT_NE(config_error([&] { ReferenceTrajectory r(p); }).find("nan.csv:2: column 2"), std::string::npos);
  p.trace_path = write_file("order.csv", "0,0,0,0\n1,0,0,0\n1,0,0,0\n");
  EXPECT_NE(config_error([&] { ReferenceTrajectory r(p); }).find("order.csv:3: time"), std::string::npos);
  p.trace_path = ::testing::TempDir() + "/definitely_missing_trace.csv";
  EXPECT_NE(config_error([&] { ReferenceTrajectory r(p); }).find("cannot open"), std::string::npos);
}

TEST(OperatorHand, EffortIsSpringDamperToTheReference) {
  OperatorHandParams p;
  p.reference.kind = ReferenceKind::Step;
  p.reference.amplitude = core::Vec3(1.0, 0.0, 0.0);
  p.stiffness = core::Vec3(2.0, 3.0, 0.0);
  p.damping = core::Vec3(0.1, 0.2, 0.0);
  OperatorHand hand(p);
  const core::Vec3 f = hand.effort(1.0, core::Vec3(0.25, 0.5, 0.0), core::Vec3(1.0, -1.0, 0.0));
  EXPECT_NEAR(f.x(), 2.0 * 0.75 - 0.1 * 1.0, 1e-12);   // K (x_ref − x) − B ẋ
  EXPECT_NEAR(f.y(), 3.0 * -0.5 + 0.2 * 1.0, 1e-12);
  EXPECT_EQ(hand.reference().sample(1.0).position.x(), 1.0);
}

TEST(OperatorHand, RelativeDampingAndClamp) {
  OperatorHandParams p;
  p.reference.kind = ReferenceKind::Sine;
  p.reference.amplitude = core::Vec3(1.0, 0.0, 0.0);
  p.reference.frequency_hz = 1.0;
  p.damping_mode = HandDamping::Relative;
  p.stiffness = core::Vec3::Constant(2.0);
  p.damping = core::Vec3::Constant(0.5);
  OperatorHand hand(p);
  // On the reference and moving with it: no effort.
  const auto r = hand.reference().sample(0.3);
  EXPECT_NEAR(hand.effort(0.3, r.position, r.velocity).norm(), 0.0, 1e-12);
  p.max_effort = 0.1;
  OperatorHand weak(p);
  EXPECT_NEAR(weak.effort(0.3, core::Vec3(-5, 0, 0), core::Vec3::Zero()).x(), 0.1, 1e-15);
}

TEST(OperatorHand, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] { OperatorHandParams p; p.stiffness.y() = -1; OperatorHand h(p); }), "stiffness[1]");
  EXPECT_EQ(key_of([] { OperatorHandParams p; p.damping.x() = NAN; OperatorHand h(p); }), "damping[0]");
  EXPECT_EQ(key_of([] { OperatorHandParams p; p.reference.frequency_hz = 0; OperatorHand h(p); }),
            "reference.frequency_hz");
  EXPECT_EQ(key_of([] {
              OperatorHandParams p;
              p.reference.kind = ReferenceKind::Circle;
              p.reference.plane = {1, 1};
              OperatorHand h(p);
            }),
            "reference.plane");
  EXPECT_EQ(key_of([] {
              OperatorHandParams p;
              p.reference.kind = ReferenceKind::Trace;
              OperatorHand h(p);
            }),
            "reference.trace");
}
