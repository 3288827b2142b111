// Safety acceptance over the real executables and DDS on localhost ("Safety, faults and security"):
// link cut by the emulator, kill -9 of the slave and its restart, fuzzed samples into a live slave,
// SIGKILL in the middle of a run, e-stop by message and by SIGINT (once and twice).
// Times come from the nodes' CSV logs (t_mono_s is CLOCK_MONOTONIC, the clock this test reads too),
// so no assertion depends on how fast this shared machine happens to be, only on the stated bounds
// plus the lateness the loops themselves report.
#include <gmock/gmock.h>
#include <pthread.h>
#include <sched.h>
#include <spawn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>

#include "harness.hpp"
#include "teleop/node/node.hpp"
#include "teleop/setup/dds.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/runner/live.hpp"

using harness::bin;

namespace {

constexpr int kSafe = 4, kEngaged = 2, kAligning = 1;

using harness::Csv;
using harness::read_csv;

// ------------------------------------------------------------------ processes

/// A process this test started (in its own process group when asked), killed by PID at the end.
struct Proc {
  pid_t pid = -1;
  int status = -1;
  bool reaped = false;
  bool group = false;
  Proc() = default;
  /// own_group: the process leads a new process group (teleop run and the nodes it starts), and
  /// the destructor kills the whole group, so a failed test leaves no node behind.
  Proc(const std::vector<std::string>& argv, const std::string& out_file, bool own_group = false) : group(own_group) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawnattr_t at;
    posix_spawnattr_init(&at);
    if (own_group) {
      posix_spawnattr_setflags(&at, POSIX_SPAWN_SETPGROUP);
      posix_spawnattr_setpgroup(&at, 0);
    }
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    if (posix_spawn(&pid, a[0], &fa, &at, a.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
  }
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  ~Proc() {
    if (pid > 0 && group) kill(-pid, SIGKILL);
    if (pid > 0 && !reaped) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
  }
  bool running() {
    if (pid <= 0 || reaped) return false;
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) reaped = true;
    return !reaped;
  }
  /// Exit code, 128 + signal, or -9 if it had to be killed after timeout_s.
  int wait(double timeout_s) {
    const std::int64_t end = teleop::core::mono_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
    while (running()) {
      if (teleop::core::mono_ns() > end) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        reaped = true;
        return -9;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

/// Polls `path` (a node CSV, written every flush_ms / 2) until a row in `state` at t_s >= min_t_s
/// shows up, or timeout_s passes.
bool wait_for_state(const std::string& path, int state, double min_t_s, double timeout_s) {
  const std::int64_t end = teleop::core::mono_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (teleop::core::mono_ns() < end) {
    const Csv c = read_csv(path);
    if (!c.rows.empty() && c.rows.back()[0] >= min_t_s && static_cast<int>(c.rows.back()[2]) == state) return true;
    sleep_s(0.05);
  }
  return false;
}

// ------------------------------------------------------------------ configs

std::uint64_t fresh_session() {
  std::random_device rd;
  return ((static_cast<std::uint64_t>(rd()) << 20) ^ static_cast<std::uint64_t>(getpid())) | 1u;
}

/// The SCARA setup with the safety settings of the acceptance items: deadline 20 ms, lease 30 ms
/// (bound 50 ms), stale timeout 50 ms. `network` is appended verbatim (empty: direct).
std::string scara_config(double duration_s, const std::string& extra_dds = "", const std::string& network = "",
                         std::uint64_t session = 0) {
  std::string s = "experiment: {name: safety, duration_s: " + std::to_string(duration_s) + ", seed: 3";
  if (session) s += ", session_id: " + std::to_string(session);
  s += "}\n";
  s += "dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 30, profile: localhost" + extra_dds + "}\n";
  s += R"(master:
  rate_hz: 1000
  stale_timeout_ms: 50
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.2, 0.1], frequency_hz: 0.2}
slave:
  rate_hz: 1000
  stale_timeout_ms: 50
  device: {kind: sim, plant: scara}
  environment: {kind: free}
  safety: {effort_limit: 6}
scheme:
  kind: pid_coupling
  gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}
log: {flush_ms: 100}
)";
  return s + network;
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

/// The longest loop stall of either node (harness::loop_stalls: a gap of > 2 ms between cycles)
/// that overlaps [from_mono_s, to_mono_s]: how long the host kept the loops from acting in that
/// window, 0 if they ran. A detection measured across such a stall is late by up to its length.
double stall_ms_in(const std::vector<const Csv*>& logs, double from_mono_s, double to_mono_s) {
  double worst = 0.0;
  for (const Csv* c : logs) {
    for (const auto& st : harness::loop_stalls(*c, "", 2.0)) {
      if (st.to_mono_s >= from_mono_s && st.from_mono_s <= to_mono_s) worst = std::max(worst, st.ms());
    }
  }
  return worst;
}

/// First row at or after t_mono in state `state`; nullptr if none.
const std::vector<double>* first_in_state_after(const Csv& c, double t_mono, int state) {
  for (const auto& r : c.rows) if (r[1] >= t_mono && static_cast<int>(r[2]) == state) return &r;
  return nullptr;
}
int state_at(const Csv& c, double t_mono) {
  int s = -1;
  for (const auto& r : c.rows) {
    if (r[1] >= t_mono) break;
    s = static_cast<int>(r[2]);
  }
  return s;
}

}  // namespace

