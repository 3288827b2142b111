// The experiment file: defaults, overrides, the network section, the session id, and errors that
// name the key (exit code 2 upstream).
#include "teleop/setup/experiment.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "temp_dir.hpp"
#include <unistd.h>

#include <filesystem>

#include "teleop/core/error.hpp"
#include "teleop/net/netem_spec.hpp"
#include "teleop/setup/dds.hpp"
#include "teleop/setup/parse.hpp"

namespace teleop::setup::experiment_test {  // this file's helpers: unity builds batch test files
namespace {

using testing::HasSubstr;

const std::string kScara = std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid.yaml";

std::string error_of(const std::vector<std::string>& overrides) {
  try {
    (void)load_experiment(kScara, overrides);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Experiment, LoadsTheScaraExampleWithDefaults) {
  const auto cfg = load_experiment(kScara, {});
  EXPECT_EQ(cfg.name, "scara_pid");
  EXPECT_DOUBLE_EQ(cfg.master.rate_hz, 1000.0);
  EXPECT_DOUBLE_EQ(cfg.slave.stale_timeout_ms, 50.0) << "default";
  EXPECT_FALSE(cfg.network.enabled) << "no network section: direct";
  EXPECT_EQ(cfg.dds.qos, dds::QosKind::Udp);
  EXPECT_EQ(cfg.dds.profile, DdsProfile::Localhost);
  EXPECT_EQ(cfg.dds.domain_id, -1) << "auto";
}

// The plant-dependent sections come out typed: the factories never see YAML.
TEST(Experiment, SectionsAreTyped) {
  const auto cfg = load_experiment(kScara, {"slave.environment={kind: wall, position_rad: [0.3]}"});
  EXPECT_EQ(cfg.setup, SetupKind::Scara);
  EXPECT_EQ(cfg.master.device.plant, PlantKind::Scara);
  EXPECT_EQ(cfg.slave.device.kind(), DeviceKind::Sim);
  ASSERT_TRUE(cfg.master.operator_hand.has_value());
  EXPECT_DOUBLE_EQ(cfg.master.operator_hand->reference.amplitude[1], 0.3);
  EXPECT_EQ(cfg.slave.environment.kind, EnvironmentKind::Wall);
  EXPECT_DOUBLE_EQ(std::get<plant::SpringDamperWallParams>(cfg.slave.environment.params).axes[0].position, 0.3);
  EXPECT_EQ(cfg.scheme.kind, SchemeKind::PidCoupling);
  const auto& pid = std::get<ScaraPidScheme>(cfg.scheme.params);
  EXPECT_TRUE(pid.feedforward);
  EXPECT_DOUBLE_EQ(pid.params.gains.link2.kd, 0.3);
  EXPECT_FALSE(cfg.slave.safety.effort_limit.has_value()) << "absent: the plant's default, set by node_params";
  const auto lim = load_experiment(kScara, {"slave.safety.effort_limit=[4, 5]"}).slave.safety.effort_limit;
  ASSERT_TRUE(lim.has_value());
  EXPECT_EQ(*lim, core::Vec3(4, 5, 5)) << "a shorter list repeats its last value";

  const auto mms = load_experiment(std::string(TELEOP_SOURCE_DIR) + "/examples/mms_sensor_fault.yaml", {});
  EXPECT_EQ(mms.setup, SetupKind::Mms);
  EXPECT_EQ(mms.master.device.plant, PlantKind::Phantom);
  const auto& model = std::get<MmsModel>(std::get<SimDevice>(mms.slave.device.device).model);
  EXPECT_FALSE(model.primary_faults.empty() && model.secondary_faults.empty());
}

// The real-time section: defaults a lab machine wants (SCHED_FIFO 80, memory locked, CPU wake-up
// latency request 0, loop not pinned), each settable per node.
TEST(Experiment, RealtimeSectionDefaultsAndOverrides) {
  const auto d = load_experiment(kScara, {});
  EXPECT_TRUE(d.master.rt.fifo);
  EXPECT_EQ(d.master.rt.priority, 80);
  EXPECT_TRUE(d.master.rt.lock_memory);
  EXPECT_EQ(d.master.rt.cpu_latency_us, 0);
  EXPECT_EQ(d.master.rt.cpu, -1);
  const auto c = load_experiment(kScara, {"slave.realtime={cpu_latency_us: -1, cpu: 1, priority: 70}"});
  EXPECT_EQ(c.slave.rt.cpu_latency_us, -1);
  EXPECT_EQ(c.slave.rt.cpu, 1);
  EXPECT_EQ(c.slave.rt.priority, 70);
  EXPECT_EQ(c.master.rt.cpu, -1) << "the other node keeps its defaults";
}

TEST(Experiment, OverridesApplyInOrder) {
  const auto cfg = load_experiment(kScara, {"experiment.duration_s=3", "experiment.duration_s=4", "slave.stale_timeout_ms=1000"});
  EXPECT_DOUBLE_EQ(cfg.duration_s, 4.0);
  EXPECT_DOUBLE_EQ(cfg.slave.stale_timeout_ms, 1000.0);
  EXPECT_DOUBLE_EQ(YAML::Load(cfg.resolved)["experiment"]["duration_s"].as<double>(), 4.0) << "resolved config records overrides";
}

TEST(Experiment, NetworkAsStringOrSchedule) {
  const auto a = load_experiment(kScara, {"network.m2s=delay 100ms", "network.s2m=delay 50ms loss 1%"});
  EXPECT_TRUE(a.network.enabled);
  ASSERT_EQ(a.network.m2s_words.size(), 1u);
  EXPECT_EQ(a.network.m2s_words[0].second, "delay 100ms");
  ASSERT_EQ(a.network.m2s.entries.size(), 1u) << "parsed once, in the config";
  EXPECT_EQ(a.network.m2s.entries[0].spec, net::parse_netem("delay 100ms"));
  EXPECT_DOUBLE_EQ(a.network.relay_base_latency_us, 100.0);
  const auto b = load_experiment(kScara, {"network.m2s=[{t_s: 0, netem: delay 0ms}, {t_s: 5, netem: delay 500ms}]"});
  ASSERT_EQ(b.network.m2s_words.size(), 2u);
  EXPECT_DOUBLE_EQ(b.network.m2s_words[1].first, 5.0);
  ASSERT_EQ(b.network.m2s.entries.size(), 2u);
  EXPECT_DOUBLE_EQ(b.network.m2s.entries[1].t_s, 5.0);
  EXPECT_EQ(b.network.s2m_words[0].second, "") << "an absent direction is direct";
}

TEST(Experiment, ErrorsNameFileLineAndKey) {
  test_support::TempDir dir;
  const std::string path = dir.file("bad.yaml", "experiment: {name: x, duration_s: 1}\nmaster:\n  rate_hz: -5\n");
  try {
    (void)load_experiment(path, {});
    FAIL() << "a negative rate must be refused";
  } catch (const core::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path + ":3: "), std::string::npos) << m;
    EXPECT_NE(m.find("master.rate_hz"), std::string::npos) << m;
  }
  try {
    (void)load_experiment(path, {"master.rate_hz=100", "slave.rat_hz=1"});
    FAIL() << "an unknown key must be refused";
  } catch (const core::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path + ": "), std::string::npos) << "an override's key has no line, but the file is named: " << m;
    EXPECT_NE(m.find("slave.rat_hz"), std::string::npos) << m;
  }
}

