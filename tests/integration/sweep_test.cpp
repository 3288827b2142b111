// `teleop sweep` as a user runs it: the example delay sweep (reduced), summary.csv, SIGINT and
// resume without touching finished points, `teleop report` on the sweep, and bad axes -> exit 2.
// Shards run at once into one directory, then --merge: the one-machine summary.csv, byte for byte.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <iostream>
#include <map>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;
namespace fs = std::filesystem;

namespace sweep_test {  // this file's helpers: unity builds batch test files

namespace {

/// The example sweep with its base made absolute, the first `n` delays and `duration_s`.
std::string reduced_example(const harness::TempDir& tmp, std::size_t n, double duration_s, const std::string& name) {
  YAML::Node s = YAML::LoadFile(src("examples/sweep_scara_delay.yaml"));
  s["base"] = src("examples/" + s["base"].as<std::string>());
  s["set"]["experiment.duration_s"] = duration_s;
  YAML::Node vals = s["axes"][0]["values"];
  YAML::Node keep(YAML::NodeType::Sequence);
  for (std::size_t i = 0; i < n && i < vals.size(); ++i) keep.push_back(vals[i]);
  s["axes"][0]["values"] = keep;
  const std::string path = tmp.str(name);
  YAML::Emitter em;
  em << s;
  std::ofstream(path) << em.c_str() << "\n";
  return path;
}

/// A sweep of `n` short points (delays 0..n-1 ms x 10) on the SCARA base.
std::string many_points(const harness::TempDir& tmp, int n, double duration_s) {
  const std::string path = tmp.str("many.yaml");
  std::ofstream f(path);
  f << "base: " << src("examples/scara_pid.yaml") << "\nset: {experiment.duration_s: " << duration_s
    << ", master.stale_timeout_ms: 1000, slave.stale_timeout_ms: 1000}\naxes:\n  - name: delay_ms\n    values: [";
  for (int i = 0; i < n; ++i) f << (i ? ", " : "") << i * 10;
  f << "]\n    set: {network.m2s: \"delay {}ms\", network.s2m: \"delay {}ms\"}\n";
  return path;
}

/// summary.csv as rows of cells (RFC 4180 quoting), header first.
std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> row(1);
    bool q = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (q) {
        if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') row.back() += '"', ++i;
        else if (c == '"') q = false;
        else row.back() += c;
      } else if (c == '"') {
        q = true;
      } else if (c == ',') {
        row.emplace_back();
      } else {
        row.back() += c;
      }
    }
    rows.push_back(row);
  }
  return rows;
}

int col(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

std::size_t count_metrics(const std::string& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) n += fs::exists(e.path() / "metrics.json") ? 1 : 0;
  return n;
}

/// Every row's status agrees with its directory: done <=> metrics.json, no half-written point.
void expect_consistent(const std::string& out, std::size_t points) {
  const auto rows = read_csv(out + "/summary.csv");
  ASSERT_EQ(rows.size(), points + 1) << harness::slurp(out + "/summary.csv");
  const int st = col(rows[0], "status"), rms = col(rows[0], "tracking_rms");
  ASSERT_GE(st, 0);
  ASSERT_GE(rms, 0);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    ASSERT_EQ(r.size(), rows[0].size()) << "row " << i;
    const bool has = fs::exists(out + "/" + r[0] + "/metrics.json");
    if (r[st] == "done") {
      EXPECT_TRUE(has) << r[0];
      EXPECT_FALSE(r[rms].empty()) << r[0];
    } else {
      EXPECT_EQ(r[st], "pending") << r[0] << ": an interrupted point is pending, not failed";
      EXPECT_FALSE(has) << r[0];
      EXPECT_TRUE(r[rms].empty()) << r[0];
    }
  }
}

}  // namespace