// 1. Link cut by the emulator (100 % loss in both directions) at 1 kHz, 22 cuts in one run through
// the live relay. Detection latency = first cycle in safe - the instant the relay's schedule cut
// the link (relay epoch + t_s; the epoch is recovered from the trace: t_recv_s is relative to it
// and each traced sample's send time is in the master's log, so epoch >= send - t_recv_s, tight
// to the fastest hop — which makes the latency an over-estimate by at most that hop).
TEST(Safety, LinkCutByTheEmulatorBothNodesSafeWithinDeadlinePlusLease) {
  harness::TempDir tmp;
  const int kCuts = 22;
  const double t0 = 1.5, on = 0.25, period = 0.6;
  std::string sched = "[{t_s: 0, netem: \"\"}";
  std::vector<double> cuts;
  for (int i = 0; i < kCuts; ++i) {
    const double a = t0 + i * period;
    cuts.push_back(a);
    char b[160];
    std::snprintf(b, sizeof b, ", {t_s: %.3f, netem: \"loss 100%%\"}, {t_s: %.3f, netem: \"\"}", a, a + on);
    sched += b;
  }
  sched += "]";
  const double duration = t0 + kCuts * period + 0.5;
  write_text(tmp.str("cut.yaml"), scara_config(duration, "", "network: {m2s: " + sched + ", s2m: " + sched + "}\n"));
  const std::string out = tmp.str("run");
  // The emulated link here has no gaps but the cuts: the reader's 20 ms deadline may judge it.
  const auto r = harness::run({bin("teleop"), "run", tmp.str("cut.yaml"), "--out", out, "--set",
                               "master.safety.use_dds_deadline=true", "--set", "slave.safety.use_dds_deadline=true"},
                              duration + 60);
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;  // 1: the cuts are faults
  const Csv m = read_csv(out + "/master.csv"), s = read_csv(out + "/slave.csv"), tr = read_csv(out + "/netem_m2s.csv");
  ASSERT_GT(m.rows.size(), 1000u);
  ASSERT_GT(s.rows.size(), 1000u);
  ASSERT_GT(tr.rows.size(), 1000u);
  // The master's sample seq k is its cycle k (row k-1).
  double epoch = -1e300;
  for (const auto& t : tr.rows) {
    const auto seq = static_cast<std::size_t>(t[0]);
    if (seq >= 1 && seq <= m.rows.size()) epoch = std::max(epoch, m.rows[seq - 1][1] - t[1]);
  }
  const double bound_ms = 20.0 + 30.0;  // deadline + lease; the stale timeout (50 ms) is the same
  double worst = 0.0;
  int measured = 0, stalled = 0;
  std::string table;
  for (double c : cuts) {
    // A real cut: the relay dropped every m2s sample sent in the cut window (the schedule runs on
    // the sender's stamp, so a sample sent before the cut but received late still passes), and
    // there were many.
    int lost = 0, passed = 0;
    for (const auto& t : tr.rows) {
      const auto seq = static_cast<std::size_t>(t[0]);
      if (seq < 1 || seq > m.rows.size()) continue;
      const double sent = m.rows[seq - 1][1] - epoch;
      if (sent < c + 0.001 || sent > c + on - 0.001) continue;
      (static_cast<int>(t[3]) == 0 ? lost : passed) += 1;
    }
    EXPECT_GT(lost, 100) << "cut at " << c;
    EXPECT_EQ(passed, 0) << "cut at " << c;
    const double tc = epoch + c;
    char line[160];
    std::snprintf(line, sizeof line, "  cut t=%6.3f s:", c);
    table += line;
    for (const Csv* n : {&m, &s}) {
      const char* who = n == &m ? "master" : "slave";
      const int before = state_at(*n, tc);
      const auto* f = first_in_state_after(*n, tc, kSafe);
      ASSERT_NE(f, nullptr) << "never safe after the cut at " << c;
      const double lat = ((*f)[1] - tc) * 1e3;
      if (before == kSafe) {
        // Already safe at the cut: only a host stall in the previous reconnection (the 0.35 s
        // between cuts) may do that, and it must be in the logs; nothing to time here.
        const double st = stall_ms_in({&m, &s}, tc - (period - on), tc);
        std::snprintf(line, sizeof line, "  %s already safe (stall %.1f ms)", who, st);
        table += line;
        // The rule of harness::audit_faults: a stall of at least half the bound.
        EXPECT_GE(st, bound_ms / 2) << who << " was safe at the cut at " << c << " with no host stall to explain it";
        ++stalled;
        continue;
      }
      // The loops' stalls between the cut and the detection delay it by up to their length; a
      // stall elsewhere in the run does not.
      const double late_ms = stall_ms_in({&m, &s}, tc, (*f)[1]);
      std::snprintf(line, sizeof line, "  %s %6.2f ms%s", who, lat, late_ms > 0 ? " (stalled)" : "");
      table += line;
      ++measured;
      worst = std::max(worst, lat);
      // Deadline + lease, one cycle to act on it, plus the host stall inside this detection.
      EXPECT_LE(lat, bound_ms + 1.0 + late_ms) << "cut at " << c << " " << who << ", stall in it " << late_ms << " ms";
    }
    table += "\n";
  }
  std::printf("link cut: %d node-trials timed, %d already safe after a host stall; worst detection latency %.2f ms "
              "(bound %.0f ms + 1 cycle + the stall inside a detection)\n%s",
              measured, stalled, worst, bound_ms, table.c_str());
  RecordProperty("worst_detection_ms", std::to_string(worst));
  // 44 node-trials; a host stall (20-100 ms, every few seconds on the shared machine: about 5 in
  // this 15 s run) can spoil the trial of each node at one cut, 10 of 44. Half the trials timed
  // keeps a latency bound that is not measured on a handful.
  EXPECT_GE(measured, kCuts) << "fewer than half of the " << 2 * kCuts << " node-trials could be timed";
}

