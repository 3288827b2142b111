// metrics::explain on a hand-made run directory: the rejected share and its causes (checked by
// hand below), the faults of a node that died (from its log's state column), how the run ended,
// the netem words and the real duration.
#include "teleop/metrics/explain.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <string>

#include "node_log.hpp"
#include "temp_dir.hpp"
#include "teleop/node/node.hpp"
#include "teleop/setup/experiment.hpp"

namespace teleop::metrics {
namespace {

using nlohmann::json;
using testing::HasSubstr;

// A log of `rows` cycles at 1 kHz, engaged from row 10, safe from row `safe_from` on.
void write_log(const std::string& path, int rows, int safe_from) {
  test_support::write_node_log(path, rows, [&](int r, const test_support::CellSetter& set) {
    set("t_s", r * 1e-3);
    set("t_mono_s", r * 1e-3);
    set("state", r < 10 ? 1 : (r < safe_from ? 2 : 4));
  });
}

setup::ExperimentConfig config(const std::vector<std::string>& sets) {
  return setup::load_experiment(std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid.yaml", sets);
}

TEST(Explain, RejectedShareAndCausesByHand) {
  teleop::test_support::TempDir d("explain");
  write_log(d.str("master.csv"), 100, 1000);
  write_log(d.str("slave.csv"), 100, 1000);
  // The slave received 5000 m2s samples: 902 accepted, 4098 old_sequence -> share 4098/5000 = 0.8196.
  std::ofstream(d.str("slave.json")) << R"({"accepted": 902, "rejected": {"old_sequence": 4098, "too_old": 0},
    "one_way_all_ms": {"p50": 100.0, "p99": 120.0, "max": 130.0, "n": 5000}, "faults": []})";
  std::ofstream(d.str("master.json")) << R"({"accepted": 1000, "rejected": {}, "faults": []})";
  json m = {{"faults", json::array()}};
  explain(m, d.str(), config({"network.m2s=delay 100ms 10ms 25% distribution normal"}), RunEnd{});
  EXPECT_EQ(m["completed"], true);
  EXPECT_EQ(m["ended"]["how"], "completed");
  EXPECT_EQ(m["arrivals"]["m2s"]["arrivals"], 5000.0);
  EXPECT_NEAR(m["arrivals"]["m2s"]["rejected_share"].get<double>(), 0.8196, 1e-12);
  EXPECT_EQ(m["arrivals"]["m2s"]["rejected_by_cause"], json({{"old_sequence", 4098}}));
  EXPECT_EQ(m["arrivals"]["s2m"]["rejected_share"], 0.0);
  EXPECT_EQ(m["one_way_ms_all"]["m2s"]["p50"], 100.0);
  EXPECT_EQ(m["netem_words"]["m2s"], "delay 100ms 10ms 25% distribution normal");
  EXPECT_EQ(m["netem_words"]["s2m"], "");
  EXPECT_EQ(m["security"], false);
  EXPECT_NEAR(m["run_s"].get<double>(), 0.1, 1e-9);  // 100 rows at 1 ms
}

TEST(Explain, DeadNodeFaultsComeFromItsLog) {
  teleop::test_support::TempDir d("explain");
  write_log(d.str("master.csv"), 200, 150);  // engaged -> safe at row 150 (t = 0.15 s)
  write_log(d.str("slave.csv"), 120, 1000);
  std::ofstream(d.str("slave.json")) << R"({"accepted": 1, "rejected": {}, "faults": []})";
  // master.json missing: the master died.
  RunEnd end;
  end.how = EndHow::ProcessDied;
  end.detail = "teleop-master killed by signal 9 (SIGKILL) at 0.20 s";
  end.processes.push_back({"master", -1, SIGKILL, 0.2});
  json m = {{"faults", json::array()}};
  explain(m, d.str(), config({}), end);
  EXPECT_EQ(m["completed"], false);
  EXPECT_EQ(m["ended"]["how"], "process_died");
  EXPECT_EQ(m["ended"]["processes"][0]["signal_name"], "SIGKILL");
  ASSERT_EQ(m["faults"].size(), 1u) << m["faults"].dump();
  EXPECT_EQ(m["faults"][0]["node"], "master");
  EXPECT_NEAR(m["faults"][0]["t_s"].get<double>(), 0.150, 1e-9);
  EXPECT_THAT(m["faults"][0]["cause"].get<std::string>(), HasSubstr("engaged->safe"));
}

TEST(Explain, ScheduleWordsAreJoined) {
  const auto cfg = config({"network.m2s=[{t_s: 0, netem: \"delay 0ms\"}, {t_s: 10, netem: \"delay 500ms\"}]"});
  EXPECT_EQ(netem_words(cfg, true), "t=0s: delay 0ms; t=10s: delay 500ms");
}

TEST(Explain, SignalNames) {
  EXPECT_EQ(signal_name(SIGKILL), "SIGKILL");
  EXPECT_EQ(signal_name(SIGINT), "SIGINT");
}

}  // namespace
}  // namespace teleop::metrics
