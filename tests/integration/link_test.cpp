// Link-mode acceptance on the netns testbed: master, teleop-netem --link and slave in three network
// namespaces (deploy/netns-testbed.sh, exercised here too), every Ethernet frame between them
// through the emulator. Checks the realized delay and loss, that the emulator is the only path
// (ARP and IPv4 in its traces; no discovery without it), and that bad input is refused with exit 2.
//
// Needs root, iproute2 and network namespaces: each test creates its own testbed (unique name, torn
// down by a guard however the test ends); without them the policy of capability.hpp applies (fail
// under CI=true, skip with the reason elsewhere). Every process a test starts is ended by its PID.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <set>

#include "harness.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;

namespace link_test {  // this file's helpers: unity builds batch test files

namespace {

double num(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

// A testbed made by the script, named "lt<pid><n>" (at most 12 lowercase letters/digits), removed
// by the destructor, also when an assertion ends the test early.
class Testbed {
 public:
  Testbed() {
    static int counter = 0;
    name_ = "lt" + std::to_string(getpid() % 10000000) + std::to_string(counter++ % 100);
    const auto r = harness::run({src("deploy/netns-testbed.sh"), "up", name_}, 30);
    up_ = r.exit_code == 0;
    output_ = r.output;
  }
  ~Testbed() {
    const auto r = harness::run({src("deploy/netns-testbed.sh"), "down", name_}, 30);
    if (r.exit_code != 0) std::cerr << "netns-testbed.sh down " << name_ << " failed: " << r.output;
  }
  Testbed(const Testbed&) = delete;
  Testbed& operator=(const Testbed&) = delete;
  const std::string& name() const { return name_; }
  bool up() const { return up_; }
  const std::string& output() const { return output_; }
  std::string ns(char role) const { return name_ + "-" + role; }

 private:
  std::string name_, output_;
  bool up_ = false;
};

// A process this test started, killed by its PID if it is still running when the guard goes.
struct Proc {
  pid_t pid = -1;
  explicit Proc(pid_t p) : pid(p) {}
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  int wait(double timeout_s) {
    const int rc = harness::wait_for(pid, timeout_s);
    pid = -1;
    return rc;
  }
  ~Proc() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

struct LiveRun {
  harness::Result r;
  nlohmann::json m;
  std::string out;
};

LiveRun testbed_run(const harness::TempDir& tmp, const std::string& dir, const Testbed& tb,
                    const std::vector<std::string>& extra) {
  LiveRun run;
  run.out = tmp.str(dir);
  std::vector<std::string> argv = {bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", run.out,
                                   "--testbed", tb.name()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  run.r = harness::run(argv, 90);
  run.m = harness::read_json(run.out + "/metrics.json");
  return run;
}

// A run these tests can read (harness::live_run_ok): exit 0, or exit 1 for faults host stalls
// explain or for the SCARA coupling's stability judgement (tuned elsewhere; these tests measure
// the emulator). A failed process or an unexplained fault fails.
::testing::AssertionResult finished(const LiveRun& run) {
  return harness::live_run_ok(run.r, run.out, harness::Stability::NotJudged);
}

// The ethertypes (column `ethertype`) of the frames in one link trace.
std::set<int> ethertypes(const std::string& csv) {
  std::ifstream in(csv);
  std::string line;
  std::set<int> out;
  if (!std::getline(in, line)) return out;
  int col = -1, i = 0;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ','); ++i) {
    if (h == "ethertype") col = i;
  }
  if (col < 0) return out;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string f;
    for (int k = 0; k <= col && std::getline(ls, f, ','); ++k) {
    }
    if (!f.empty()) out.insert(static_cast<int>(std::lround(std::stod(f))));
  }
  return out;
}

// Long stale/deadline bounds: 100 ms of delay each way must not read as a lost peer.
const std::vector<std::string> kLongStale = {"--set", "master.stale_timeout_ms=2000", "--set",
                                             "slave.stale_timeout_ms=2000", "--set", "dds.deadline_ms=2000",
                                             "--set", "dds.lease_ms=3000"};

}  // namespace

TEST(Link, Delay100msEachWayAcrossNamespaces) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  Testbed tb;
  ASSERT_TRUE(tb.up()) << tb.output();
  harness::TempDir tmp;
  // The direct round trip on this testbed, now: the emulator as a perfect wire (no condition).
  const LiveRun direct = testbed_run(tmp, "direct", tb, {"--duration", "3"});
  ASSERT_TRUE(finished(direct));
  const double rtt_direct = num(direct.m["rtt_ms"]["p50"]);
  ASSERT_TRUE(std::isfinite(rtt_direct)) << direct.m.dump(2);

