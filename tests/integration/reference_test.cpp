// Every committed example, run in virtual time, gives exactly the metrics.json kept in
// tests/reference/ (byte for byte): a refactor that changes behaviour fails here. A change that is
// meant to change an example's result regenerates its file (tests/reference/README.md) and says so.
#include <gtest/gtest.h>

#include <string>

#include "harness.hpp"

namespace {

class Reference : public ::testing::TestWithParam<std::string> {};

TEST_P(Reference, VirtualMetricsAreByteIdentical) {
  const std::string name = GetParam();
  harness::TempDir dir;
  const std::string out = dir.str("run");
  const auto r = harness::run({harness::bin("teleop"), "run", harness::src("examples/" + name + ".yaml"), "--out", out,
                               "--virtual", "--quiet"});
  // mms_sensor_fault is a faulted run by design (exit 1); every other example completes cleanly.
  ASSERT_EQ(r.exit_code, name == "mms_sensor_fault" ? 1 : 0) << r.output;
  const std::string got = harness::slurp(out + "/metrics.json");
  const std::string want = harness::slurp(harness::src("tests/reference/" + name + ".metrics.json"));
  ASSERT_FALSE(want.empty()) << "tests/reference/" << name << ".metrics.json is missing";
  EXPECT_EQ(got, want) << name << ": virtual metrics.json differs from tests/reference (regenerate only for an "
                       << "intended behaviour change: tests/reference/README.md)";
}

INSTANTIATE_TEST_SUITE_P(Examples, Reference,
                         ::testing::Values("scara_pid", "scara_pid_1s", "scara_wave", "mms_passivity", "mms_sensor_fault",
                                           "mms_wave", "cantilever_hinf", "parallel_stage"));

}  // namespace
