// The harness's judgement of live runs (harness.hpp): which faults a measured host stall explains,
// on hand-made run directories (every case of the rule, deterministic), and once on a real run
// whose slave is stopped (SIGSTOP) for 150 ms: a stall made on purpose, which the nodes' own logs
// must show and the audit must explain.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace {

// A node CSV with cycles every 1 ms from t_mono0, except one gap of gap_ms ending at gap_end_s
// (node time t_s = t_mono - t_mono0).
std::string node_csv(double t_mono0, double duration_s, double gap_end_s, double gap_ms) {
  std::string s = "t_s,t_mono_s,state\n";
  char line[96];
  for (double t = 0.0; t < duration_s; t += 0.001) {
    if (gap_ms > 0 && t > gap_end_s - gap_ms * 1e-3 + 1e-9 && t < gap_end_s - 1e-9) continue;
    std::snprintf(line, sizeof line, "%.6f,%.6f,2\n", t, t_mono0 + t);
    s += line;
  }
  return s;
}

std::string faults_json(const std::vector<std::pair<double, std::string>>& faults) {
  nlohmann::json f = nlohmann::json::array();
  for (const auto& [t, c] : faults) f.push_back({{"t_s", t}, {"node", "master"}, {"cause", c}});
  return nlohmann::json{{"faults", f}}.dump();
}

// A run directory: 3 s, default bounds (stale 50, deadline 20, lease 50 ms: B = 50 ms), the
// slave's loop stalled for slave_gap_ms ending at 2.0 s, master faults as given.
void make_run(const harness::TempDir& d, double slave_gap_ms, const std::vector<std::pair<double, std::string>>& faults) {
  d.file("config.yaml", "dds: {deadline_ms: 20, lease_ms: 50}\nmaster: {stale_timeout_ms: 50}\nslave: {stale_timeout_ms: 50}\n");
  d.file("master.csv", node_csv(1000.0, 3.0, 2.0, 0.0));
  d.file("slave.csv", node_csv(1000.0, 3.0, 2.0, slave_gap_ms));
  d.file("master.json", faults_json(faults));
  d.file("slave.json", faults_json({}));
}

}  // namespace

TEST(Harness, PeerStallOfHalfTheBoundExplainsAStaleTrip) {
  harness::TempDir d;
  make_run(d, 60.0, {{2.005, "engaged->safe: stale_timeout"}});
  const auto a = harness::audit_faults(d.str());
  EXPECT_EQ(a.faults(), 1u);
  EXPECT_TRUE(a.all_explained()) << a.text();
  EXPECT_THAT(a.text(), HasSubstr("slave loop stalled 60"));
}

// A deadline trip needs only deadline_ms (20) of silence: a 12 ms stall (over half of it) explains
// it, though it is under half the largest bound (50 ms).
TEST(Harness, StallOfHalfTheDeadlineExplainsADeadlineTrip) {
  harness::TempDir d;
  make_run(d, 12.0, {{2.005, "engaged->safe: deadline_missed (deadline_missed)"}});
  const auto a = harness::audit_faults(d.str());
  EXPECT_EQ(a.faults(), 1u);
  EXPECT_TRUE(a.all_explained()) << a.text();
}

TEST(Harness, FaultsNoStallExplainsStayUnexplained) {
  struct Case {
    const char* name;
    double gap_ms;
    double t_fault;
    const char* cause;
  };
  for (const Case& c : {Case{"no stall", 0.0, 2.005, "engaged->safe: stale_timeout"},
                        Case{"stall below half the bound", 20.0, 2.005, "engaged->safe: stale_timeout"},
                        Case{"stall below half the deadline", 8.0, 2.005, "engaged->safe: deadline_missed"},
                        Case{"stall long before the trip", 60.0, 2.5, "engaged->safe: liveliness_lost"},
                        Case{"not a timing trip", 60.0, 2.005, "engaged->fault: device_fault"},
                        Case{"e-stop", 60.0, 2.005, "engaged->safe: estop (e-stop message)"}}) {
    harness::TempDir d;
    make_run(d, c.gap_ms, {{c.t_fault, c.cause}});
    const auto a = harness::audit_faults(d.str());
    EXPECT_EQ(a.faults(), 1u) << c.name;
    EXPECT_FALSE(a.all_explained()) << c.name << "\n" << a.text();
  }
}

