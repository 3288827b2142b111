#include "teleop/hw/sim_device.hpp"

#include "teleop/core/error.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/scara.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

using namespace teleop;
using namespace teleop::hw;

namespace {
// Records the state it is evaluated at, returns a constant effort.
class ProbeEnv : public plant::Environment {
 public:
  core::Vec3 effort(double t, const core::Vec3& x, const core::Vec3& v) override {
    t_ = t;
    x_ = x;
    v_ = v;
    return core::Vec3(0.01, -0.02, 0.0);
  }
  double t_ = -1;
  core::Vec3 x_ = core::Vec3::Constant(NAN), v_ = core::Vec3::Constant(NAN);
};
}  // namespace

TEST(SimDevice, AdvancesPlantWithEnvironmentAtTrueState) {
  auto env = std::make_unique<ProbeEnv>();
  ProbeEnv* probe = env.get();
  plant::ScaraParams sp;
  sp.initial_position_rad = {0.3, -0.2};
  SimDevice dev(std::make_unique<plant::ScaraPlant>(sp), std::move(env));
  EXPECT_EQ(dev.dof(), 2);
  core::Measurement m;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(dev.read(m), Status::Ok);
    ASSERT_EQ(dev.write(core::Command{}), Status::Ok);
    const core::Vec3 truth = dev.plant().true_position();
    dev.advance(1e-3);
    EXPECT_EQ(probe->x_, truth);  // the environment sees the TRUE state, not the quantised one
  }
  EXPECT_NEAR(probe->t_, 0.099, 1e-12);
  ASSERT_EQ(dev.read(m), Status::Ok);
  EXPECT_EQ(m.force, core::Vec3(0.01, -0.02, 0.0));  // force = external effort sensed
  EXPECT_NE(dev.plant().true_position(), core::Vec3(0.3, -0.2, 0.0));  // the torque moved it
  EXPECT_NEAR(dev.time_s(), 0.1, 1e-12);
}

TEST(SimDevice, ClampsAndRefusesBadCommands) {
  SimDeviceParams p;
  p.effort_limit = core::Vec3(5.0, 5.0, 0.0);
  SimDevice dev(std::make_unique<plant::ScaraPlant>(), std::make_unique<plant::FreeSpace>(), p);
  core::Command c;
  c.effort << 9.0, -7.0, 3.0;
  ASSERT_EQ(dev.write(c), Status::Ok);
  EXPECT_EQ(dev.command().effort, core::Vec3(5.0, -5.0, 3.0));
  core::Command bad;
  bad.effort << NAN, 0, 0;
  EXPECT_EQ(dev.write(bad), Status::Fault);
  EXPECT_EQ(dev.command().effort, core::Vec3(5.0, -5.0, 3.0));  // previous command kept
}

TEST(SimDevice, MasterWithOperatorHandFollowsTheReference) {
  plant::OperatorHandParams hp;
  hp.reference.kind = plant::ReferenceKind::Step;
  hp.reference.amplitude = core::Vec3(0.4, -0.3, 0.0);
  auto hand = std::make_unique<plant::OperatorHand>(hp);
  SimDevice dev(std::make_unique<plant::ScaraPlant>(), std::move(hand));
  core::Measurement m;
  for (int k = 0; k < 3000; ++k) {
    dev.read(m);
    dev.write(core::Command{});  // 0 V: the motor's back-EMF brakes, the hand wins
    dev.advance(1e-3);
  }
  dev.read(m);
  EXPECT_NEAR(m.position(0), 0.4, 0.02);
  EXPECT_NEAR(m.position(1), -0.3, 0.02);
}

TEST(SimDevice, BadConstructionNamesTheKey) {
  try {
    SimDevice d(nullptr, std::make_unique<plant::FreeSpace>());
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "plant");
  }
  try {
    SimDeviceParams p;
    p.effort_limit(1) = -1;
    SimDevice d(std::make_unique<plant::ScaraPlant>(), std::make_unique<plant::FreeSpace>(), p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "effort_limit[1]");
  }
}

TEST(MockDevice, ReplaysScriptAndRecordsCommands) {
  core::Measurement a, b;
  a.position.x() = 1.0;
  b.position.x() = 2.0;
  MockDevice dev({a, b}, 2);
  dev.set_status_script({Status::Ok, Status::Ok, Status::Timeout});
  core::Measurement m;
  EXPECT_EQ(dev.read(m), Status::Ok);
  EXPECT_EQ(m.position.x(), 1.0);
  EXPECT_EQ(dev.read(m), Status::Ok);
  EXPECT_EQ(m.position.x(), 2.0);
  m.position.x() = -1.0;
  EXPECT_EQ(dev.read(m), Status::Timeout);
  EXPECT_EQ(m.position.x(), -1.0);  // untouched on failure
  EXPECT_EQ(dev.read(m), Status::Ok);
  EXPECT_EQ(m.position.x(), 2.0);  // holds the last scripted sample
  core::Command c;
  c.effort.x() = 0.5;
  dev.write(c);
  ASSERT_EQ(dev.commands().size(), 1u);
  EXPECT_EQ(dev.commands()[0].effort.x(), 0.5);
  MockDevice gen([](std::int64_t k) {
    core::Measurement g;
    g.t_s = 0.001 * static_cast<double>(k);
    return g;
  });
  gen.read(m);
  gen.read(m);
  EXPECT_DOUBLE_EQ(m.t_s, 0.001);
}

TEST(FaultyDevice, InjectsFaultsAtTheGivenCycles) {
  core::Measurement ok;
  ok.position << 0.1, 0.2, 0.3;
  auto inner = std::make_unique<MockDevice>(std::vector<core::Measurement>{ok});
  MockDevice* mock = inner.get();
  FaultyDevice dev(std::move(inner), {{2, 1, FaultKind::Timeout},
                                      {4, 2, FaultKind::CommError},
                                      {7, 1, FaultKind::NaN},
                                      {8, 1, FaultKind::WriteFault}});
  std::vector<Status> got;
  std::vector<bool> nan;
  std::vector<Status> wrote;
  for (int k = 0; k < 10; ++k) {
    core::Measurement m;
    got.push_back(dev.read(m));
    nan.push_back(std::isnan(m.position.x()));
    wrote.push_back(dev.write(core::Command{}));
  }
  const std::vector<Status> expect = {Status::Ok, Status::Ok, Status::Timeout, Status::Ok, Status::CommError,
                                      Status::CommError, Status::Ok, Status::Ok, Status::Ok, Status::Ok};
  EXPECT_EQ(got, expect);
  EXPECT_TRUE(nan[7]);
  EXPECT_FALSE(nan[6]);
  EXPECT_EQ(wrote[8], Status::CommError);
  EXPECT_EQ(mock->commands().size(), 9u);  // the faulted write never reached the device
  EXPECT_EQ(dev.injected(), 5);
  try {
    FaultyDevice bad(std::make_unique<MockDevice>(std::vector<core::Measurement>{ok}), {{-1, 1, FaultKind::NaN}});
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "faults[0]");
  }
}
