// Bad experiment files are refused before anything starts: `teleop run` exits 2, the message names
// the offending key, and no output directory is created. Table-driven: unknown keys, wrong types,
// out-of-range values and inconsistent limits, mostly in the safety settings (master.safety /
// slave.safety, the stale timeouts, the DDS deadline/lease, the emulator schedule).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace {

struct BadConfig {
  const char* name;
  std::vector<std::string> sets;  ///< --set key=value, on examples/scara_pid.yaml
  const char* yaml;               ///< or a whole file (nullptr: the example)
  const char* key;                ///< the message must name this key
};

// A complete, valid file to break one key at a time in YAML (rather than through --set).
constexpr const char* kBase = R"(experiment: {name: bad, duration_s: 1, seed: 1}
dds: {qos: udp, deadline_ms: 20, lease_ms: 30}
master:
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.2, 0.1], frequency_hz: 0.5}
slave:
  device: {kind: sim, plant: scara}
  environment: {kind: free}
)";

std::string with(const std::string& extra) { return std::string(kBase) + extra; }

class BadConfigs : public testing::TestWithParam<BadConfig> {};

TEST_P(BadConfigs, ExitTwoNamingTheKey) {
  const BadConfig& c = GetParam();
  harness::TempDir tmp;
  std::string cfg = src("examples/scara_pid.yaml");
  if (c.yaml) {
    cfg = tmp.str("bad.yaml");
    std::ofstream(cfg) << c.yaml;
  }
  std::vector<std::string> argv = {bin("teleop"), "run", cfg, "--out", tmp.str("out")};
  for (const auto& s : c.sets) {
    argv.push_back("--set");
    argv.push_back(s);
  }
  const auto r = harness::run(argv, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr(c.key)) << "the message must name the key";
  EXPECT_THAT(r.output, HasSubstr(cfg + ":")) << "the message must name the file";
  if (c.yaml) {
    // The broken key is in the file, so its line is known (yaml-cpp's mark of the key's node, or of
    // its section for a key that is missing there).
    EXPECT_THAT(r.output, testing::ContainsRegex("bad\\.yaml:[0-9]+: ")) << "the message must give the line";
  }
  EXPECT_FALSE(std::filesystem::exists(tmp.str("out"))) << "nothing is written for a run that never started";
}

// Kept alive for the whole run: the table holds pointers into them.
const std::string kYamlWorkspace = with("  safety: {workspace_min: [0.5], workspace_max: [-0.5]}\n");
const std::string kYamlSafetyList = with("  safety: [1, 2]\n");
const std::string kYamlScheduleOrder =
    with("network:\n  m2s: [{t_s: 2, netem: \"\"}, {t_s: 1, netem: \"loss 100%\"}]\n");
const std::string kYamlScheduleKey = with("network:\n  s2m: [{t_s: 0, netm: \"delay 5ms\"}]\n");
const std::string kYamlTopLevel = with("safety: {effort_limit: 1}\n");
// The plant-dependent sections (parsed once the pair of plants is known), broken in the file.
const std::string kYamlWallNoPosition = std::string(kBase).replace(std::string(kBase).find("{kind: free}"), 12, "{kind: wall}");
const std::string kYamlSchemeGain = with("scheme: {kind: wave, kp: [1, 2, 3]}\n");