// 2. kill -9 of the slave: the master goes safe within the bound (the DDS liveliness lease /
// deadline / staleness); a slave restarted by hand with the run's config re-engages through
// aligning, and its commands never step by more than the configured effort limit.
TEST(Safety, KillNineOfTheSlaveThenRestartReengagesThroughAligning) {
  harness::TempDir tmp;
  const std::string dir = tmp.str("run");
  std::filesystem::create_directories(dir + "/restart");
  write_text(dir + "/config.yaml", scara_config(9.0, "", "", fresh_session()));
  const std::vector<std::string> args = {"--config", dir + "/config.yaml", "--out", dir};
  auto with = [](std::string exe, std::vector<std::string> a) { a.insert(a.begin(), exe); return a; };
  Proc slave(with(bin("teleop-slave"), args), dir + "/slave.log");
  Proc master(with(bin("teleop-master"), args), dir + "/master.log");
  ASSERT_TRUE(wait_for_state(dir + "/master.csv", kEngaged, 2.0, 20.0)) << harness::slurp(dir + "/master.log");
  const double t_kill = static_cast<double>(teleop::core::mono_ns()) * 1e-9;
  kill(slave.pid, SIGKILL);
  EXPECT_EQ(slave.wait(5), 128 + SIGKILL);
  // Restart once the master has noticed (safe in its log; bounded by 10 s), not after a guess.
  EXPECT_TRUE(wait_for_state(dir + "/master.csv", kSafe, 0.0, 10.0)) << harness::slurp(dir + "/master.log");
  std::vector<std::string> rargs = {"--config", dir + "/config.yaml", "--out", dir + "/restart"};
  Proc again(with(bin("teleop-slave"), rargs), dir + "/restart/slave.log");
  EXPECT_EQ(master.wait(40), 0) << harness::slurp(dir + "/master.log");
  EXPECT_EQ(again.wait(10), 0) << harness::slurp(dir + "/restart/slave.log");

  const Csv m = read_csv(dir + "/master.csv");
  ASSERT_EQ(state_at(m, t_kill), kEngaged);
  const auto* f = first_in_state_after(m, t_kill, kSafe);
  ASSERT_NE(f, nullptr);
  const double lat = ((*f)[1] - t_kill) * 1e3;
  // A stall of the master's loop between the kill and its detection delays it by up to its length.
  const double late_ms = stall_ms_in({&m}, t_kill, (*f)[1]);
  std::printf("kill -9 of the slave: master safe after %.2f ms (bound 50 ms + 1 cycle + stall in it %.2f ms)\n", lat,
              late_ms);
  RecordProperty("kill9_detection_ms", std::to_string(lat));
  EXPECT_LE(lat, 50.0 + 1.0 + late_ms);
  const auto mj = harness::read_json(dir + "/master.json");
  ASSERT_TRUE(mj.is_object());
  EXPECT_GE(mj["remote_restarts"].get<int>(), 1) << "the new slave's sequence restarts at 1";
  ASSERT_FALSE(mj["faults"].empty());
  EXPECT_THAT(mj["faults"].dump(), testing::AnyOf(testing::HasSubstr("liveliness_lost"), testing::HasSubstr("deadline_missed"),
                                                  testing::HasSubstr("stale_timeout")));
  // The master re-engaged with the new slave.
  bool reengaged = false;
  for (const auto& r : m.rows) if (r[1] > t_kill + 1.0 && static_cast<int>(r[2]) == kEngaged) reengaged = true;
  EXPECT_TRUE(reengaged);

  const Csv s = read_csv(dir + "/restart/slave.csv");
  ASSERT_GT(s.rows.size(), 1000u);
  int first_align = -1, first_engage = -1;
  for (std::size_t i = 0; i < s.rows.size(); ++i) {
    const int st = static_cast<int>(s.rows[i][2]);
    if (st == kAligning && first_align < 0) first_align = static_cast<int>(i);
    if (st == kEngaged && first_engage < 0) first_engage = static_cast<int>(i);
  }
  ASSERT_GE(first_align, 0);
  ASSERT_GT(first_engage, first_align) << "aligning (1) before engaged (2)";
  const double limit = 6.0;  // slave.safety.effort_limit in the config
  const int u0 = s.col("u0");
  double max_step = 0.0, max_abs = 0.0;
  for (std::size_t i = 0; i < s.rows.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      max_abs = std::max(max_abs, std::abs(s.rows[i][static_cast<std::size_t>(u0 + k)]));
      if (i > 0) max_step = std::max(max_step, std::abs(s.rows[i][static_cast<std::size_t>(u0 + k)] - s.rows[i - 1][static_cast<std::size_t>(u0 + k)]));
    }
  }
  // The master was away from the slave's start pose when it re-engaged: without alignment the
  // first engaged command would jump by about kp * that distance.
  const int rx0 = s.col("rx0"), x0 = s.col("x0");
  const double gap = std::abs(s.rows[static_cast<std::size_t>(first_align)][static_cast<std::size_t>(rx0)] -
                              s.rows[static_cast<std::size_t>(first_align)][static_cast<std::size_t>(x0)]);
  std::printf("restarted slave: aligning %d cycles, master-slave gap at start %.3f rad, max |u| %.3f V, "
              "max command step %.3f V (limit %.1f V)\n",
              first_engage - first_align, gap, max_abs, max_step, limit);
  RecordProperty("restart_max_step_V", std::to_string(max_step));
  EXPECT_LE(max_abs, limit + 1e-9);
  EXPECT_LT(max_step, limit);
}