TEST(Harness, LiveRunOkAcceptsExplainedFaultsOnly) {
  harness::TempDir d;
  make_run(d, 60.0, {{2.005, "engaged->safe: stale_timeout"}});
  d.file("metrics.json", R"({"stable": true, "faults": [{"t_s": 2.005}]})");
  harness::Result r{1, ""};
  EXPECT_TRUE(harness::live_run_ok(r, d.str()));
  r.exit_code = 0;
  EXPECT_TRUE(harness::live_run_ok(r, d.str()));
  r.exit_code = 2;  // bad usage is never a stall
  EXPECT_FALSE(harness::live_run_ok(r, d.str()));
  r.exit_code = 1;
  d.file("metrics.json", R"({"stable": false, "faults": [{"t_s": 2.005}]})");
  EXPECT_FALSE(harness::live_run_ok(r, d.str(), harness::Stability::Required));
  EXPECT_TRUE(harness::live_run_ok(r, d.str(), harness::Stability::NotJudged));
  d.file("FAILED", "teleop-slave exited with code 1\n");  // a process failed: never a stall
  EXPECT_FALSE(harness::live_run_ok(r, d.str(), harness::Stability::NotJudged));

  harness::TempDir e;
  make_run(e, 0.0, {{2.005, "engaged->safe: stale_timeout"}});
  e.file("metrics.json", R"({"stable": true, "faults": [{"t_s": 2.005}]})");
  EXPECT_FALSE(harness::live_run_ok(r, e.str())) << "a trip with no stall is a fault of the run";
}

// A real run: the slave is stopped for 150 ms (the shape of a host stall, made on purpose), so the
// master's 50 ms staleness trips and the slave's own log shows the gap. Both nodes' faults must
// be explained; the delay-free run otherwise has no fault.
TEST(Harness, StoppedSlaveIsAMeasuredStallThatExplainsTheTrips) {
  harness::TempDir tmp;
  const std::string out = tmp.str("run");
  const pid_t run = harness::start({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration", "4"},
                                   tmp.str("run.log"));
  ASSERT_GT(run, 0);
  // The slave's PID: a child of `teleop run` named teleop-slave, once it logs cycles (<= 30 s).
  pid_t slave = -1;
  const bool running = harness::wait_until(
      [&] {
        if (!harness::csv_has_rows(out + "/slave.csv", 500) || !harness::csv_has_rows(out + "/master.csv", 500)) return false;
        std::ifstream kids("/proc/" + std::to_string(run) + "/task/" + std::to_string(run) + "/children");
        for (pid_t k; kids >> k;) {
          if (harness::slurp("/proc/" + std::to_string(k) + "/comm").rfind("teleop-slave", 0) == 0) slave = k;
        }
        return slave > 0;
      },
      30);
  if (!running) {
    kill(run, SIGKILL);
    (void)harness::wait_for(run, 10);
    FAIL() << "the slave did not start logging within 30 s:\n" << harness::slurp(tmp.str("run.log"));
  }
  kill(slave, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // the stall's length, not a synchronisation
  kill(slave, SIGCONT);
  harness::Result r;
  r.exit_code = harness::wait_for(run, 60);
  r.output = harness::slurp(tmp.str("run.log"));
  EXPECT_EQ(r.exit_code, 1) << "the stop must fault the run\n" << r.output;
  const auto a = harness::audit_faults(out);
  std::cout << a.text();
  EXPECT_GE(a.faults(), 1u);
  EXPECT_TRUE(a.all_explained()) << a.text();
  EXPECT_TRUE(harness::live_run_ok(r, out, harness::Stability::NotJudged));
}