TEST(Experiment, NetemFlagsBecomeOverrides) {
  EXPECT_EQ(netem_overrides("", ""), std::vector<std::string>{});
  EXPECT_EQ(netem_overrides("delay 5ms", ""), std::vector<std::string>{"network.m2s=delay 5ms"});
  EXPECT_EQ(netem_overrides("", "loss 1%"), std::vector<std::string>{"network.s2m=loss 1%"});
}

TEST(Experiment, SessionIdIsDeterministicUnlessGiven) {
  const auto a = load_experiment(kScara, {});
  const auto b = load_experiment(kScara, {});
  EXPECT_NE(a.session_id, 0u);
  EXPECT_EQ(a.session_id, b.session_id) << "two nodes started by hand from one file agree";
  const auto c = load_experiment(kScara, {"experiment.seed=2"});
  EXPECT_NE(a.session_id, c.session_id);
  const auto d = load_experiment(kScara, {"experiment.session_id=12345"});
  EXPECT_EQ(d.session_id, 12345u);
  EXPECT_EQ(effective_domain(d), 1u + 12345u % 229u);
  EXPECT_EQ(effective_domain(load_experiment(kScara, {"dds.domain_id=7"})), 7u);
}

TEST(Experiment, ErrorsNameTheKey) {
  EXPECT_THAT(error_of({"master.rat_hz=100"}), HasSubstr("master.rat_hz"));
  EXPECT_THAT(error_of({"master.rate_hz=fast"}), HasSubstr("master.rate_hz"));
  EXPECT_THAT(error_of({"experiment.duration_s=-1"}), HasSubstr("experiment.duration_s"));
  EXPECT_THAT(error_of({"network.m2s=delay soon"}), HasSubstr("network.m2s"));
  EXPECT_THAT(error_of({"dds.profile=peers"}), HasSubstr("dds.peers"));
  EXPECT_THAT(error_of({"scheme.gains.link1.kp=-1"}), HasSubstr("scheme.gains.link1.kp"));
  EXPECT_THAT(error_of({"slave.device.plant=robot"}), HasSubstr("slave.device.plant"));
}

}  // namespace
}  // namespace teleop::setup::experiment_test