// 3. 10^5 fuzzed samples (random values, NaN/Inf, huge values, replayed sequences, wrong session,
// stale and future stamps) written into a live slave's partition: every one rejected and counted
// by cause, no crash, no command outside the effort limit. Each sample is built with exactly the
// defect the validator's order reports first, so the expected counts are known per cause.
TEST(Safety, FuzzedSamplesIntoALiveSlaveAreAllRejectedAndCounted) {
  using teleop::node::Reject;
  harness::TempDir tmp;
  const std::string out = tmp.str("run");
  // The run lasts until every fuzzed sample has been taken (then SIGINT ends it), not a duration
  // guessed to outlast the writing, which a loaded host stretches (one such run ended with 69 % of
  // the samples not yet sent); 120 s is only the cap.
  write_text(tmp.str("fuzz.yaml"), scara_config(120.0));
  // Reliable, deep history: the node takes every sample (a best-effort keep-last reader would
  // legitimately overwrite some, and the counts could not be checked exactly). 10000 samples are
  // 500 ms of writing at 20 per ms: a stall of the slave shorter than that loses nothing.
  // The watchdog bounds long (500 ms): the counts are the subject, and 20 000 samples/s through
  // the slave's receive path can hold the master's samples back beyond the 30 ms lease with no
  // loop stall to show it (measured under a busy core: liveliness_lost, unexplained); the timing
  // of detection is the link-cut and kill -9 tests' subject.
  Proc run({bin("teleop"), "run", tmp.str("fuzz.yaml"), "--out", out, "--set", "dds.qos=reliable", "--set",
            "dds.depth=10000", "--set", "dds.deadline_ms=500", "--set", "dds.lease_ms=500", "--set",
            "master.stale_timeout_ms=500", "--set", "slave.stale_timeout_ms=500"},
           tmp.str("run.log"), true);
  ASSERT_TRUE(wait_for_state(out + "/slave.csv", kEngaged, 1.0, 30.0)) << harness::slurp(tmp.str("run.log"));
  const teleop::setup::ExperimentConfig cfg = teleop::setup::load_experiment(out + "/config.yaml", {});
  teleop::dds::Participant pp(teleop::setup::effective_domain(cfg), teleop::setup::cyclone_xml_for(cfg, teleop::setup::Participant::Netem));
  teleop::dds::Topic<teleop_msg_State> topic(pp, "teleop_state");
  const auto qos = teleop::dds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth);
  teleop::dds::Writer<teleop_msg_State> w(pp, topic, qos, teleop::setup::partitions_for(cfg).m2s_rx);
  ASSERT_TRUE(w.wait_matched(1, std::chrono::seconds(10)));

  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> any(-1e3, 1e3);
  std::uniform_int_distribution<int> kind(0, 5), field(0, 12), pick(0, 3);
  const double huge[] = {1e4, -1e7, 1e300, -1e300};          // |limit| 1e3 (position 100)
  const double huge_energy[] = {1e10, -1e12, 1e300, -1e300};  // |limit| 1e9
  const double bad[] = {NAN, INFINITY, -INFINITY, -NAN};
  std::map<Reject, std::uint64_t> expect;
  const int kN = 100000, kPerMs = 20;
  for (int i = 0; i < kN; ++i) {
    teleop::core::StateMsg m;
    const std::int64_t now = teleop::core::mono_ns();
    m.hdr.session_id = cfg.session_id;
    m.hdr.seq = (rng() >> 2) + 1'000'000'000ull;  // ahead of anything real: must fail on its own defect
    m.hdr.t_mono_ns = now;
    m.hdr.t_wall_ns = static_cast<std::int64_t>(rng() >> 1);
    m.hdr.echo_seq = rng();
    m.hdr.echo_t_mono_ns = static_cast<std::int64_t>(rng() >> 1);
    for (int k = 0; k < 3; ++k) {
      m.position[k] = any(rng) * 0.05;  // within max_abs_remote_position (100 rad)
      m.velocity[k] = any(rng);
      m.force[k] = any(rng);
      m.wave[k] = any(rng);
    }
    m.energy_J = any(rng);
    m.flags = static_cast<std::uint32_t>(rng());
    m.node_state = static_cast<std::uint32_t>(rng() % 5);
    double* fields[13] = {&m.position[0], &m.position[1], &m.position[2], &m.velocity[0], &m.velocity[1],
                          &m.velocity[2], &m.force[0],    &m.force[1],    &m.force[2],    &m.wave[0],
                          &m.wave[1],     &m.wave[2],     &m.energy_J};
    Reject r = Reject::WrongSession;
    switch (kind(rng)) {
      case 0:
        r = Reject::WrongSession;
        m.hdr.session_id = cfg.session_id ^ (1ull + (rng() >> 1));
        if (pick(rng) == 0) *fields[field(rng)] = bad[pick(rng)];  // other defects too: session first
        break;
      case 1:
        r = Reject::NotFinite;
        *fields[field(rng)] = bad[pick(rng)];
        break;
      case 2: {
        r = Reject::OutOfRange;
        const int f = field(rng);
        if (pick(rng) == 0) m.node_state = 5u + static_cast<std::uint32_t>(rng() % 1000u);
        else *fields[f] = f == 12 ? huge_energy[pick(rng)] : huge[pick(rng)];
        break;
      }
      case 3:
        r = Reject::OldSequence;  // a replay: low sequence number, old stamp
        m.hdr.seq = rng() % 2;
        m.hdr.t_mono_ns = now - 500'000'000 - static_cast<std::int64_t>(rng() % 2'000'000'000ull);
        break;
      case 4:
        r = Reject::TooOld;  // 30..60 s old (max_age_s 5)
        m.hdr.t_mono_ns = now - 30'000'000'000 - static_cast<std::int64_t>(rng() % 30'000'000'000ull);
        break;
      default:
        r = Reject::FutureStamp;  // 1..10 s ahead (max_future_s 0.01)
        m.hdr.t_mono_ns = now + 1'000'000'000 + static_cast<std::int64_t>(rng() % 9'000'000'000ull);
        break;
    }
    ++expect[r];
    ASSERT_TRUE(w.write(teleop::dds::to_dds(m)));
    if (i % kPerMs == kPerMs - 1) teleop::core::sleep_until_ns(now + 1'000'000);
  }
  // Every sample acknowledged: in the slave's reader cache (bounded by 30 s) ...
  ASSERT_EQ(dds_wait_for_acks(w.handle(), DDS_SECS(30)), DDS_RETCODE_OK) << "fuzzed samples not acknowledged in 30 s";
  // ... and taken: the slave logged a cycle after that (it takes its whole cache every cycle).
  const double t_acked = static_cast<double>(teleop::core::mono_ns()) * 1e-9;
  ASSERT_TRUE(harness::wait_until(
      [&] {
        const Csv c = read_csv(out + "/slave.csv");
        return !c.rows.empty() && c.rows.back()[1] > t_acked + 0.002;
      },
      10))
      << harness::slurp(tmp.str("run.log"));
  ASSERT_EQ(kill(run.pid, SIGINT), 0);
  const int rc = run.wait(60);
  EXPECT_TRUE(rc == 0 || rc == 1) << harness::slurp(tmp.str("run.log"));
  // An interrupted run is not a completed one (FAILED says so), but it still explains itself.
  EXPECT_TRUE(std::filesystem::exists(out + "/metrics.json")) << harness::slurp(out + "/FAILED");
  // Faults: the interrupt's (stop signal, and the master's e-stop to the slave) and only those
  // host stalls explain: a rejected sample is counted, never a fault.
  const auto audit = harness::audit_faults(out, {"stop signal", "e-stop message"});
  EXPECT_TRUE(audit.all_explained()) << audit.text();
  const auto sj = harness::read_json(out + "/slave.json");
  ASSERT_TRUE(sj.is_object()) << harness::slurp(tmp.str("run.log"));
  std::uint64_t total = 0;
  std::string counts;
  for (int k = 0; k < static_cast<int>(Reject::Count); ++k) {
    const auto r = static_cast<Reject>(k);
    const std::uint64_t got = sj["rejected"][teleop::node::to_string(r)].get<std::uint64_t>();
    total += got;
    counts += std::string(" ") + teleop::node::to_string(r) + "=" + std::to_string(got);
    EXPECT_EQ(got, expect[r]) << teleop::node::to_string(r);
  }
  std::printf("fuzz: %d samples written, %llu rejected:%s; slave accepted %llu (the master's)\n", kN,
              static_cast<unsigned long long>(total), counts.c_str(), static_cast<unsigned long long>(sj["accepted"].get<std::uint64_t>()));
  EXPECT_EQ(total, static_cast<std::uint64_t>(kN));
  const auto mj = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(mj.is_object());
  std::uint64_t in_metrics = 0;
  for (const auto& [k, v] : mj["rejected"]["slave"].items()) in_metrics += v.get<std::uint64_t>();
  EXPECT_EQ(in_metrics, static_cast<std::uint64_t>(kN)) << mj["rejected"].dump();
  const Csv s = read_csv(out + "/slave.csv");
  ASSERT_GT(s.rows.size(), 5000u);
  EXPECT_EQ(s.bad_lines, 0u);
  const int u0 = s.col("u0"), rs = s.col("r_seq");
  double max_abs = 0.0, max_seq = 0.0;
  for (const auto& r : s.rows) {
    for (int k = 0; k < 3; ++k) max_abs = std::max(max_abs, std::abs(r[static_cast<std::size_t>(u0 + k)]));
    max_seq = std::max(max_seq, r[static_cast<std::size_t>(rs)]);
  }
  EXPECT_LE(max_abs, 6.0 + 1e-9) << "slave.safety.effort_limit";
  EXPECT_LT(max_seq, 1e9) << "no fuzzed sample ever became the remote view";
}