  std::vector<std::string> args = {"--duration", "6", "--netem-m2s", "delay 100ms", "--netem-s2m", "delay 100ms"};
  args.insert(args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun run = testbed_run(tmp, "delayed", tb, args);
  ASSERT_TRUE(finished(run));
  const auto& m = run.m;
  for (const char* f : {"master.log", "slave.log", "netem.log", "master.json", "slave.json", "netem.json",
                        "link_m2s.csv", "link_s2m.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(run.out + "/" + f)) << f;
  }
  std::cout << "[ measured ] testbed " << tb.name() << ": rtt p50 direct " << rtt_direct << " ms, delayed "
            << num(m["rtt_ms"]["p50"]) << " ms; one-way p50 m2s " << num(m["one_way_ms"]["m2s"]["p50"])
            << " ms, s2m " << num(m["one_way_ms"]["s2m"]["p50"]) << " ms\n";
  // Centres and tolerances from the direct round trip (harness::rtt_bound, one_way_bound: the same
  // as the relay test's). At 1 kHz each node samples the remote state once per cycle, so about
  // 1 ms per direction of pick-up is in the round trip; the direct run has the same.
  const auto rtt = harness::rtt_bound(100, 100, rtt_direct);
  EXPECT_NEAR(num(m["rtt_ms"]["p50"]), rtt.centre_ms, rtt.tol_ms) << "direct rtt p50 " << rtt_direct << " ms\n"
                                                                << m.dump(2);
  const auto ow = harness::one_way_bound(100, rtt_direct);
  EXPECT_NEAR(num(m["one_way_ms"]["m2s"]["p50"]), ow.centre_ms, ow.tol_ms) << m.dump(2);
  EXPECT_NEAR(num(m["one_way_ms"]["s2m"]["p50"]), ow.centre_ms, ow.tol_ms) << m.dump(2);
  ASSERT_TRUE(m["netem"].is_object()) << m.dump(2);
  EXPECT_EQ(m["netem"]["mode"], "link");
  EXPECT_EQ(m["netem"]["m2s"]["netem"], "delay 100ms");
  EXPECT_EQ(m["netem"]["s2m"]["netem"], "delay 100ms");
  // The emulator forwarded every frame: nothing dropped, nothing refused by the device.
  for (const char* d : {"m2s", "s2m"}) {
    for (const char* k : {"dropped", "overflow", "send_busy", "send_errors", "too_big"}) {
      EXPECT_EQ(num(m["netem"][d][k]), 0.0) << d << "." << k << "\n" << m["netem"].dump(2);
    }
  }
  // Realized loss comes from the receivers' sequence numbers, so a node whose cycle stalls for
  // longer than its reader history loses samples the network delivered: at most what its measured
  // stalls explain (harness::stall_loss_fraction), plus 0.5 % (30 of 6000) for the samples in
  // flight when a node starts or stops.
  EXPECT_LE(num(m["loss"]["m2s"]), 0.005 + harness::stall_loss_fraction(run.out, "slave"))
      << harness::slurp(run.out + "/slave.json");
  EXPECT_LE(num(m["loss"]["s2m"]), 0.005 + harness::stall_loss_fraction(run.out, "master"))
      << harness::slurp(run.out + "/master.json");
}

TEST(Link, Loss20PercentSlaveToMaster) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  Testbed tb;
  ASSERT_TRUE(tb.up()) << tb.output();
  harness::TempDir tmp;
  std::vector<std::string> args = {"--duration", "5", "--netem-s2m", "loss 20%"};
  args.insert(args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun run = testbed_run(tmp, "loss", tb, args);
  ASSERT_TRUE(finished(run));
  const auto& m = run.m;
  std::cout << "[ measured ] loss s2m " << num(m["loss"]["s2m"]) << ", m2s " << num(m["loss"]["m2s"]) << "; frames s2m "
            << num(m["netem"]["s2m"]["received"]) << " of which dropped " << num(m["netem"]["s2m"]["dropped"]) << "\n";
  // About 5000 samples: the binomial standard deviation sqrt(0.2 * 0.8 / 5000) is 0.6 points, the
  // bound 3 points (5 sigma), plus what the master's measured stalls lost on top (receiver-side,
  // see the delay test).
  const double stall_s2m = harness::stall_loss_fraction(run.out, "master");
  EXPECT_NEAR(num(m["loss"]["s2m"]), 0.20 + stall_s2m / 2, 0.03 + stall_s2m / 2) << m.dump(2);
  // m2s has no condition: what is lost there is a stalled receiver's (see the delay test).
  EXPECT_LE(num(m["loss"]["m2s"]), 0.005 + harness::stall_loss_fraction(run.out, "slave")) << "m2s has no condition";
  // The emulator drew the loss per frame (DDS data, heartbeats, ARP alike): also about 20 %.
  EXPECT_NEAR(num(m["netem"]["s2m"]["dropped"]) / num(m["netem"]["s2m"]["received"]), 0.20, 0.03) << m.dump(2);
  EXPECT_EQ(num(m["netem"]["m2s"]["dropped"]), 0.0);
}

TEST(Link, AllTrafficCrossesTheEmulator) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  Testbed tb;
  ASSERT_TRUE(tb.up()) << tb.output();
  harness::TempDir tmp;
  // What crosses the link is the question, not timing: the long bounds keep a host stall from
  // ending the run early (it would still be reported by finished()).
  std::vector<std::string> run_args = {"--duration", "2"};
  run_args.insert(run_args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun run = testbed_run(tmp, "run", tb, run_args);
  ASSERT_TRUE(finished(run));
  // Address resolution and the IP traffic (DDS discovery and data) both went through it.
  for (const char* d : {"link_m2s.csv", "link_s2m.csv"}) {
    const std::set<int> types = ethertypes(run.out + "/" + d);
    EXPECT_TRUE(types.count(0x0806)) << d << ": no ARP frame (ethertype 2054)";
    EXPECT_TRUE(types.count(0x0800)) << d << ": no IPv4 frame (ethertype 2048)";
  }

  // The same config as that run (config.yaml as run: session, lan profile, eth0), the same
  // namespaces, only the emulator missing: master and slave must not find each other.
  const std::string cfg = run.out + "/config.yaml";
  std::filesystem::create_directories(tmp.str("alone"));
  const std::vector<std::string> args = {"--config", cfg, "--out", tmp.str("alone"), "--set", "dds.match_timeout_s=3"};
  auto argv_for = [&](const char* role) {
    std::vector<std::string> a = {bin(std::string("teleop-") + role)};
    a.insert(a.end(), args.begin(), args.end());
    return a;
  };
  Proc slave(harness::start(argv_for("slave"), tmp.str("alone/slave.out"), tb.ns('s')));
  Proc master(harness::start(argv_for("master"), tmp.str("alone/master.out"), tb.ns('m')));
  ASSERT_GT(slave.pid, 0);
  ASSERT_GT(master.pid, 0);
  const int rc_master = master.wait(20);
  const int rc_slave = slave.wait(20);
  const std::string log_m = harness::slurp(tmp.str("alone/master.out")), log_s = harness::slurp(tmp.str("alone/slave.out"));
  EXPECT_EQ(rc_master, 1) << log_m;
  EXPECT_EQ(rc_slave, 1) << log_s;
  EXPECT_THAT(log_m, HasSubstr("no peer matched"));
  EXPECT_THAT(log_s, HasSubstr("no peer matched"));
}

TEST(Link, BadLinkArgumentsExitTwo) {
  harness::TempDir tmp;
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> expect;
  };
  const std::vector<Case> cases = {
      {{"--link", "lo,lo"}, {"same interface 'lo'", "--link MASTER_IF,SLAVE_IF"}},
      // The master side is opened first, before any socket: no privilege involved.
      {{"--link", "nosuchif7,lo"}, {"no interface 'nosuchif7'"}},
      {{"--link", "m0"}, {"'m0'", "MASTER_SIDE_IF,SLAVE_SIDE_IF"}},
  };
  for (const auto& c : cases) {
    std::vector<std::string> argv = {bin("teleop-netem"), "--out", tmp.str(), "--duration", "1"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto r = harness::run(argv, 20);
    EXPECT_EQ(r.exit_code, 2) << c.args[1] << "\n" << r.output;
    for (const auto& e : c.expect) EXPECT_THAT(r.output, HasSubstr(e)) << c.args[1];
  }
}

TEST(Link, BadTestbedExitsTwo) {
  harness::TempDir tmp;
  const std::string cfg = src("examples/scara_pid.yaml");
  // Not a testbed on this host: named, with the command that makes it.
  ASSERT_FALSE(std::filesystem::exists("/run/netns/nosuch-m")) << "a namespace nosuch-m exists on this host";
  auto r = harness::run({bin("teleop"), "run", cfg, "--out", tmp.str("a"), "--testbed", "nosuch"}, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("nosuch-m"));
  EXPECT_THAT(r.output, HasSubstr("deploy/netns-testbed.sh up nosuch"));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("a")));
  // Namespaces are for real processes: not with virtual time.
  r = harness::run({bin("teleop"), "run", cfg, "--out", tmp.str("b"), "--testbed", "x", "--virtual"}, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--virtual"));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("b")));
  // A name the script would refuse.
  r = harness::run({bin("teleop"), "run", cfg, "--out", tmp.str("c"), "--testbed", "Bad_Name"}, 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("'Bad_Name'"));
}

// The two-machine case on one host: a by-hand pair of nodes in two namespaces of the testbed (the
// emulator, by hand too, between them), each node writing its own --out as it would on its own
// machine; `teleop report MASTER_DIR SLAVE_DIR` computes a metrics.json with the same keys as
// `teleop run --testbed` gives for the same config.
TEST(Link, ByHandPairInTwoNamespacesReportedFromTwoDirectories) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  Testbed tb;
  ASSERT_TRUE(tb.up()) << tb.output();
  harness::TempDir tmp;
  std::vector<std::string> run_args = {"--duration", "3", "--netem-m2s", "delay 5ms"};
  run_args.insert(run_args.end(), kLongStale.begin(), kLongStale.end());
  const LiveRun ref = testbed_run(tmp, "ref", tb, run_args);
  ASSERT_TRUE(finished(ref));