namespace teleop::setup::experiment_test {
namespace {

// A file named in the config is found relative to the config file from any working directory;
// one given with --set relative to the working directory, as on any command line.
TEST(Experiment, PathsInTheFileAreRelativeToItAndOverridesToTheWorkingDirectory) {
  const teleop::test_support::TempDir tmp("paths");
  const std::filesystem::path& dir = tmp.path;
  const std::filesystem::path ex = std::filesystem::path(TELEOP_SOURCE_DIR) / "examples";
  std::filesystem::create_directories(dir / "cfg");
  std::filesystem::copy_file(ex / "mms_passivity.yaml", dir / "cfg/exp.yaml");
  std::filesystem::copy_file(ex / "mms_contact_trace.csv", dir / "cfg/mms_contact_trace.csv");
  std::filesystem::copy_file(ex / "mms_contact_trace.csv", dir / "other.csv");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);  // not the config's directory
  std::string from_file, from_set, err;
  try {
    const auto a = load_experiment("cfg/exp.yaml", {});
    from_file = YAML::Load(a.resolved)["master"]["operator"]["trace"].as<std::string>();
    const auto b = load_experiment("cfg/exp.yaml", {"master.operator.trace=other.csv"});
    from_set = YAML::Load(b.resolved)["master"]["operator"]["trace"].as<std::string>();
  } catch (const std::exception& e) {
    err = e.what();
  }
  std::filesystem::current_path(cwd);
  EXPECT_EQ(err, "");
  EXPECT_EQ(from_file, (dir / "cfg/mms_contact_trace.csv").string());
  EXPECT_EQ(from_set, (dir / "other.csv").string());
}

TEST(Experiment, InlineModeUsesTheDirectPartitions) {
  const auto cfg = load_experiment(kScara, {"network.m2s=delay 20ms", "network.mode=inline"});
  EXPECT_EQ(cfg.network.mode, NetworkMode::Inline);
  const auto p = partitions_for(cfg);
  EXPECT_EQ(p.m2s_tx, p.m2s_rx) << "no relay between tx and rx";
  EXPECT_EQ(p.s2m_tx, p.s2m_rx);
  EXPECT_THAT(error_of({"network.m2s=delay 1ms", "network.mode=inlined"}),
              testing::AllOf(HasSubstr("network.mode"), HasSubstr("inline")));
}

TEST(Experiment, PhaseLockKeys) {
  EXPECT_FALSE(load_experiment(kScara, {}).dds.phase_lock) << "default off";
  const auto cfg = load_experiment(kScara, {"dds.phase_lock=true", "dds.phase_lock_spin_us=150"});
  EXPECT_TRUE(cfg.dds.phase_lock);
  EXPECT_DOUBLE_EQ(cfg.dds.phase_lock_spin_us, 150.0);
  EXPECT_THAT(error_of({"dds.phase_lock_spin_us=5000"}), HasSubstr("dds.phase_lock_spin_us"));
}

// ConfigDraft: a sweep point's copy takes its overrides; the base it was copied from does not.
TEST(ConfigDraft, CopiesAreDeepAndParseLikeLoadExperiment) {
  const YAML::Node root = YAML::Load("experiment: {name: d, duration_s: 3}\n");
  const ConfigDraft base = make_draft(root);
  ConfigDraft point = base;
  point.apply_override("experiment.duration_s=7");
  EXPECT_EQ(point.parse().duration_s, 7.0);
  EXPECT_EQ(base.parse().duration_s, 3.0);
  EXPECT_EQ(root["experiment"]["duration_s"].as<double>(), 3.0);  // make_draft copied the tree
  ConfigDraft moved = std::move(point);
  EXPECT_EQ(moved.parse().duration_s, 7.0);
  ConfigDraft bad = base;
  bad.apply_override("experiment.duration_s=-1");
  try {
    (void)bad.parse();
    ADD_FAILURE() << "a negative duration parsed";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("experiment.duration_s"));
  }
}

}  // namespace
}  // namespace teleop::setup::experiment_test