// 4. SIGKILL of both nodes in the middle of a run: every CSV line that was written parses, and
// the logs reach to within flush_ms (100 ms) of the kill.
TEST(Safety, SigkillMidRunLeavesReadableLogsUpToTheLastFlush) {
  harness::TempDir tmp;
  const std::string dir = tmp.str("run");
  std::filesystem::create_directories(dir);
  write_text(dir + "/config.yaml", scara_config(20.0, "", "", fresh_session()));
  const std::vector<std::string> args = {"--config", dir + "/config.yaml", "--out", dir};
  auto with = [](std::string exe, std::vector<std::string> a) { a.insert(a.begin(), exe); return a; };
  Proc slave(with(bin("teleop-slave"), args), dir + "/slave.log");
  Proc master(with(bin("teleop-master"), args), dir + "/master.log");
  ASSERT_TRUE(wait_for_state(dir + "/master.csv", kEngaged, 1.5, 20.0)) << harness::slurp(dir + "/master.log");
  const double t_kill = static_cast<double>(teleop::core::mono_ns()) * 1e-9;
  kill(master.pid, SIGKILL);
  kill(slave.pid, SIGKILL);
  EXPECT_EQ(master.wait(5), 128 + SIGKILL);
  EXPECT_EQ(slave.wait(5), 128 + SIGKILL);
  for (const char* n : {"master", "slave"}) {
    const Csv c = read_csv(dir + "/" + n + ".csv");
    ASSERT_EQ(c.header.size(), teleop::node::Node::columns().size()) << n;
    EXPECT_EQ(c.bad_lines, 0u) << n;
    ASSERT_FALSE(c.rows.empty()) << n;
    const double missing_ms = (t_kill - c.rows.back()[1]) * 1e3;
    std::printf("SIGKILL: %s.csv has %zu rows, the last %.1f ms before the kill%s\n", n, c.rows.size(), missing_ms,
                c.ends_with_newline ? "" : " (plus an unterminated line)");
    // The logger's contract: a kill loses at most the rows of the last flush_ms (100). Plus 50 ms
    // for the writer thread's wake-up (SCHED_OTHER: a scheduler latency under load) and a loop
    // stall in the log's last 250 ms (no rows were made while the host held the loop).
    const double stall = stall_ms_in({&c}, t_kill - 0.25, t_kill);
    EXPECT_LE(missing_ms, 100.0 + 50.0 + stall) << n << ", stall at the end " << stall << " ms";
  }
}