  // By hand: the config as that run resolved it (lan profile on eth0, link mode), a new session.
  const std::vector<std::string> args = {"--config", ref.out + "/config.yaml", "--set", "experiment.session_id=777001"};
  auto argv_for = [&](const std::string& exe, const std::string& out, std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {bin(exe)};
    a.insert(a.end(), args.begin(), args.end());
    a.insert(a.end(), {"--out", out});
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  Proc netem(harness::start(argv_for("teleop-netem", tmp.str("emu"), {"--link", "m0,s0", "--duration", "60"}),
                            tmp.str("netem.out"), tb.ns('e')));
  Proc slave(harness::start(argv_for("teleop-slave", tmp.str("machine-b/slave")), tmp.str("slave.out"), tb.ns('s')));
  Proc master(harness::start(argv_for("teleop-master", tmp.str("machine-a/master")), tmp.str("master.out"), tb.ns('m')));
  ASSERT_GT(netem.pid, 0);
  ASSERT_GT(slave.pid, 0);
  ASSERT_GT(master.pid, 0);
  EXPECT_EQ(master.wait(60), 0) << harness::slurp(tmp.str("master.out"));
  EXPECT_EQ(slave.wait(60), 0) << harness::slurp(tmp.str("slave.out"));
  kill(netem.pid, SIGTERM);
  EXPECT_EQ(netem.wait(30), 0) << harness::slurp(tmp.str("netem.out"));
  // The emulator's host: its account travels with one of the node directories, as a user copies it.
  for (const char* f : {"netem.json", "link_m2s.csv", "link_s2m.csv"}) {
    std::filesystem::copy_file(tmp.str(std::string("emu/") + f), tmp.str(std::string("machine-b/slave/") + f));
  }

  const auto r = harness::run({bin("teleop"), "report", tmp.str("machine-a/master"), tmp.str("machine-b/slave"), "--out",
                               tmp.str("merged")},
                              300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto m = harness::read_json(tmp.str("merged/metrics.json"));
  ASSERT_TRUE(m.is_object()) << r.output;
  std::vector<std::string> missing;
  for (const auto& [k, v] : ref.m.items()) {
    if (!m.contains(k)) {
      missing.push_back(k);
      continue;
    }
    if (v.is_object() && k != "rejected" && m[k].is_object()) {
      for (const auto& [k2, v2] : v.items()) {
        if (!m[k].contains(k2)) missing.push_back(k + "." + k2);
      }
    }
  }
  EXPECT_TRUE(missing.empty()) << "keys of teleop run's metrics.json missing in the by-hand pair's: "
                               << testing::PrintToString(missing) << "\n" << m.dump(2);
  ASSERT_TRUE(m["rtt_ms"]["p50"].is_number());
  EXPECT_GT(m["rtt_ms"]["p50"].get<double>(), 5.0) << "the emulator's 5 ms m2s lie between the namespaces";
  EXPECT_EQ(m["completed"], true);
}

}  // namespace link_test