TEST(Sweep, ReducedExampleWritesSummaryAndReportShowsTheTrend) {
  harness::TempDir tmp;
  const auto sweep = reduced_example(tmp, 4, 10, "sweep.yaml");
  const auto out = tmp.str("out");
  const auto r = harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--jobs", "2"}, 300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("4 points"));
  const auto rows = read_csv(out + "/summary.csv");
  ASSERT_EQ(rows.size(), 5u) << harness::slurp(out + "/summary.csv");
  const auto& h = rows[0];
  for (const char* c : {"point", "status", "one_way_delay_ms", "scheme", "tracking_rms", "tracking_max", "rtt_p50_ms",
                        "one_way_m2s_p50_ms", "loss_m2s", "stable", "stability_reason", "dir"}) {
    EXPECT_GE(col(h, c), 0) << "summary.csv lacks column " << c;
  }
  EXPECT_EQ(col(h, "one_way_delay_ms"), 2) << "the swept keys come first, after point and status";
  const std::vector<std::string> delays = {"0", "100", "250", "500"};
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    ASSERT_EQ(row.size(), h.size());
    EXPECT_EQ(row[static_cast<std::size_t>(col(h, "status"))], "done");
    EXPECT_EQ(row[2], delays[i - 1]);
    EXPECT_EQ(row[static_cast<std::size_t>(col(h, "scheme"))], "pid_coupling");
    // The measured one-way delay follows the axis (plus about one cycle).
    const double ow = std::stod(row[static_cast<std::size_t>(col(h, "one_way_m2s_p50_ms"))]);
    EXPECT_NEAR(ow, std::stod(delays[i - 1]) + 1.0, 1.0);
    const auto m = harness::read_json(out + "/" + row[0] + "/metrics.json");
    EXPECT_DOUBLE_EQ(m["duration_s"].get<double>(), 10.0);
  }

  const auto rep = harness::run({bin("teleop"), "report", out}, 300);
  ASSERT_EQ(rep.exit_code, 0) << rep.output;
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(out)) pngs += e.path().extension() == ".png" ? 1 : 0;
  EXPECT_GE(pngs, 1u) << rep.output;
  const std::string md = harness::slurp(out + "/report.md");
  EXPECT_THAT(md, HasSubstr("## Trend"));
  // 0 ... 0.5 s one way at 0.25 Hz operator motion: the error grows with the delay.
  EXPECT_THAT(md, HasSubstr("Tracking error grows with one_way_delay_ms")) << md;
}

TEST(Sweep, SigintKeepsFinishedPointsAndTheRerunCompletesWithoutRedoingThem) {
  harness::TempDir tmp;
  // SIGINT goes once 3 points are done (the sweep is known to be running). The plan must outlast
  // the signal's way in: if every point was done before it landed (the test process held up by the
  // host between seeing 3 done and the kill), the precondition failed, not the sweep: re-plan with
  // 4x the points, at most twice (60, 240, 960 points).
  int points = 60;
  std::string sweep, out, log1;
  int rc = -1;
  for (int plan = 0;; ++plan) {
    sweep = many_points(tmp, points, 10);
    out = tmp.str("out" + std::to_string(plan));
    const std::string log = tmp.str("log" + std::to_string(plan));
    const pid_t pid = harness::start({bin("teleop"), "sweep", sweep, "--out", out, "--jobs", "2"}, log);
    ASSERT_GT(pid, 0);
    const bool started = harness::wait_until([&] { return count_metrics(out) >= 3; }, 120);
    ASSERT_TRUE(started) << "no 3 points done within 120 s\n" << harness::slurp(log);
    ASSERT_EQ(kill(pid, SIGINT), 0);
    rc = harness::wait_for(pid, 120);
    log1 = harness::slurp(log);
    const bool outran = rc == 0 && count_metrics(out) == static_cast<std::size_t>(points);
    if (!outran) break;
    std::cout << "[ re-plan  ] all " << points << " points were done before SIGINT landed: " << 4 * points << " points\n";
    ASSERT_LT(plan, 2) << "the sweep outran SIGINT three times";
    points *= 4;
  }
  EXPECT_EQ(rc, 1) << "interrupted: exit 1 (ran, not complete)\n" << log1;
  EXPECT_THAT(log1, HasSubstr("interrupted"));
  const std::size_t finished = count_metrics(out);
  ASSERT_GE(finished, 3u);
  ASSERT_LT(finished, static_cast<std::size_t>(points));
  expect_consistent(out, static_cast<std::size_t>(points));

  std::map<std::string, std::pair<fs::file_time_type, std::string>> before;
  for (const auto& e : fs::directory_iterator(out)) {
    const auto mj = e.path() / "metrics.json";
    if (fs::exists(mj)) before[e.path().filename().string()] = {fs::last_write_time(mj), harness::slurp(mj.string())};
  }

  const auto r2 = harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--jobs", "2"}, 600);
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_THAT(r2.output, HasSubstr(std::to_string(before.size()) + " already done"));
  EXPECT_EQ(count_metrics(out), static_cast<std::size_t>(points));
  for (const auto& [id, tc] : before) {
    const auto mj = out + "/" + id + "/metrics.json";
    EXPECT_EQ(fs::last_write_time(mj), tc.first) << id << " was redone";
    EXPECT_EQ(harness::slurp(mj), tc.second) << id;
  }
  expect_consistent(out, static_cast<std::size_t>(points));
  const auto rows = read_csv(out + "/summary.csv");
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i][1], "done") << rows[i][0];
}