// 6a. An experiment-control ESTOP message: both nodes safe (their last logged cycle), the run
// ends at once and cleanly (the nodes exit 0, metrics.json is written; the e-stop is a fault).
TEST(Safety, EstopMessageBringsBothNodesSafeAndEndsTheRunCleanly) {
  harness::TempDir tmp;
  const std::string out = tmp.str("run");
  write_text(tmp.str("e.yaml"), scara_config(30.0));
  Proc run({bin("teleop"), "run", tmp.str("e.yaml"), "--out", out}, tmp.str("run.log"), true);
  ASSERT_TRUE(wait_for_state(out + "/slave.csv", kEngaged, 1.0, 30.0)) << harness::slurp(tmp.str("run.log"));
  ASSERT_TRUE(wait_for_state(out + "/master.csv", kEngaged, 1.0, 30.0)) << harness::slurp(tmp.str("run.log"));
  {
    const auto cfg = teleop::setup::load_experiment(out + "/config.yaml", {});
    teleop::dds::Participant pp(teleop::setup::effective_domain(cfg), teleop::setup::cyclone_xml_for(cfg, teleop::setup::Participant::Netem));
    teleop::dds::Topic<teleop_msg_Control> topic(pp, "teleop_control");
    const auto qos = teleop::dds::make_qos_profile("reliable", 1e6, 1e6, 16);  // as live.cpp
    teleop::dds::Writer<teleop_msg_Control> w(pp, topic, qos, teleop::setup::partitions_for(cfg).control);
    ASSERT_TRUE(w.wait_matched(2, std::chrono::seconds(10)));  // master and slave
    teleop::core::ControlMsg c;
    c.seq = 1;
    c.session_id = cfg.session_id;
    c.t_mono_ns = teleop::core::mono_ns();
    c.command = teleop::core::ControlCommand::Estop;
    ASSERT_TRUE(w.write(teleop::dds::to_dds(c)));
    dds_wait_for_acks(w.handle(), DDS_SECS(5));
  }
  const std::int64_t t_sent = teleop::core::mono_ns();
  const int rc = run.wait(30);
  const double took_s = static_cast<double>(teleop::core::mono_ns() - t_sent) * 1e-9;
  EXPECT_EQ(rc, 1) << "ran, but e-stopped: a fault\n" << harness::slurp(tmp.str("run.log"));
  EXPECT_LT(took_s, 10.0) << "the 30 s run ended on the e-stop";
  EXPECT_FALSE(std::filesystem::exists(out + "/FAILED")) << harness::slurp(out + "/FAILED");
  EXPECT_TRUE(std::filesystem::exists(out + "/metrics.json"));
  for (const char* n : {"master", "slave"}) {
    const auto j = harness::read_json(out + "/" + n + ".json");
    ASSERT_TRUE(j.is_object()) << n;
    EXPECT_EQ(j["final_state"], "safe") << n;
    bool estop = false;
    for (const auto& f : j["faults"]) estop |= f["cause"].get<std::string>().find("e-stop message") != std::string::npos;
    EXPECT_TRUE(estop) << n << ": " << j["faults"].dump();
    const Csv c = read_csv(out + "/" + n + ".csv");
    EXPECT_EQ(c.bad_lines, 0u);
    EXPECT_TRUE(c.ends_with_newline);
    ASSERT_FALSE(c.rows.empty());
    EXPECT_EQ(static_cast<int>(c.rows.back()[2]), kSafe) << n;
  }
}

