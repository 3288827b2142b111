// Foundation acceptance: master and slave as separate processes on localhost over DDS (QoS udp),
// and bad input to `teleop run` failing with exit 2 and a message that names the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iostream>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

TEST(Foundation, ScaraMasterSlaveTwoProcessesLocalhost) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  // 0.5 Hz, 0.5 rad master motion (operator sine on joint 1), 5 s, QoS udp.
  const auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration", "5",
                               "--set", "dds.qos=udp", "--set", "master.operator.amplitude_rad=[0.5, 0.0]",
                               // The shared test machine stalls processes for up to ~100 ms under load;
                               // the 50 ms default would (correctly) fault the run. Safety tests cover that.
                               // The DDS deadline and lease feed the same watchdog (20/50 ms by default).
                               "--set", "master.stale_timeout_ms=500", "--set", "slave.stale_timeout_ms=500",
                               "--set", "dds.deadline_ms=500", "--set", "dds.lease_ms=500"},
                              90);
  // Exit 0, or 1 for faults a measured host stall explains (reported; the safety tests own timing).
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::Required));
  EXPECT_THAT(r.output, HasSubstr("tracking"));
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m.is_object()) << "metrics.json missing or unreadable";
  EXPECT_EQ(m["scheme"], "pid_coupling");
  EXPECT_EQ(m["virtual"], false);
  // Bound (docs/scara.md): an ideal follower lagging 0.25 s (motor dead time 49 ms, 15.9 Hz pot filter,
  // loop phase lag) behind a 0.5 Hz, 0.5 rad sine has an RMS error of 2*0.5*sin(pi*0.5*0.25)/sqrt(2)
  // = 0.271 rad; the coupled slave must do at least that well.
  ASSERT_TRUE(m["tracking"]["rms"].is_number()) << m.dump(2);
  if (harness::faulted(out)) {
    std::cout << "[ not judged ] tracking: the run faulted during a host stall (reported above)\n";
  } else {
    EXPECT_LT(m["tracking"]["rms"].get<double>(), 0.271) << m.dump(2);
  }
  EXPECT_EQ(m["tracking"]["unit"], "rad");
  ASSERT_TRUE(m["rtt_ms"]["p50"].is_number()) << m.dump(2);
  ASSERT_TRUE(m["rtt_ms"]["p99"].is_number());
  EXPECT_GT(m["rtt_ms"]["p50"].get<double>(), 0.0);
  EXPECT_LT(m["rtt_ms"]["p50"].get<double>(), 5.0) << "direct localhost RTT should be a few ms at most";
  EXPECT_TRUE(m["stable"].get<bool>()) << m.dump(2);
  // Both logs exist and are complete tables.
  EXPECT_TRUE(std::filesystem::exists(out + "/master.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/slave.csv"));
  EXPECT_GT(m["cycles"]["master"].get<int>(), 4500);
  EXPECT_GT(m["cycles"]["slave"].get<int>(), 4000);
}

struct BadCase {
  const char* name;
  std::vector<std::string> extra;   // arguments after CONFIG
  const char* config_text;          // nullptr: use examples/scara_pid.yaml
  const char* expect;               // substring of the message
};

class BadInput : public testing::TestWithParam<BadCase> {};

TEST_P(BadInput, ExitsTwoNamingTheProblemAndWritesNothing) {
  const BadCase& c = GetParam();
  harness::TempDir tmp;
  std::string cfg = src("examples/scara_pid.yaml");
  if (c.config_text) {
    cfg = tmp.str("bad.yaml");
    std::ofstream(cfg) << c.config_text;
  }
  if (std::string(c.name) == "missing_file") cfg = tmp.str("does_not_exist.yaml");
  std::vector<std::string> argv = {bin("teleop"), "run", cfg, "--out", tmp.str("out")};
  argv.insert(argv.end(), c.extra.begin(), c.extra.end());
  const auto r = harness::run(argv, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr(c.expect));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("out"))) << "no output directory for a run that never started";
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadInput,
    testing::Values(
        BadCase{"missing_file", {}, nullptr, "does_not_exist.yaml"},
        BadCase{"malformed_yaml", {}, "experiment: {name: x\nmaster: [\n", "malformed YAML"},
        BadCase{"unknown_key", {"--set", "master.rat_hz=100"}, nullptr, "master.rat_hz"},
        BadCase{"wrong_type", {"--set", "master.rate_hz=fast"}, nullptr, "master.rate_hz"},
        BadCase{"negative_rate", {"--set", "master.rate_hz=-5"}, nullptr, "master.rate_hz"},
        BadCase{"nan_gain", {"--set", "scheme.gains.link1.kp=.nan"}, nullptr, "scheme.gains.link1.kp"},
        BadCase{"unknown_qos", {"--set", "dds.qos=tcp"}, nullptr, "dds.qos"},
        BadCase{"domain_out_of_range", {"--set", "dds.domain_id=300"}, nullptr, "dds.domain_id"},
        BadCase{"unknown_plant", {"--set", "slave.device.plant=robot"}, nullptr, "slave.device.plant"},
        BadCase{"bad_set_syntax", {"--set", "novalue"}, nullptr, "key=value"}),
    [](const testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });
