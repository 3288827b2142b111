// Issue 15's frictions, each as a user meets it: input that used to run silently wrong is refused
// (exit 2, the message says how to write it); a run that is interrupted or loses a process still
// explains itself (metrics.json with completed: false, how it ended, the faults up to then); the
// by-hand node processes and scripts/run-example.sh take --out as documented.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;
using testing::Not;
namespace fs = std::filesystem;

namespace {

// Live runs on a shared machine: lenient staleness (host stalls of ~100 ms must not fault a run).
std::vector<std::string> lenient() {
  return {"--set", "dds.profile=localhost",       "--set", "master.stale_timeout_ms=500", "--set",
          "slave.stale_timeout_ms=500", "--set", "dds.deadline_ms=500", "--set", "dds.lease_ms=500"};
}

std::vector<std::string> cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The direct children of `parent` whose command line contains `what`.
std::vector<pid_t> children_named(pid_t parent, const std::string& what) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string n = e.path().filename();
    if (n.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream st(e.path() / "stat");
    std::string line;
    std::getline(st, line);
    const auto rp = line.rfind(')');
    if (rp == std::string::npos) continue;
    std::istringstream is(line.substr(rp + 2));
    char state = 0;
    pid_t ppid = 0;
    is >> state >> ppid;
    if (ppid != parent) continue;
    const std::string cmd = harness::slurp((e.path() / "cmdline").string());
    if (cmd.find(what) != std::string::npos) out.push_back(static_cast<pid_t>(std::stoi(n)));
  }
  return out;
}

}  // namespace

// Friction 1: "delay 100" was 100 us (tc's rule) and the run said stable.
TEST(Frictions, NetemTimeWithoutUnitIsRefusedWithHint) {
  harness::TempDir tmp;
  const auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("out"),
                               "--virtual", "--duration", "1", "--netem-m2s", "delay 100"},
                              60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("write 100ms or 100us"));
  EXPECT_FALSE(fs::exists(tmp.str("out")));
}

// Friction 7: --jobs 0 / -1 ran with the core count, 100 ran 100 workers on 2 cores.
TEST(Frictions, JobsOutsideSaneRangeIsRefused) {
  harness::TempDir tmp;
  std::ofstream(tmp.str("s.yaml")) << "base: " << src("examples/scara_pid.yaml")
                                   << "\nset: {experiment.duration_s: 0.2}\naxes:\n  - name: kp\n    values: [1]\n"
                                      "    set: {experiment.seed: \"{}\"}\n";
  for (const char* j : {"0", "-1", "100000"}) {
    const auto r = harness::run({bin("teleop"), "sweep", tmp.str("s.yaml"), "--out", tmp.str(std::string("o") + j),
                                 "--jobs", j},
                                120);
    EXPECT_EQ(r.exit_code, 2) << "--jobs " << j << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr("--jobs"));
    EXPECT_FALSE(fs::exists(tmp.str(std::string("o") + j))) << "--jobs " << j;
  }
}

// Friction 7: --duration 0 ran the file's 20 s.
TEST(Frictions, NonPositiveDurationIsRefused) {
  harness::TempDir tmp;
  for (const char* d : {"0", "-3"}) {
    const auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("out"),
                                 "--virtual", "--duration", d},
                                60);
    EXPECT_EQ(r.exit_code, 2) << "--duration " << d << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr("--duration"));
    EXPECT_FALSE(fs::exists(tmp.str("out")));
  }
}

// Friction 7: a reused --out kept the previous report.md beside the new results.
TEST(Frictions, OutHoldingARunNeedsForceWhichClearsIt) {
  harness::TempDir tmp;
  const auto out = tmp.str("out");
  const std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out,
                                         "--virtual", "--duration", "0.5", "--quiet"};
  ASSERT_EQ(harness::run(argv, 60).exit_code, 0);
  std::ofstream(out + "/report.md") << "old report\n";
  auto r = harness::run(argv, 60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--force"));
  EXPECT_TRUE(fs::exists(out + "/report.md")) << "a refused run touches nothing";
  r = harness::run(cat(argv, {"--force"}), 60);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out + "/report.md")) << "--force clears the old run first";
  EXPECT_TRUE(fs::exists(out + "/metrics.json"));
}

