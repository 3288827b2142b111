// The piezo setups from their example files: both nodes build, the slave runs at 10 kHz under a
// 1 kHz master, and bad input is a ConfigError naming the key (exit code 2 upstream).
#include "teleop/setup/piezo.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "teleop/core/error.hpp"
#include "teleop/setup/factory.hpp"
#include "temp_dir.hpp"

namespace teleop::setup {
namespace {

using testing::HasSubstr;

const std::string kCant = std::string(TELEOP_SOURCE_DIR) + "/examples/cantilever_hinf.yaml";
const std::string kStage = std::string(TELEOP_SOURCE_DIR) + "/examples/parallel_stage.yaml";

std::string error_of(const std::string& file, std::vector<std::string> overrides) {
  try {
    validate_parts(load_experiment(file, overrides));
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Piezo, CantileverExampleBuildsBothNodesAtTheirRates) {
  test_support::TempDir cache("hinf");
  const auto cfg = load_experiment(kCant, {"scheme.design_cache=" + cache.str()});
  EXPECT_DOUBLE_EQ(cfg.slave.rate_hz, 10000.0);
  EXPECT_DOUBLE_EQ(cfg.master.rate_hz, 1000.0);
  const NodeParts s = build_parts(node::Role::Slave, cfg);
  ASSERT_NE(s.controller, nullptr);
  EXPECT_EQ(s.device->dof(), 2);
  const NodeParts m = build_parts(node::Role::Master, cfg);
  ASSERT_NE(m.controller, nullptr);
  const SetupTraits t = setup_traits(cfg);
  EXPECT_EQ(t.scheme, "hinf");
  EXPECT_NEAR(t.slave_per_master, 350e-6, 1e-15);
  // The calibrated estimator is close to the sensor's coefficients (LM on 63 averaged points).
  const plant::CantileverParams pp = cantilever_plant_params(cfg, 7);
  EXPECT_NEAR(pp.estimator.A, pp.hall.coefficients.A, 0.01 * pp.hall.coefficients.A);
}

TEST(Piezo, ParallelStageExampleBuilds) {
  const auto cfg = load_experiment(kStage, {});
  EXPECT_EQ(build_parts(node::Role::Slave, cfg).device->dof(), 3);
  EXPECT_EQ(setup_traits(cfg).dof, 3);
  EXPECT_EQ(node_params(node::Role::Slave, cfg).neutral_effort(0), 75.0);
}

TEST(Piezo, BadInputNamesTheKey) {
  test_support::TempDir cache("hinf");
  const std::string c = "scheme.design_cache=" + cache.str();
  EXPECT_THAT(error_of(kCant, {c, "slave.rate_hz=1000"}), HasSubstr("slave.rate_hz"));
  EXPECT_THAT(error_of(kStage, {"slave.rate_hz=1000"}), HasSubstr("slave.rate_hz"));
  EXPECT_THAT(error_of(kCant, {c, "slave.device.calibration.points_y=1"}), HasSubstr("slave.device.calibration.points_y"));
  EXPECT_THAT(error_of(kCant, {c, "scheme.synthesis.gamma_max=1.5"}), HasSubstr("scheme.y.weights"));
  EXPECT_THAT(error_of(kCant, {c, "scheme.kind=wave"}), HasSubstr("scheme.kind"));
  EXPECT_THAT(error_of(kCant, {c, "scheme.weights_y.tr_s=-1"}), HasSubstr("scheme.weights_y.tr_s"));
  EXPECT_THAT(error_of(kStage, {"scheme.scale=0"}), HasSubstr("scheme.scale"));
}

}  // namespace
}  // namespace teleop::setup
