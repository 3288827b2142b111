// plan_sweep: grid expansion order, list mode, templated named axes, common overrides, and bad
// input failing with a ConfigError that names the axis. run_sweep on a tiny virtual sweep: summary
// rows and resume without redoing finished points. --shard parsing and partition, shards sharing one
// directory, and --merge (missing/failed points, summary.csv identical to one machine's).
#include "teleop/runner/sweep.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "temp_dir.hpp"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "teleop/core/error.hpp"

namespace teleop::runner {
namespace {

namespace fs = std::filesystem;
using testing::ElementsAre;
using testing::HasSubstr;

// A scratch directory with a sweep file whose base is the repository's SCARA example.
struct TmpDir : teleop::test_support::TempDir {
  TmpDir() : TempDir("sweep") {}
  std::string sweep(const std::string& body) const {
    return file("sweep.yaml", "base: " + std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid.yaml\n" + body);
  }
};

std::string config_error(const std::string& path) {
  try {
    (void)plan_sweep(path);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PlanSweep, GridExpandsWithTheLastAxisFastest) {
  TmpDir d;
  const auto plan = plan_sweep(d.sweep(R"(
set: {experiment.duration_s: 2}
axes:
  - key: scheme.gains.link1.kp
    values: [2, 5]
  - key: master.operator.frequency_hz
    values: [0.25, 0.5, 1]
)"));
  ASSERT_EQ(plan.axes.size(), 2u);
  EXPECT_EQ(plan.axes[0].name, "scheme.gains.link1.kp") << "a key axis is named after its key";
  ASSERT_EQ(plan.points.size(), 6u);
  std::vector<std::string> seen;
  for (const auto& pt : plan.points) seen.push_back(pt.values[0] + "/" + pt.values[1]);
  EXPECT_THAT(seen, ElementsAre("2/0.25", "2/0.5", "2/1", "5/0.25", "5/0.5", "5/1"));
  EXPECT_EQ(plan.points[0].id, "p0000");
  EXPECT_EQ(plan.points[5].id, "p0005");
  EXPECT_EQ(plan.points[4].index, 4u);
  EXPECT_THAT(plan.points[4].overrides, ElementsAre("scheme.gains.link1.kp=5", "master.operator.frequency_hz=0.5"));
  EXPECT_THAT(plan.common_overrides, ElementsAre("experiment.duration_s=2"));
  EXPECT_NE(plan.base_path.find("scara_pid.yaml"), std::string::npos);
}

TEST(PlanSweep, NamedAxisWritesItsTemplatedKeys) {
  TmpDir d;
  const auto plan = plan_sweep(d.sweep(R"(
axes:
  - name: one_way_delay_ms
    values: [0, 250]
    set: {network.m2s: "delay {}ms", network.s2m: "delay {}ms loss 1%"}
)"));
  ASSERT_EQ(plan.points.size(), 2u);
  EXPECT_EQ(plan.axes[0].name, "one_way_delay_ms");
  EXPECT_THAT(plan.points[1].values, ElementsAre("250"));
  EXPECT_THAT(plan.points[1].overrides, ElementsAre("network.m2s=delay 250ms", "network.s2m=delay 250ms loss 1%"));
}

TEST(PlanSweep, ListModeTakesExplicitPointsInOrder) {
  TmpDir d;
  const auto plan = plan_sweep(d.sweep(R"(
mode: list
axes:
  - name: delay_ms
    values: [0]          # the list's values come from points; this only declares the axis
    set: {network.m2s: "delay {}ms"}
  - key: scheme.gains.link1.kp
    values: [5]
points:
  - {delay_ms: 100, scheme.gains.link1.kp: 4}
  - {delay_ms: 0, scheme.gains.link1.kp: 6}
  - {delay_ms: 500, scheme.gains.link1.kp: 4}
)"));
  ASSERT_EQ(plan.points.size(), 3u);
  EXPECT_THAT(plan.points[0].values, ElementsAre("100", "4"));
  EXPECT_THAT(plan.points[1].values, ElementsAre("0", "6"));
  EXPECT_THAT(plan.points[2].overrides, ElementsAre("network.m2s=delay 500ms", "scheme.gains.link1.kp=4"));
}

TEST(PlanSweep, ListPointMissingAnAxisNamesIt) {
  TmpDir d;
  const auto msg = config_error(d.sweep(R"(
mode: list
axes:
  - key: scheme.gains.link1.kp
    values: [5]
points:
  - {scheme.gains.link1.kp: 4}
  - {}
)"));
  EXPECT_THAT(msg, HasSubstr("points[1]"));
  EXPECT_THAT(msg, HasSubstr("scheme.gains.link1.kp"));
}

TEST(PlanSweep, AxisNamingAnUnknownKeyNamesTheAxis) {
  TmpDir d;
  const auto msg = config_error(d.sweep(R"(
axes:
  - key: master.rat_hz
    values: [100, 200]
)"));
  EXPECT_THAT(msg, HasSubstr("axis 'master.rat_hz'"));
  // Through a named axis: the message names the axis, not only the key.
  const auto msg2 = config_error(d.sweep(R"(
axes:
  - name: gain_sweep
    values: [1, 2]
    set: {scheme.gains.link9.kp: "{}"}
)"));
  EXPECT_THAT(msg2, HasSubstr("axis 'gain_sweep'"));
}

TEST(PlanSweep, EmptyAxisNamesTheAxis) {
  TmpDir d;
  const auto msg = config_error(d.sweep(R"(
axes:
  - key: scheme.gains.link1.kp
    values: []
)"));
  EXPECT_THAT(msg, HasSubstr("axis 'scheme.gains.link1.kp'"));
  EXPECT_THAT(msg, HasSubstr("empty"));
}

TEST(PlanSweep, NonNumericValueForANumericKeyNamesTheAxis) {
  TmpDir d;
  const auto msg = config_error(d.sweep(R"(
axes:
  - key: scheme.gains.link1.kp
    values: [2, fast]
)"));
  EXPECT_THAT(msg, HasSubstr("axis 'scheme.gains.link1.kp'"));
  EXPECT_THAT(msg, HasSubstr("p0001")) << "and the point";
  const auto msg2 = config_error(d.sweep(R"(
axes:
  - name: delay
    values: [10, soon]
    set: {network.m2s: "delay {}ms"}
)"));
  EXPECT_THAT(msg2, HasSubstr("axis 'delay'"));
}

TEST(PlanSweep, StructuralErrors) {
  TmpDir d;
  EXPECT_THAT(config_error(d.sweep("axes: []\n")), HasSubstr("axes"));
  EXPECT_THAT(config_error(d.sweep("axes:\n  - values: [1]\n")), HasSubstr("axes[0]"));
  EXPECT_THAT(config_error(d.sweep("mode: zigzag\naxes:\n  - {key: seed, values: [1]}\n")), HasSubstr("mode"));
  EXPECT_THAT(config_error(d.sweep("axes:\n  - {key: experiment.seed, values: [1]}\nbogus: 1\n")), HasSubstr("bogus"));
  const std::string nobase = (d.path / "nobase.yaml").string();
  std::ofstream(nobase) << "axes:\n  - {key: experiment.seed, values: [1]}\n";
  EXPECT_THAT(config_error(nobase), HasSubstr("base"));
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(RunSweep, WritesOneSummaryRowPerPointAndResumesWithoutRedoing) {
  TmpDir d;
  const auto path = d.sweep(R"(
set: {experiment.duration_s: 0.5}
axes:
  - name: delay_ms
    values: [0, 20, 40]
    set: {network.m2s: "delay {}ms", network.s2m: "delay {}ms"}
)");
  SweepRequest rq;
  rq.sweep_path = path;
  rq.out_dir = (d.path / "out").string();
  rq.jobs = 2;
  rq.quiet = true;
  std::atomic<bool> stop{false};
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  const std::string summary = slurp(d.path / "out/summary.csv");
  std::vector<std::string> lines;
  std::stringstream ss(summary);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 4u) << summary;
  EXPECT_THAT(lines[0], testing::StartsWith("point,status,delay_ms,scheme,tracking_rms"));
  EXPECT_THAT(lines[2], testing::StartsWith("p0001,done,20,pid_coupling,"));
  for (const char* p : {"p0000", "p0001", "p0002"}) EXPECT_TRUE(fs::exists(d.path / "out" / p / "metrics.json")) << p;

  // A partial point (no metrics.json) is redone; finished ones are left alone.
  const auto t_before = fs::last_write_time(d.path / "out/p0000/metrics.json");
  fs::remove(d.path / "out/p0002/metrics.json");
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  EXPECT_EQ(fs::last_write_time(d.path / "out/p0000/metrics.json"), t_before);
  EXPECT_TRUE(fs::exists(d.path / "out/p0002/metrics.json"));
}

TEST(RunSweep, AStopBeforeStartRunsNothingAndSaysInterrupted) {
  TmpDir d;
  const auto path = d.sweep("set: {experiment.duration_s: 0.5}\naxes:\n  - {key: experiment.seed, values: [1, 2]}\n");
  SweepRequest rq;
  rq.sweep_path = path;
  rq.out_dir = (d.path / "out").string();
  rq.jobs = 1;
  rq.quiet = true;
  std::atomic<bool> stop{true};
  EXPECT_EQ(run_sweep(rq, &stop), 1);
  EXPECT_FALSE(fs::exists(d.path / "out/p0000/metrics.json"));
  EXPECT_THAT(slurp(d.path / "out/summary.csv"), HasSubstr("p0001,pending"));
}

std::string shard_error(const std::string& text) {
  try {
    (void)parse_shard(text);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ParseShard, AcceptsIndexBelowCount) {
  const auto a = parse_shard("0/1");
  EXPECT_EQ(a.index, 0u);
  EXPECT_EQ(a.count, 1u);
  const auto b = parse_shard("3/4");
  EXPECT_EQ(b.index, 3u);
  EXPECT_EQ(b.count, 4u);
}

TEST(ParseShard, BadInputNamesTheFlagAndTheValue) {
  for (const char* bad : {"0/0", "3/2", "2/2", "two/4", "1/", "/4", "-1/4", "1/4/2", "4", "", "1.5/4", "0/1000000"}) {
    const std::string msg = shard_error(bad);
    EXPECT_THAT(msg, HasSubstr("--shard '" + std::string(bad) + "'")) << bad;
    EXPECT_THAT(msg, HasSubstr("0 <= I < N")) << bad;
  }
  EXPECT_THAT(shard_error("3/2"), HasSubstr("below the count"));
  EXPECT_THAT(shard_error("0/0"), HasSubstr("at least 1"));
}

TEST(ShardPointIds, ShardsPartitionThePlanInPlanOrder) {
  TmpDir d;
  const auto plan = plan_sweep(d.sweep("axes:\n  - {key: experiment.seed, values: [1, 2, 3, 4, 5, 6, 7]}\n"));
  EXPECT_THAT(shard_point_ids(plan, {0, 3}), ElementsAre("p0000", "p0003", "p0006"));
  EXPECT_THAT(shard_point_ids(plan, {1, 3}), ElementsAre("p0001", "p0004"));
  EXPECT_THAT(shard_point_ids(plan, {2, 3}), ElementsAre("p0002", "p0005"));
  EXPECT_THAT(shard_point_ids(plan, {0, 1}).size(), 7u);
  // More shards than points: the extra shards are empty, the others hold one point each.
  std::size_t total = 0;
  for (std::size_t i = 0; i < 10; ++i) total += shard_point_ids(plan, {i, 10}).size();
  EXPECT_EQ(total, 7u);
  EXPECT_TRUE(shard_point_ids(plan, {8, 10}).empty());
}

const char* kThreeDelays = R"(
set: {experiment.duration_s: 0.5}
axes:
  - name: delay_ms
    values: [0, 20, 40]
    set: {network.m2s: "delay {}ms", network.s2m: "delay {}ms"}
)";

SweepRequest request(const std::string& sweep, const fs::path& out) {
  SweepRequest rq;
  rq.sweep_path = sweep;
  rq.out_dir = out.string();
  rq.jobs = 1;
  rq.quiet = true;
  return rq;
}

TEST(RunSweep, ShardsInOneDirectoryThenMergeGiveTheOneMachineSummary) {
  TmpDir d;
  const auto path = d.sweep(kThreeDelays);
  std::atomic<bool> stop{false};
  ASSERT_EQ(run_sweep(request(path, d.path / "one"), &stop), 0);

  auto rq = request(path, d.path / "pool");
  rq.shard = SweepShard{1, 2};
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  EXPECT_TRUE(fs::exists(d.path / "pool/p0001/metrics.json"));
  EXPECT_FALSE(fs::exists(d.path / "pool/p0000")) << "shard 1/2 runs only the odd points";
  EXPECT_FALSE(fs::exists(d.path / "pool/summary.csv")) << "shards leave summary.csv to --merge";

  auto mq = request(path, d.path / "pool");
  mq.merge = true;
  const auto partial = merge_sweep(mq);
  EXPECT_THAT(partial.missing, ElementsAre("p0000", "p0002"));
  EXPECT_THAT(partial.done, ElementsAre("p0001"));
  EXPECT_EQ(run_sweep(mq, &stop), 1) << "an incomplete merge exits 1";
  EXPECT_THAT(slurp(d.path / "pool/summary.csv"), HasSubstr("p0000,pending"));

  rq.shard = SweepShard{0, 2};
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  EXPECT_EQ(run_sweep(mq, &stop), 0);
  EXPECT_EQ(slurp(d.path / "pool/summary.csv"), slurp(d.path / "one/summary.csv"));
  // Only whole points are published: no working directories remain.
  for (const auto& e : fs::directory_iterator(d.path / "pool")) {
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  }
}

TEST(RunSweep, AShardRerunKeepsFinishedPointsAndClearsItsOwnLeftoversOnly) {
  TmpDir d;
  const auto path = d.sweep(kThreeDelays);
  std::atomic<bool> stop{false};
  auto rq = request(path, d.path / "out");
  rq.shard = SweepShard{0, 2};
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  const auto t0 = fs::last_write_time(d.path / "out/p0000/metrics.json");
  // A killed run left p0002 half-written and a working directory; shard 1 is "running" p0001.
  fs::remove(d.path / "out/p0002/metrics.json");
  fs::create_directories(d.path / "out/.p0002.tmp-deadhost.1");
  fs::create_directories(d.path / "out/.p0001.tmp-otherhost.7");
  ASSERT_EQ(run_sweep(rq, &stop), 0);
  EXPECT_EQ(fs::last_write_time(d.path / "out/p0000/metrics.json"), t0) << "a finished point is not redone";
  EXPECT_TRUE(fs::exists(d.path / "out/p0002/metrics.json"));
  EXPECT_FALSE(fs::exists(d.path / "out/.p0002.tmp-deadhost.1"));
  EXPECT_TRUE(fs::exists(d.path / "out/.p0001.tmp-otherhost.7")) << "another shard's working directory is left alone";
}

TEST(RunSweep, MergeListsFailedPointsAndRefusesAnotherSweepsDirectory) {
  TmpDir d;
  const auto path = d.sweep(kThreeDelays);
  std::atomic<bool> stop{false};
  ASSERT_EQ(run_sweep(request(path, d.path / "out"), &stop), 0);
  fs::remove(d.path / "out/p0001/metrics.json");
  std::ofstream(d.path / "out/p0001/FAILED") << "slave exited with 1\n";
  auto mq = request(path, d.path / "out");
  mq.merge = true;
  const auto r = merge_sweep(mq);
  EXPECT_THAT(r.failed, ElementsAre("p0001"));
  EXPECT_TRUE(r.missing.empty());
  EXPECT_THAT(slurp(d.path / "out/summary.csv"), HasSubstr("p0001,failed"));

  const auto other = d.file("other.yaml", "base: " + std::string(TELEOP_SOURCE_DIR) +
                                              "/examples/scara_pid.yaml\naxes:\n  - {key: experiment.seed, values: [1]}\n");
  auto oq = request(other, d.path / "out");
  oq.merge = true;
  EXPECT_THROW((void)merge_sweep(oq), core::ConfigError);
  oq.merge = false;
  oq.shard = SweepShard{0, 1};
  EXPECT_THROW((void)run_sweep(oq, &stop), core::ConfigError);
  auto both = request(path, d.path / "out");
  both.merge = true;
  both.shard = SweepShard{0, 1};
  EXPECT_THROW((void)run_sweep(both, &stop), core::ConfigError);
}

}  // namespace
}  // namespace teleop::runner