// Friction 8: teleop-master --out DIR failed unless DIR existed.
TEST(Frictions, NodeProcessCreatesOut) {
  harness::TempDir tmp;
  const auto out = tmp.str("a/b/c");
  const auto r = harness::run({bin("teleop-master"), "--config", src("examples/scara_pid.yaml"), "--out", out, "--set",
                               "dds.match_timeout_s=0.5", "--set", "dds.profile=localhost", "--set",
                               "experiment.session_id=424242"},
                              60);
  EXPECT_EQ(r.exit_code, 1) << "no peer: " << r.output;
  EXPECT_TRUE(fs::is_directory(out)) << r.output;
}

// Friction 8: `scripts/run-example.sh CONFIG --out DIR` passed --out twice.
TEST(Frictions, RunExampleTakesOut) {
  harness::TempDir tmp;
  const auto out = tmp.str("ex");
  const pid_t pid = harness::start({"/usr/bin/env", "TELEOP_SKIP_BUILD=1", "bash", src("scripts/run-example.sh"),
                                    "examples/scara_pid.yaml", "--out", out, "--virtual", "--duration", "0.5"},
                                   tmp.str("log"));
  ASSERT_GT(pid, 0);
  EXPECT_EQ(harness::wait_for(pid, 60), 0) << harness::slurp(tmp.str("log"));
  EXPECT_TRUE(fs::exists(out + "/metrics.json")) << harness::slurp(tmp.str("log"));
}

// Friction 3: Ctrl-C said "time limit or interrupted" and the summary said 10 s for 2.4 s.
TEST(Frictions, InterruptIsReportedAsSuchWithTheRealDuration) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const pid_t pid = harness::start(cat({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out,
                                        "--duration", "20"},
                                       lenient()),
                                   tmp.str("log"));
  ASSERT_GT(pid, 0);
  // Wait until the master logs (the loop runs), then interrupt as Ctrl-C would (SIGINT).
  for (int i = 0; i < 300 && !fs::exists(out + "/master.csv"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::seconds(3));
  kill(pid, SIGINT);
  const int rc = harness::wait_for(pid, 60);
  const std::string log = harness::slurp(tmp.str("log"));
  EXPECT_EQ(rc, 1) << log;
  EXPECT_THAT(log, HasSubstr("interrupted by the user"));
  EXPECT_THAT(log, Not(HasSubstr("time limit")));
  EXPECT_THAT(log, Not(HasSubstr(", 20 s,"))) << "the summary states the real duration";
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m.is_object()) << log;
  EXPECT_EQ(m["completed"], false);
  EXPECT_EQ(m["ended"]["how"], "interrupted");
  ASSERT_TRUE(m["run_s"].is_number());
  EXPECT_LT(m["run_s"].get<double>(), 15.0);
  EXPECT_GT(m["run_s"].get<double>(), 1.0);
}

// Friction 9: kill -9 of the slave left FAILED and nothing else; the master's fault was lost.
TEST(Frictions, KilledSlaveRunStillExplainsItself) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const pid_t pid = harness::start(cat({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out,
                                        "--duration", "8"},
                                       lenient()),
                                   tmp.str("log"));
  ASSERT_GT(pid, 0);
  for (int i = 0; i < 300 && !fs::exists(out + "/slave.csv"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const auto slaves = children_named(pid, "teleop-slave");
  ASSERT_EQ(slaves.size(), 1u);
  kill(slaves[0], SIGKILL);
  const int rc = harness::wait_for(pid, 90);
  const std::string log = harness::slurp(tmp.str("log"));
  EXPECT_EQ(rc, 1) << log;
  EXPECT_TRUE(fs::exists(out + "/FAILED"));
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m.is_object()) << "metrics.json must exist after a crash: " << log;
  EXPECT_EQ(m["completed"], false);
  EXPECT_EQ(m["ended"]["how"], "process_died");
  EXPECT_THAT(m["ended"]["detail"].get<std::string>(), HasSubstr("teleop-slave killed by signal 9"));
  bool master_safe = false;
  for (const auto& f : m["faults"]) {
    if (f["node"] == "master" && f["cause"].get<std::string>().find("->safe") != std::string::npos) master_safe = true;
  }
  EXPECT_TRUE(master_safe) << m["faults"].dump(2);
  EXPECT_THAT(log, HasSubstr("NOT COMPLETED"));
  EXPECT_THAT(log, HasSubstr("master engaged->safe")) << "the summary names the fault";
  EXPECT_GT(m["cycles"]["slave"].get<double>(), 1000) << "the slave's figures up to the crash";
}