// 6b. SIGINT to `teleop run`: both nodes end in safe, exit cleanly, logs intact.
TEST(Safety, SigintToTeleopRunEndsBothNodesSafeWithIntactLogs) {
  harness::TempDir tmp;
  const std::string out = tmp.str("run");
  write_text(tmp.str("i.yaml"), scara_config(30.0));
  Proc run({bin("teleop"), "run", tmp.str("i.yaml"), "--out", out}, tmp.str("run.log"), true);
  ASSERT_TRUE(wait_for_state(out + "/master.csv", kEngaged, 1.0, 30.0)) << harness::slurp(tmp.str("run.log"));
  kill(run.pid, SIGINT);
  const int rc = run.wait(30);
  EXPECT_TRUE(rc == 0 || rc == 1) << harness::slurp(tmp.str("run.log"));
  EXPECT_TRUE(std::filesystem::exists(out + "/metrics.json")) << harness::slurp(tmp.str("run.log"));
  for (const char* n : {"master", "slave"}) {
    const auto j = harness::read_json(out + "/" + n + ".json");
    ASSERT_TRUE(j.is_object()) << n << " summary missing: the node did not exit cleanly";
    EXPECT_EQ(j["final_state"], "safe") << n;
    const Csv c = read_csv(out + "/" + n + ".csv");
    EXPECT_EQ(c.bad_lines, 0u);
    EXPECT_TRUE(c.ends_with_newline);
    ASSERT_FALSE(c.rows.empty());
    EXPECT_EQ(static_cast<int>(c.rows.back()[2]), kSafe) << n;
  }
  const auto mj = harness::read_json(out + "/master.json");
  EXPECT_TRUE(mj["interrupted"].get<bool>());
}