INSTANTIATE_TEST_SUITE_P(
    Table, BadConfigs,
    testing::Values(
        // unknown keys
        BadConfig{"unknown_safety_key", {"master.safety.foo=1"}, nullptr, "master.safety.foo"},
        BadConfig{"misspelt_safety_key", {"slave.safety.effort_limt=3"}, nullptr, "slave.safety.effort_limt"},
        BadConfig{"safety_at_top_level", {}, kYamlTopLevel.c_str(), "safety"},
        BadConfig{"schedule_entry_unknown_key", {}, kYamlScheduleKey.c_str(), "network.s2m[0].netm"},
        // types
        BadConfig{"effort_limit_not_a_number", {"slave.safety.effort_limit=abc"}, nullptr, "slave.safety.effort_limit"},
        BadConfig{"use_dds_deadline_not_a_bool", {"slave.safety.use_dds_deadline=maybe"}, nullptr,
                  "slave.safety.use_dds_deadline"},
        BadConfig{"safety_not_a_map", {}, kYamlSafetyList.c_str(), "slave.safety"},
        BadConfig{"effort_limit_four_axes", {"slave.safety.effort_limit=[1, 2, 3, 4]"}, nullptr,
                  "slave.safety.effort_limit"},
        BadConfig{"fifo_not_a_bool", {"master.realtime.fifo=perhaps"}, nullptr, "master.realtime.fifo"},
        // ranges
        BadConfig{"negative_effort_limit", {"slave.safety.effort_limit=-1"}, nullptr, "slave.safety.effort_limit"},
        BadConfig{"zero_velocity_limit", {"master.safety.velocity_limit=0"}, nullptr, "master.safety.velocity_limit"},
        BadConfig{"zero_align_speed", {"slave.safety.align_speed=0"}, nullptr, "slave.safety.align_speed"},
        BadConfig{"negative_align_speed", {"slave.safety.align_speed=[2, -1]"}, nullptr, "slave.safety.align_speed"},
        BadConfig{"zero_align_tolerance", {"slave.safety.align_tolerance=0"}, nullptr, "slave.safety.align_tolerance"},
        BadConfig{"negative_hold_kp", {"slave.safety.hold_kp=-3"}, nullptr, "slave.safety.hold_kp"},
        BadConfig{"infinite_hold_kd", {"slave.safety.hold_kd=.inf"}, nullptr, "slave.safety.hold_kd"},
        BadConfig{"zero_hold_effort_limit", {"slave.safety.hold_effort_limit=0"}, nullptr,
                  "slave.safety.hold_effort_limit"},
        BadConfig{"zero_max_remote_position", {"master.safety.max_abs_remote_position=0"}, nullptr,
                  "master.safety.max_abs_remote_position"},
        BadConfig{"nan_workspace", {"slave.safety.workspace_min=.nan"}, nullptr, "slave.safety.workspace_min"},
        BadConfig{"negative_stale_timeout", {"master.stale_timeout_ms=-5"}, nullptr, "master.stale_timeout_ms"},
        BadConfig{"zero_deadline", {"dds.deadline_ms=0"}, nullptr, "dds.deadline_ms"},
        BadConfig{"negative_lease", {"dds.lease_ms=-1"}, nullptr, "dds.lease_ms"},
        BadConfig{"priority_above_99", {"master.realtime.priority=100"}, nullptr, "master.realtime.priority"},
        BadConfig{"cpu_latency_below_minus_one", {"slave.realtime.cpu_latency_us=-2"}, nullptr,
                  "slave.realtime.cpu_latency_us"},
        BadConfig{"loop_cpu_below_minus_one", {"master.realtime.cpu=-2"}, nullptr, "master.realtime.cpu"},
        BadConfig{"negative_emulated_delay", {"network.m2s=delay -5ms"}, nullptr, "network.m2s"},
        // inconsistent settings
        BadConfig{"workspace_min_above_max_set",
                  {"slave.safety.workspace_min=[1, 1]", "slave.safety.workspace_max=[0, 0]"},
                  nullptr,
                  "slave.safety.workspace_min"},
        BadConfig{"workspace_min_above_max_yaml", {}, kYamlWorkspace.c_str(), "slave.safety.workspace_min"},
        BadConfig{"stale_timeout_within_one_cycle", {"slave.stale_timeout_ms=0.5"}, nullptr, "slave.stale_timeout_ms"},
        BadConfig{"stale_timeout_vs_slow_rate", {"master.rate_hz=10", "master.stale_timeout_ms=50"}, nullptr,
                  "master.stale_timeout_ms"},
        BadConfig{"schedule_not_increasing", {}, kYamlScheduleOrder.c_str(), "network.m2s"},
        // the typed sections: pairing, scheme per setup, environment, device adapters
        BadConfig{"plants_not_a_pair", {"slave.device.plant=mms"}, nullptr, "master.device.plant"},
        BadConfig{"scheme_not_for_scara", {"scheme.kind=passivity"}, nullptr, "scheme.kind"},
        BadConfig{"wave_needs_one_rate", {"scheme.kind=wave", "slave.rate_hz=500"}, nullptr, "slave.rate_hz"},
        BadConfig{"wall_without_position", {}, kYamlWallNoPosition.c_str(), "slave.environment.position_rad"},
        BadConfig{"scara_gain_three_joints", {}, kYamlSchemeGain.c_str(), "scheme.kp"},
        BadConfig{"can_csp_on_scara", {"slave.device.kind=can", "slave.device.mode=csp",
                                       "slave.device.nodes=[{id: 1, joint: 0}, {id: 2, joint: 1}]"},
                  nullptr, "slave.device.mode"}),
    [](const testing::TestParamInfo<BadConfig>& i) { return std::string(i.param.name); });

// The other side of the table: per-axis keys with fewer values than axes are not an error (a
// 2-DOF arm's [a, b]); the remaining axes repeat the last value.
TEST(BadConfigs, TwoAxisSafetyListsAreAccepted) {
  harness::TempDir tmp;
  const auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("out"),
                               "--virtual", "--duration", "0.2", "--set", "slave.safety.velocity_limit=[20, 20]",
                               "--set", "slave.safety.align_speed=[2, 1]", "--set",
                               "slave.safety.workspace_min=[-3, -3]", "--set", "slave.safety.workspace_max=[3, 3]"},
                              60);
  EXPECT_NE(r.exit_code, 2) << r.output;
}

}  // namespace