TEST(Sweep, ConcurrentShardsThenMergeEqualTheOneMachineSweep) {
  harness::TempDir tmp;
  const auto sweep = reduced_example(tmp, 5, 3, "sweep.yaml");
  const auto one = harness::run({bin("teleop"), "sweep", sweep, "--out", tmp.str("one"), "--jobs", "1"}, 300);
  ASSERT_EQ(one.exit_code, 0) << one.output;

  const auto out = tmp.str("shared");
  std::vector<pid_t> pids;
  for (int i = 0; i < 3; ++i) {
    pids.push_back(harness::start({bin("teleop"), "sweep", sweep, "--out", out, "--jobs", "1", "--shard",
                                   std::to_string(i) + "/3"},
                                  tmp.str("shard" + std::to_string(i) + ".log")));
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(harness::wait_for(pids[i], 300), 0) << harness::slurp(tmp.str("shard" + std::to_string(i) + ".log"));
  }
  EXPECT_THAT(harness::slurp(tmp.str("shard0.log")), HasSubstr("sweep shard 0/3: 2 of 5 points"));
  EXPECT_FALSE(fs::exists(out + "/summary.csv"));
  const auto m = harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--merge"}, 60);
  ASSERT_EQ(m.exit_code, 0) << m.output;
  EXPECT_THAT(m.output, HasSubstr("5 done, 0 failed, 0 missing"));
  EXPECT_EQ(harness::slurp(out + "/summary.csv"), harness::slurp(tmp.str("one/summary.csv")));

  // Remove two points: the merge names them and exits 1.
  fs::remove_all(out + "/p0001");
  fs::remove_all(out + "/p0004");
  const auto bad = harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--merge"}, 60);
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_THAT(bad.output, HasSubstr("missing (not run or not finished; rerun their shards): p0001 p0004"));
}

TEST(Sweep, BadShardExitsTwoNamingTheFlag) {
  harness::TempDir tmp;
  for (const char* s : {"0/0", "3/2", "text"}) {
    const auto r = harness::run({bin("teleop"), "sweep", src("examples/sweep_scara_delay.yaml"), "--out", tmp.str("out"),
                                 "--shard", s},
                                60);
    EXPECT_EQ(r.exit_code, 2) << s << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr("--shard '" + std::string(s) + "'"));
    EXPECT_FALSE(fs::exists(tmp.str("out"))) << "nothing is written for a bad --shard";
  }
}

struct BadSweep {
  const char* name;
  const char* axes;    // YAML of the axes list
  const char* expect;  // substring of the message
};

class SweepBadInput : public testing::TestWithParam<BadSweep> {};