// 6c. Two SIGINTs, as from a terminal's Ctrl-C twice (to the whole process group): everything
// exits at once, and the logs hold only complete, parseable lines.
TEST(Safety, SecondSigintExitsAtOnceWithoutCorruptingLogs) {
  harness::TempDir tmp;
  const std::string out = tmp.str("run");
  write_text(tmp.str("ii.yaml"), scara_config(30.0));
  Proc run({bin("teleop"), "run", tmp.str("ii.yaml"), "--out", out}, tmp.str("run.log"), /*own_group=*/true);
  ASSERT_GT(run.pid, 0);
  ASSERT_TRUE(wait_for_state(out + "/master.csv", kEngaged, 1.0, 30.0)) << harness::slurp(tmp.str("run.log"));
  {
    // The second SIGINT once `teleop run` has taken the first (bounded by 5 s): sent while the
    // first is still pending, the kernel merges the two into one, a clean stop (seen under load).
    // And soon after: a clean stop takes tens of ms, and this SCHED_OTHER process, waking from its
    // poll, can be kept off the CPU that long by a loaded host. SCHED_FIFO (below the nodes'
    // loops) for these lines where permitted.
    sched_param old_sp{};
    int old_policy = SCHED_OTHER;
    pthread_getschedparam(pthread_self(), &old_policy, &old_sp);
    sched_param fifo{};
    fifo.sched_priority = 20;
    const bool raised = pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo) == 0;
    kill(-run.pid, SIGINT);
    const bool taken = harness::signal_taken(run.pid, SIGINT, 5.0);
    kill(-run.pid, SIGINT);
    if (raised) pthread_setschedparam(pthread_self(), old_policy, &old_sp);
    EXPECT_TRUE(taken) << "the first SIGINT still pending after 5 s";
  }
  const std::int64_t t_sig = teleop::core::mono_ns();
  const int rc = run.wait(10);
  EXPECT_EQ(rc, 130) << harness::slurp(tmp.str("run.log"));
  // The nodes are the run's children, in its process group: wait for the group to be gone.
  while (kill(-run.pid, 0) == 0 && teleop::core::mono_ns() - t_sig < 10'000'000'000) sleep_s(0.01);
  const bool group_gone = kill(-run.pid, 0) != 0;
  if (!group_gone) kill(-run.pid, SIGKILL);
  EXPECT_TRUE(group_gone) << "a node outlived the second SIGINT by 10 s";
  for (const char* n : {"master", "slave"}) {
    const Csv c = read_csv(out + "/" + n + ".csv");
    EXPECT_EQ(c.header.size(), teleop::node::Node::columns().size()) << n;
    EXPECT_EQ(c.bad_lines, 0u) << n;
    EXPECT_TRUE(c.ends_with_newline) << n;
    EXPECT_GT(c.rows.size(), 500u) << n;
  }
}