// Friction 10: README's synopsis lacked --testbed and --quiet; every `teleop run` option the
// program accepts must be in the README's synopsis.
TEST(Frictions, ReadmeSynopsisListsEveryRunOption) {
  const auto r = harness::run({bin("teleop"), "run", "--help"}, 30);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string readme = harness::slurp(src("README.md"));
  std::smatch mm;
  ASSERT_TRUE(std::regex_search(readme, mm, std::regex("teleop run CONFIG[^\\n]*(\\n  [^\\n]*)*")));
  const std::string synopsis = mm.str();
  const std::regex opt("(--[a-z][a-z0-9-]+)");
  for (auto it = std::sregex_iterator(r.output.begin(), r.output.end(), opt); it != std::sregex_iterator(); ++it) {
    const std::string o = (*it)[1];
    if (o == "--help" || o == "--set") continue;  // --set: "key=value" form is documented beside
    EXPECT_THAT(synopsis, HasSubstr(o)) << "README synopsis lacks " << o;
  }
}

// Friction 8: a by-hand pair of nodes (the two-machine case) got no metrics.json; `teleop report
// MASTER_DIR SLAVE_DIR` now merges the two directories into a run with the same keys as `teleop run`.
TEST(Frictions, ByHandPairReportedFromTwoDirectories) {
  harness::TempDir tmp;
  const std::vector<std::string> common = cat({"--config", src("examples/scara_pid.yaml"), "--set",
                                               "experiment.session_id=9191", "--set", "experiment.duration_s=3"},
                                              lenient());
  const pid_t slave = harness::start(cat({bin("teleop-slave")}, cat(common, {"--out", tmp.str("b/slave")})), tmp.str("s.log"));
  const pid_t master = harness::start(cat({bin("teleop-master")}, cat(common, {"--out", tmp.str("a/master")})), tmp.str("m.log"));
  ASSERT_GT(slave, 0);
  ASSERT_GT(master, 0);
  EXPECT_EQ(harness::wait_for(master, 90), 0) << harness::slurp(tmp.str("m.log"));
  EXPECT_EQ(harness::wait_for(slave, 90), 0) << harness::slurp(tmp.str("s.log"));
  EXPECT_FALSE(fs::exists(tmp.str("a/master/metrics.json")));
  const auto r = harness::run({bin("teleop"), "report", tmp.str("a/master"), tmp.str("b/slave"), "--out", tmp.str("run")}, 300);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto m = harness::read_json(tmp.str("run/metrics.json"));
  ASSERT_TRUE(m.is_object()) << r.output;
  // The same keys as teleop run writes (a virtual run of the same file: every key, nested too).
  ASSERT_EQ(harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("ref"), "--virtual",
                          "--duration", "1", "--quiet"},
                         60)
                .exit_code,
            0);
  const auto ref = harness::read_json(tmp.str("ref/metrics.json"));
  for (const auto& [k, v] : ref.items()) {
    EXPECT_TRUE(m.contains(k)) << "merged metrics.json lacks " << k;
    if (v.is_object() && m.contains(k) && k != "rejected") {
      for (const auto& [k2, v2] : v.items()) EXPECT_TRUE(m[k].contains(k2)) << k << "." << k2;
    }
  }
  EXPECT_TRUE(m["rtt_ms"]["p50"].is_number()) << "report.md showed RTT n/a before";
  EXPECT_EQ(m["completed"], true);
  EXPECT_TRUE(fs::exists(tmp.str("run/report.md")));
}
