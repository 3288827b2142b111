#include "teleop/control/hinf_cache.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "temp_dir.hpp"

using namespace teleop::control;

TEST(HinfCache, HashFollowsTheSynthesisParametersOnly) {
  CantileverHinfParams a, b;
  EXPECT_EQ(hinf_config_hash(a), hinf_config_hash(b));
  b.scale_um_per_m = 100.0;  // teleoperation mapping: not part of the design
  EXPECT_EQ(hinf_config_hash(a), hinf_config_hash(b));
  b.weights_z.tr_s = 0.016;
  EXPECT_NE(hinf_config_hash(a), hinf_config_hash(b));
}

TEST(HinfCache, SecondRunLoadsTheSameControllers) {
  teleop::test_support::TempDir dir("hinf-cache");
  CantileverHinfParams p;
  bool loaded = true;
  CantileverHinfSlave k1 = make_cantilever_hinf(p, dir.path, &loaded);
  EXPECT_FALSE(loaded);
  CantileverHinfSlave k2 = make_cantilever_hinf(p, dir.path, &loaded);
  EXPECT_TRUE(loaded);
  EXPECT_EQ(k1.design_y().controller.A, k2.design_y().controller.A);
  EXPECT_EQ(k1.design_z().controller.D, k2.design_z().controller.D);
  EXPECT_DOUBLE_EQ(k1.design_y().gamma_used, k2.design_y().gamma_used);
  // A corrupt cache file is ignored and rewritten.
  std::ofstream(dir.path / ("hinf-" + hinf_config_hash(p) + ".json")) << "{not json";
  make_cantilever_hinf(p, dir.path, &loaded);
  EXPECT_FALSE(loaded);
  make_cantilever_hinf(p, dir.path, &loaded);
  EXPECT_TRUE(loaded);
}

TEST(HinfCache, ReportNamesGammaOrderAndSteps) {
  CantileverHinfParams p;
  CantileverHinfSlave k = make_cantilever_hinf(p, {});
  const std::string r = format_hinf_report(k, teleop::plant::CantileverParams{});
  std::printf("%s", r.c_str());
  EXPECT_NE(r.find("order 7"), std::string::npos);
  EXPECT_NE(r.find("y +35.0 um"), std::string::npos);
  EXPECT_NE(r.find("z -25.0 um"), std::string::npos);
}