TEST_P(SweepBadInput, ExitsTwoNamingTheAxis) {
  harness::TempDir tmp;
  const std::string path = tmp.str("bad.yaml");
  std::ofstream(path) << "base: " << src("examples/scara_pid.yaml") << "\naxes:\n" << GetParam().axes;
  const auto r = harness::run({bin("teleop"), "sweep", path, "--out", tmp.str("out")}, 60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr(GetParam().expect));
  EXPECT_FALSE(fs::exists(tmp.str("out/p0000"))) << "no point runs when the plan is bad";
}

INSTANTIATE_TEST_SUITE_P(
    Table, SweepBadInput,
    testing::Values(BadSweep{"unknown_key", "  - {key: slave.stale_timout_ms, values: [100, 200]}\n",
                             "axis 'slave.stale_timout_ms'"},
                    BadSweep{"unknown_key_named_axis",
                             "  - {name: gains, values: [1, 2], set: {scheme.gains.link3.kp: \"{}\"}}\n", "axis 'gains'"},
                    BadSweep{"empty_axis", "  - {name: delay_ms, values: [], set: {network.m2s: \"delay {}ms\"}}\n",
                             "axis 'delay_ms': empty"},
                    BadSweep{"non_numeric", "  - {key: scheme.gains.link1.kp, values: [5, high]}\n",
                             "axis 'scheme.gains.link1.kp'"}),
    [](const testing::TestParamInfo<BadSweep>& i) { return std::string(i.param.name); });

// The status line: plain "[sweep]" lines every --status-every when stdout is not a TTY, one line
// rewritten in place on a TTY (util-linux `script` gives the sweep a pseudo-terminal), nothing
// with --quiet.
TEST(Sweep, StatusLinePlainOnAPipeRewrittenOnATtyNoneWhenQuiet) {
  harness::TempDir tmp;
  // 20 simulated seconds a point: long enough (tenths of a second each) for lines while one runs.
  const std::string sweep = many_points(tmp, 4, 20);
  const auto plain = harness::run({bin("teleop"), "sweep", sweep, "--out", tmp.str("a"), "--jobs", "1", "--status-every",
                                   "0.05"},
                                  300);
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  EXPECT_THAT(plain.output, testing::ContainsRegex("\\[sweep\\] \\[[0-3]/4\\] +[0-9]+%  running 1  failed 0  elapsed"));
  EXPECT_THAT(plain.output, HasSubstr("[sweep] [4/4] 100%  running 0  failed 0"));
  EXPECT_THAT(plain.output, HasSubstr("point p0003 done (4/4)"));
  EXPECT_EQ(plain.output.find('\r'), std::string::npos) << "no carriage returns on a pipe";

  const auto quiet = harness::run({bin("teleop"), "sweep", sweep, "--out", tmp.str("b"), "--jobs", "1", "--quiet"}, 300);
  ASSERT_EQ(quiet.exit_code, 0) << quiet.output;
  EXPECT_EQ(quiet.output.find("[sweep]"), std::string::npos) << quiet.output;
  EXPECT_EQ(quiet.output.find("point p"), std::string::npos) << quiet.output;
  EXPECT_EQ(quiet.output.find("sweep:"), std::string::npos) << quiet.output;

  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_tool("script", "bsdutils"));
  const std::string cmd = bin("teleop") + " sweep " + sweep + " --out " + tmp.str("c") + " --jobs 1";
  const auto tty = harness::run({"/usr/bin/script", "-qfec", cmd, "/dev/null"}, 300);
  ASSERT_EQ(tty.exit_code, 0) << tty.output;
  EXPECT_THAT(tty.output, testing::ContainsRegex("\r\033\\[K\\[[0-3]/4\\] +[0-9]+%  running 1  failed 0"));
  EXPECT_THAT(tty.output, HasSubstr("\r\033[K[4/4] 100%  running 0  failed 0"));
  EXPECT_EQ(tty.output.find("[sweep]"), std::string::npos) << "no plain lines on a TTY";
  EXPECT_EQ(tty.output.find("point p0003 done"), std::string::npos);
}

// A point whose run did not complete (an interrupted or crashed live run leaves metrics.json with
// `completed: false` beside FAILED) is not finished: --merge lists it as failed and a resume redoes
// it, keeping the finished one.
TEST(Sweep, ResumeRedoesAPointWhoseRunDidNotComplete) {
  harness::TempDir tmp;
  const std::string sweep = many_points(tmp, 2, 0.5);
  const std::string out = tmp.str("out");
  ASSERT_EQ(harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--quiet"}, 300).exit_code, 0);
  {
    nlohmann::json m = nlohmann::json::parse(harness::slurp(out + "/p0000/metrics.json"));
    m["completed"] = false;
    std::ofstream(out + "/p0000/metrics.json") << m.dump(2) << "\n";
    std::ofstream(out + "/p0000/FAILED") << "run interrupted by the user (signal) at 0.20 s of 0.5 s\n";
  }
  const auto kept = fs::last_write_time(out + "/p0001/metrics.json");
  const auto merge = harness::run({bin("teleop"), "sweep", sweep, "--out", out, "--merge"}, 60);
  EXPECT_EQ(merge.exit_code, 1) << merge.output;
  EXPECT_THAT(merge.output, HasSubstr("1 done, 1 failed"));
  const auto r = harness::run({bin("teleop"), "sweep", sweep, "--out", out}, 300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("1 already done, 1 to run"));
  const auto m = nlohmann::json::parse(harness::slurp(out + "/p0000/metrics.json"));
  EXPECT_TRUE(m.value("completed", true)) << "p0000 was redone";
  EXPECT_FALSE(fs::exists(out + "/p0000/FAILED"));
  EXPECT_EQ(fs::last_write_time(out + "/p0001/metrics.json"), kept) << "p0001 was not redone";
  const auto rows = read_csv(out + "/summary.csv");
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i][1], "done") << rows[i][0];
}

// The real path: SIGINT during a live point. The run leaves its explained metrics.json
// (completed: false); the sweep does not publish that point as done, and the rerun runs it.
TEST(Sweep, LiveSweepInterruptedMidPointRedoesThatPoint) {
  harness::TempDir tmp;
  const std::string path = tmp.str("live.yaml");
  std::ofstream(path) << "base: " << src("examples/scara_pid.yaml")
                      << "\nset: {experiment.duration_s: 3, dds.profile: localhost, master.stale_timeout_ms: 500, "
                         "slave.stale_timeout_ms: 500, dds.deadline_ms: 500, dds.lease_ms: 500}\n"
                         "axes:\n  - name: delay_ms\n    values: [1]\n    set: {network.m2s: \"delay {}ms\"}\n";
  const std::string out = tmp.str("out");
  const pid_t pid = harness::start({bin("teleop"), "sweep", path, "--out", out, "--live"}, tmp.str("log"));
  ASSERT_GT(pid, 0);
  // Wait until the point's nodes are logging (its hidden working directory has a master.csv).
  const bool running = harness::wait_until(
      [&] {
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(out, ec)) {
          if (e.path().filename().string().rfind(".p0000", 0) == 0 && fs::exists(e.path() / "master.csv") &&
              fs::file_size(e.path() / "master.csv") > 20000) {
            return true;
          }
        }
        return false;
      },
      60);
  ASSERT_TRUE(running) << harness::slurp(tmp.str("log"));
  ASSERT_EQ(kill(pid, SIGINT), 0);
  EXPECT_EQ(harness::wait_for(pid, 60), 1) << harness::slurp(tmp.str("log"));
  EXPECT_FALSE(fs::exists(out + "/p0000/metrics.json")) << "an interrupted point is not published\n"
                                                        << harness::slurp(tmp.str("log"));
  const auto rows = read_csv(out + "/summary.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][1], "pending");
  const auto r = harness::run({bin("teleop"), "sweep", path, "--out", out, "--live"}, 120);
  EXPECT_THAT(r.output, HasSubstr("0 already done, 1 to run"));
  ASSERT_TRUE(fs::exists(out + "/p0000/metrics.json")) << r.output;
  EXPECT_TRUE(nlohmann::json::parse(harness::slurp(out + "/p0000/metrics.json")).value("completed", true));
}

}  // namespace sweep_test
