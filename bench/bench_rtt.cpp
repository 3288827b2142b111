// bench-rtt: teleop's DDS round trip with the real State type and QoS profile, against ddsperf's
// ping-pong with the same payload size, both on the localhost profile in a private domain.
//
// Project side: a "master" (this process) writes State on partition m2s; a "slave" echo (a forked
// child, so two processes as in a real run) takes it and republishes on s2m with the echo fields
// filled; the master computes RTT = arrival - echo_t_mono_ns (its own send stamp, echoed), the
// echo's hold time included, as ddsperf's pong's is. One sample in flight at a time, as ddsperf's
// ping does. Measured twice: with Reader::on_data (the sample handled on Cyclone's delivery thread,
// ddsperf's default "listener" mode: the headline and the ratio) and with Reader::wait + take on an
// application thread (one extra thread wake-up per hop; measured here at about 2x the listener's
// median, as `ddsperf ping waitset` is against its listener).
// Baseline: `ddsperf [-u] ping size 168` + `ddsperf pong` (two processes, ddsperf found in PATH),
// same Cyclone XML via CYCLONEDDS_URI, ddsperf's -D = --seconds + 2 (it prints nothing for its
// first second, the discovery).
// Both sides get the same statistics: ddsperf prints half the round trip's percentiles once per
// second of run; we double them, and cut our own samples into seconds of run (by send time) and take
// each second's percentiles the same way; on both sides the first second (discovery, warm-up) is
// dropped and the per-second p50/p99 are averaged weighted by the seconds' counts (max: the largest).
// The pooled percentiles of our samples are printed beside, for information.
// --rate-hz paces both sides (e.g. 1000, a teleop loop) instead of pinging back-to-back.
// Phase-lock pass (default on, --no-phase-lock drops it): the real nodes (`teleop run
// examples/scara_pid.yaml`, 1 kHz) with dds.phase_lock, tuned (spin 150 us, Cyclone threads at 90)
// and with the defaults, and without phase lock; the master's round trip at use (the time its
// controller steps with the slave's reply minus the stamp of its own sample that reply answers)
// against `ddsperf ping 1000Hz` in the same run, the same statistics; target p50 <= 3x.
// --security: the same project round trip with DDS Security (authenticated participants,
// encrypted payload, signed submessages: deploy/security/make-credentials.sh's governance) against
// without it, in the same run; "project" is the secured one, "baseline" the unsecured one, and
// ddsperf is not run. Credentials: --credentials DIR (identities master and slave), else made
// into a temporary directory with deploy/security/make-credentials.sh (found from the current
// directory or two levels above this executable, i.e. a build dir inside the source tree).
// Targets, verdict and exit code: bench/verdict.hpp (docs/benchmarks.md).
// Bounded: ddsperf <= seconds + 8 s, each project pass <= seconds + 1 s plus matching; children
// are ended by PID (and the echo also dies with us through PR_SET_PDEATHSIG).
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "teleop/core/time.hpp"
#include "teleop/dds/dds.hpp"
#include "child.hpp"
#include "table.hpp"
#include "machine.hpp"
#include "verdict.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
namespace tdds = teleop::dds;
using teleop::core::mono_ns;

/// ddsperf from PATH (as a user would run it); empty when it is not there.
std::string find_in_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const std::string c = dir + "/" + name;
    if (access(c.c_str(), X_OK) == 0) return c;
  }
  return {};
}

struct Stats {
  double p50_us = teleop::bench::kNotMeasured, p99_us = teleop::bench::kNotMeasured,
         max_us = teleop::bench::kNotMeasured;
  std::size_t samples = 0;
};

/// Nearest rank of a sorted vector (NaN when empty).
double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return teleop::bench::kNotMeasured;
  const auto idx = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(idx, sorted.size() - 1)];
}

/// One second of run: its percentiles and count (ddsperf's line, or a second of our samples).
struct Row {
  double p50_us, p99_us, max_us, n;
};

/// The statistics both sides get: the first second dropped, the per-second percentiles weighted
/// by their counts, the max of the maxima.
Stats combine_rows(std::vector<Row> rows) {
  Stats s;
  if (!rows.empty()) rows.erase(rows.begin());
  double w = 0, p50 = 0, p99 = 0, mx = 0;
  for (const auto& r : rows) {
    if (r.n <= 0) continue;
    w += r.n;
    p50 += r.p50_us * r.n;
    p99 += r.p99_us * r.n;
    mx = std::max(mx, r.max_us);
  }
  if (w <= 0) return s;
  s.p50_us = p50 / w;
  s.p99_us = p99 / w;
  s.max_us = mx;
  s.samples = static_cast<std::size_t>(w);
  return s;
}

/// A measured round trip: when it was sent (CLOCK_MONOTONIC) and how long it took.
struct Sample {
  std::int64_t t_send_ns;
  double value_us;
};

/// Our samples cut into seconds of run from t0 (by send time), each second's nearest-rank
/// percentiles, as ddsperf prints them.
std::vector<Row> rows_per_second(const std::vector<Sample>& samples, std::int64_t t0) {
  std::vector<std::vector<double>> buckets;
  for (const auto& s : samples) {
    if (s.t_send_ns < t0) continue;
    const auto b = static_cast<std::size_t>((s.t_send_ns - t0) / 1'000'000'000);
    if (buckets.size() <= b) buckets.resize(b + 1);
    buckets[b].push_back(s.value_us);
  }
  std::vector<Row> rows;
  for (auto& b : buckets) {
    std::sort(b.begin(), b.end());
    rows.push_back({percentile(b, 0.50), percentile(b, 0.99), b.empty() ? 0.0 : b.back(),
                    static_cast<double>(b.size())});
  }
  return rows;
}

/// Every sample in one pool (information only: ddsperf gives no such figure).
Stats pooled(const std::vector<Sample>& samples) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (const auto& s : samples) v.push_back(s.value_us);
  std::sort(v.begin(), v.end());
  Stats st;
  st.samples = v.size();
  st.p50_us = percentile(v, 0.50);
  st.p99_us = percentile(v, 0.99);
  st.max_us = v.empty() ? teleop::bench::kNotMeasured : v.back();
  return st;
}

// ---------------------------------------------------------------------------------------------
// Child processes, always ended by PID.

using teleop::bench::Child;

// fifo_priority > 0: the child starts SCHED_FIFO at that priority (EPERM when not permitted).
Child spawn(const std::vector<std::string>& args, const std::string& env_extra, const std::string& out_path,
            int fifo_priority = 0) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) {
    if (std::string_view(*e).rfind("CYCLONEDDS_URI=", 0) != 0) envp.push_back(*e);
  }
  envp.push_back(const_cast<char*>(env_extra.c_str()));
  envp.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  if (fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = fifo_priority;
    posix_spawnattr_setschedpolicy(&attr, SCHED_FIFO);
    posix_spawnattr_setschedparam(&attr, &sp);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSCHEDULER);
  }
  Child c;
  const int rc = posix_spawn(&c.pid, args[0].c_str(), &fa, &attr, argv.data(), envp.data());
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&fa);
  if (rc == EPERM && fifo_priority > 0) throw std::system_error(rc, std::generic_category(), "SCHED_FIFO for " + args[0]);
  if (rc != 0) {
    c.pid = -1;
    throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(rc));
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Baseline: ddsperf ping-pong.

struct Baseline {
  Stats rtt;
  std::string error;   // empty when it ran
  std::string policy = "SCHED_OTHER";  // what ddsperf's processes ran at
};

// fifo_priority > 0: both ddsperf processes SCHED_FIFO at that priority, as the project side they
// are compared with (falls back to SCHED_OTHER, said in `policy`, where this process may not).
Baseline run_ddsperf(std::uint32_t domain, const std::string& uri_file, bool best_effort, std::size_t size,
                     int seconds, double rate_hz, const std::string& tmp_prefix, int fifo_priority = 0) {
  Baseline b;
  const std::string ddsperf = find_in_path("ddsperf");
  if (ddsperf.empty()) {
    b.error = "ddsperf not found in PATH (Debian package cyclonedds-tools)";
    return b;
  }
  const std::string env = "CYCLONEDDS_URI=file://" + uri_file;
  const std::string dom = std::to_string(domain);
  std::vector<std::string> common{ddsperf};
  if (best_effort) common.push_back("-u");
  common.insert(common.end(), {"-i", dom});
  std::vector<std::string> pong = common;
  pong.insert(pong.end(), {"-D", std::to_string(seconds + 9), "pong"});
  // -W is rejected by 0.10.2: -Qinitwait/-Qminmatch make ping wait for pong before starting.
  std::vector<std::string> ping = common;
  // ddsperf prints no line for its first second (discovery), then one per second: -D seconds + 2
  // gives seconds + 1 lines, the first of which (the first second of pinging) is dropped.
  ping.insert(ping.end(), {"-D", std::to_string(seconds + 2), "-Qminmatch:1", "-Qinitwait:5", "ping"});
  if (rate_hz > 0) ping.push_back(std::to_string(static_cast<long>(rate_hz)) + "Hz");
  ping.insert(ping.end(), {"size", std::to_string(size)});
  int prio = fifo_priority;
  auto start = [&](const std::vector<std::string>& args, const std::string& log) {
    if (prio > 0) {
      try {
        return spawn(args, env, log, prio);
      } catch (const std::system_error&) {
        prio = 0;
        b.policy = "SCHED_OTHER (SCHED_FIFO refused)";
      }
    }
    return spawn(args, env, log);
  };
  Child pong_p = start(pong, tmp_prefix + "-pong.log");
  Child ping_p = start(ping, tmp_prefix + "-ping.log");
  if (prio > 0) b.policy = "SCHED_FIFO/" + std::to_string(prio);
  const bool ok = ping_p.wait_exit(std::chrono::seconds(seconds + 8));
  pong_p.stop();
  std::ifstream in(tmp_prefix + "-ping.log");
  std::string line;
  // "[pid] 2.000  host:pid size 168 mean 18.1us min 10.6us 50% 17.5us 90% 18.9us 99% 36.2us max 984.9us cnt 27473"
  const std::regex re(R"(size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+))");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, re)) {
      // ddsperf prints half the round trip.
      rows.push_back({2.0 * std::stod(m[4]), 2.0 * std::stod(m[6]), 2.0 * std::stod(m[7]), std::stod(m[8])});
    }
  }
  std::remove((tmp_prefix + "-ping.log").c_str());
  std::remove((tmp_prefix + "-pong.log").c_str());
  b.rtt = combine_rows(rows);
  if (b.rtt.samples == 0) {
    b.error = ok ? "ddsperf printed no latency line after its first second"
                 : "ddsperf ping did not finish within " + std::to_string(seconds + 8) + " s";
  }
  return b;
}

// ---------------------------------------------------------------------------------------------
// Project: master (this process) and slave echo (forked child). Two receive paths, each with
// its own pair of partitions in the same domain:
//  - listener: Reader::on_data, the sample handled on Cyclone's delivery thread (as ddsperf's
//    default mode does) - what a relay or an event-driven node gets;
//  - waitset:  Reader::wait + take on an application thread - one more thread wake-up per hop.

enum class Mode { Listener, Waitset };
// Under teleop/ as a run's partitions are (the credentials permit teleop/*).
std::string m2s_of(Mode m) { return m == Mode::Listener ? "teleop/bench-rtt/m2s" : "teleop/bench-rtt/m2s.ws"; }
std::string s2m_of(Mode m) { return m == Mode::Listener ? "teleop/bench-rtt/s2m" : "teleop/bench-rtt/s2m.ws"; }

// The slave's answer: its own header, the echo of the master's stamp and how long it held it.
void fill_echo(const teleop_msg_State& in, std::uint64_t seq, std::int64_t t_rx, teleop_msg_State& out) {
  out = in;  // a real slave would put its own state here; the echo is what is measured
  out.hdr.seq = seq;
  out.hdr.echo_seq = in.hdr.seq;
  out.hdr.echo_t_mono_ns = in.hdr.t_mono_ns;
  const std::int64_t t_tx = mono_ns();
  out.hdr.t_mono_ns = t_tx;
  out.hdr.echo_hold_ns = t_tx - t_rx;
}

[[noreturn]] void run_echo(std::uint32_t domain, const std::string& xml, const tdds::QosProfile& qos,
                           double max_runtime_s) {
  prctl(PR_SET_PDEATHSIG, SIGKILL);  // dies with the master, whatever happens to it
  try {
    tdds::Participant pp(domain, xml);
    tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");  // the nodes' topic (permitted by the credentials)
    // Listener echo. Everything the callback uses is declared before the reader, so it outlives
    // the reader (whose deletion waits for a running callback).
    tdds::Writer<teleop_msg_State> wr_l(pp, topic, qos, s2m_of(Mode::Listener));
    std::uint64_t seq_l = 0;
    tdds::Reader<teleop_msg_State> rd_l(pp, topic, qos, m2s_of(Mode::Listener));
    rd_l.on_data([&] {
      const std::int64_t t_rx = mono_ns();
      teleop_msg_State in{}, out{};
      if (!rd_l.take_latest(in)) return;
      fill_echo(in, ++seq_l, t_rx, out);
      (void)wr_l.write(out);
    });
    // Waitset echo, on this thread.
    tdds::Reader<teleop_msg_State> rd_w(pp, topic, qos, m2s_of(Mode::Waitset));
    tdds::Writer<teleop_msg_State> wr_w(pp, topic, qos, s2m_of(Mode::Waitset));
    teleop_msg_State in{}, out{};
    std::uint64_t seq_w = 0;
    const std::int64_t end = mono_ns() + teleop::core::s_to_ns(max_runtime_s);
    while (mono_ns() < end) {
      if (!rd_w.wait(100ms)) continue;
      const std::int64_t t_rx = mono_ns();
      if (!rd_w.take_latest(in)) continue;
      fill_echo(in, ++seq_w, t_rx, out);
      (void)wr_w.write(out);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-rtt echo: %s\n", e.what());
    std::_Exit(1);
  }
  std::_Exit(0);
}

struct ProjectResult {
  std::vector<Sample> rtt;       // every round trip measured (send stamp, arrival - send stamp)
  std::vector<double> hold_us;   // the echo's hold time of each (inside the round trip)
  std::int64_t t0 = 0;           // start of the pass: seconds of run count from here
  std::size_t lost = 0;
  std::string error;
  Stats stats;  // ddsperf's statistics (per second, first dropped): the compared figure
  Stats pool;   // every sample pooled, for information
};

void finish(ProjectResult& r) {
  r.stats = combine_rows(rows_per_second(r.rtt, r.t0));
  r.pool = pooled(r.rtt);
  if (r.error.empty() && r.stats.samples == 0) r.error = "no round trip after the first second of the pass";
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return percentile(v, 0.5);
}

// One ping in flight; the next one is sent from the listener on the echo's arrival (ddsperf's
// ping does the same). This thread only watches: a best-effort loss stalls the chain, and after
// 100 ms without progress it sends a new ping and counts the loss.
// With period_ns > 0 this thread sends instead, one ping per period (absolute-time sleeps), and a
// ping whose echo has not come by the next one counts as lost.
ProjectResult ping_listener(tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic, const tdds::QosProfile& qos,
                            double run_s, std::int64_t period_ns) {
  // Everything the listener uses is declared before the reader: the reader goes first, and its
  // deletion waits for a callback in progress.
  ProjectResult res;
  res.rtt.reserve(static_cast<std::size_t>(run_s * (period_ns > 0 ? 1e9 / static_cast<double>(period_ns) : 40000.0)));
  std::mutex mu;  // uncontended except when the watcher re-pings
  std::uint64_t seq = 0;
  bool stopping = false;
  std::uint64_t last_echo = 0, received = 0;
  std::atomic<std::uint64_t> progress{0};
  teleop_msg_State out{};
  out.hdr.session_id = static_cast<std::uint64_t>(getpid());
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, m2s_of(Mode::Listener));
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, s2m_of(Mode::Listener));
  if (!wr.wait_matched(1, 5s) || !rd.wait_matched(1, 5s)) {
    res.error = "the echo process did not match within 5 s";
    return res;
  }
  auto send_next = [&] {  // with mu held
    out.hdr.seq = ++seq;
    out.hdr.t_mono_ns = mono_ns();
    out.hdr.t_wall_ns = teleop::core::wall_ns();
    (void)wr.write(out);
  };
  rd.on_data([&] {
    teleop_msg_State in{};
    if (!rd.take_latest(in)) return;
    const std::int64_t t_rx = mono_ns();
    std::lock_guard<std::mutex> lock(mu);
    // Back-to-back: only the echo of the ping in flight (a late echo of a lost round is skipped).
    // Paced: every echo newer than the last counts; its own stamps make a late one still exact.
    if (stopping || (period_ns == 0 ? in.hdr.echo_seq != seq : in.hdr.echo_seq <= last_echo)) return;
    last_echo = in.hdr.echo_seq;
    ++received;
    res.rtt.push_back({in.hdr.echo_t_mono_ns, static_cast<double>(t_rx - in.hdr.echo_t_mono_ns) * 1e-3});
    res.hold_us.push_back(static_cast<double>(in.hdr.echo_hold_ns) * 1e-3);
    progress.store(received, std::memory_order_relaxed);
    if (period_ns == 0) send_next();
  });
  res.t0 = mono_ns();
  const std::int64_t t_end = res.t0 + teleop::core::s_to_ns(run_s);
  if (period_ns > 0) {
    for (std::int64_t i = 0; mono_ns() < t_end; ++i) {
      const timespec at = teleop::core::to_timespec(res.t0 + i * period_ns);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
      std::lock_guard<std::mutex> lock(mu);
      send_next();
    }
    std::this_thread::sleep_for(20ms);  // the last echo
  } else {
    {
      std::lock_guard<std::mutex> lock(mu);
      send_next();
    }
    std::uint64_t seen = 0;
    while (mono_ns() < t_end) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(100'000'000, t_end - mono_ns())));
      const std::uint64_t p = progress.load(std::memory_order_relaxed);
      if (p == seen && mono_ns() < t_end) {
        std::lock_guard<std::mutex> lock(mu);
        ++res.lost;
        send_next();
      }
      seen = p;
    }
  }
  std::lock_guard<std::mutex> lock(mu);
  stopping = true;  // stops the listener from sending while the reader goes away
  if (period_ns > 0) res.lost = static_cast<std::size_t>(seq - received);
  ProjectResult copy = res;
  finish(copy);
  return copy;
}

ProjectResult ping_waitset(tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic, const tdds::QosProfile& qos,
                           double run_s, std::int64_t period_ns) {
  ProjectResult res;
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, m2s_of(Mode::Waitset));
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, s2m_of(Mode::Waitset));
  if (!wr.wait_matched(1, 5s) || !rd.wait_matched(1, 5s)) {
    res.error = "the echo process did not match within 5 s";
    return res;
  }
  teleop_msg_State out{}, in{};
  out.hdr.session_id = static_cast<std::uint64_t>(getpid());
  std::uint64_t seq = 0;
  res.t0 = mono_ns();
  const std::int64_t t_end = res.t0 + teleop::core::s_to_ns(run_s);
  for (std::int64_t i = 0; mono_ns() < t_end; ++i) {
    if (period_ns > 0) {
      const timespec at = teleop::core::to_timespec(res.t0 + i * period_ns);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
    }
    out.hdr.seq = ++seq;
    out.hdr.t_mono_ns = mono_ns();
    out.hdr.t_wall_ns = teleop::core::wall_ns();
    if (!wr.write(out)) {
      ++res.lost;
      continue;
    }
    // Wait for this sample's echo (late echoes of a lost round are skipped); a loss costs 100 ms.
    const std::int64_t give_up = mono_ns() + (period_ns > 0 ? period_ns : 100'000'000);
    bool got = false;
    while (!got) {
      const std::int64_t left = give_up - mono_ns();
      if (left <= 0) break;
      if (!rd.wait(std::chrono::nanoseconds(left))) continue;
      if (rd.take_latest(in) && in.hdr.echo_seq == seq) got = true;
    }
    const std::int64_t t_rx = mono_ns();
    if (!got) {
      ++res.lost;
      continue;
    }
    res.rtt.push_back({in.hdr.echo_t_mono_ns, static_cast<double>(t_rx - in.hdr.echo_t_mono_ns) * 1e-3});
    res.hold_us.push_back(static_cast<double>(in.hdr.echo_hold_ns) * 1e-3);
  }
  finish(res);
  return res;
}

struct ProjectRuns {
  ProjectResult listener, waitset;
};

// `xml` for this process (the master), `echo_xml` for the echo (they differ in the identity
// when secured). Each pass runs seconds + 1 s after matching, as ddsperf pings, the first second dropped.
ProjectRuns run_project(std::uint32_t domain, const std::string& xml, const std::string& echo_xml,
                        const tdds::QosProfile& qos, int seconds, std::int64_t period_ns) {
  ProjectRuns runs;
  Child echo;
  std::fflush(nullptr);
  // Fork with no participant of ours alive: the child starts Cyclone from scratch.
  echo.pid = fork();
  if (echo.pid < 0) throw std::runtime_error("fork failed");
  if (echo.pid == 0) run_echo(domain, echo_xml, qos, 2.0 * (seconds + 1) + 15.0);
  {
    tdds::Participant pp(domain, xml);
    tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");  // the nodes' topic (permitted by the credentials)
    runs.listener = ping_listener(pp, topic, qos, seconds + 1.0, period_ns);
    runs.waitset = ping_waitset(pp, topic, qos, seconds + 1.0, period_ns);
  }
  echo.stop();
  return runs;
}

// Credentials for --security: DIR given, or made with the project's script into a temporary
// directory (removed by the destructor).
struct Credentials {
  std::string dir;
  bool temporary = false;
  Credentials() = default;
  Credentials(const Credentials&) = delete;
  Credentials& operator=(const Credentials&) = delete;
  ~Credentials() {
    if (temporary) {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  }
};

std::string find_credentials_script() {
  namespace fs = std::filesystem;
  const fs::path rel = "deploy/security/make-credentials.sh";
  std::error_code ec;
  if (fs::is_regular_file(rel, ec)) return fs::absolute(rel, ec).string();
  char exe[PATH_MAX] = {};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    const fs::path p = fs::path(std::string(exe, static_cast<std::size_t>(n))).parent_path().parent_path().parent_path() / rel;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return {};
}

void make_credentials(Credentials& c, const std::string& given, const std::string& tmp_prefix) {
  if (!given.empty()) {
    c.dir = given;
    return;
  }
  const std::string script = find_credentials_script();
  if (script.empty()) {
    throw std::runtime_error("--security: deploy/security/make-credentials.sh not found; run from the source tree or "
                             "pass --credentials DIR");
  }
  c.dir = tmp_prefix + "-cred";
  c.temporary = true;
  Child mk = spawn({"/bin/bash", script, c.dir, "master", "slave"}, "TELEOP_BENCH=1", tmp_prefix + "-cred.log");
  const bool ok = mk.wait_exit(60s);
  std::ifstream log(tmp_prefix + "-cred.log");
  std::stringstream ss;
  ss << log.rdbuf();
  std::remove((tmp_prefix + "-cred.log").c_str());
  if (!ok || !std::filesystem::is_regular_file(c.dir + "/slave/permissions.p7s")) {
    throw std::runtime_error("--security: make-credentials.sh failed: " + ss.str());
  }
}

std::string secured_xml(const std::string& dir, const std::string& identity) {
  tdds::NetConfig n = tdds::parse_net_profile("localhost");
  n.security = tdds::security_from_dir(dir, identity, "--credentials");
  return tdds::cyclone_config_xml(n);
}

// Every pass's table: per-second aggregated percentiles, then (project rows) the pooled ones.
teleop::bench::Table rtt_table() {
  return {"round trip (us)", -30,
          {{"p50", 10}, {"p99", 10}, {"max", 10}, {"samples", 10, 0}, {"pooled_p50", 12}, {"pooled_p99", 12}}};
}

void print_header() { rtt_table().header(); }

void print_row(const std::string& label, const Stats& s, const Stats* pool = nullptr) {
  const auto n = static_cast<double>(s.samples);
  if (pool) {
    rtt_table().row(label, {s.p50_us, s.p99_us, s.max_us, n, pool->p50_us, pool->p99_us});
  } else {
    rtt_table().row(label, {s.p50_us, s.p99_us, s.max_us, n});
  }
}

nlohmann::json stats_json(const Stats& s) {
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  return {{"p50_us", num(s.p50_us)}, {"p99_us", num(s.p99_us)}, {"max_us", num(s.max_us)}, {"samples", s.samples}};
}

nlohmann::json result_json(const ProjectResult& r) {
  nlohmann::json j = stats_json(r.stats);
  j["lost"] = r.lost;
  j["pooled"] = stats_json(r.pool);
  j["echo_hold_p50_us"] = r.hold_us.empty() ? nlohmann::json(nullptr) : nlohmann::json(median_of(r.hold_us));
  return j;
}

void report_pass(const char* name, const ProjectResult& r, teleop::bench::Verdict& v, bool is_project) {
  if (r.lost) std::printf("%s: lost or timed-out round trips: %zu\n", name, r.lost);
  if (r.error.empty()) return;
  if (is_project) {
    v.project_failed(std::string(name) + ": " + r.error);
  } else {
    v.baseline_missing(name, r.error);
  }
}

std::string rate_label(double rate_hz) {
  return rate_hz > 0 ? std::to_string(static_cast<long>(rate_hz)) + " Hz" : "back-to-back";
}

// ---------------------------------------------------------------------------------------------
// --phase-lock pass: the real nodes (`teleop run`, two processes) with dds.phase_lock, against
// ddsperf's round trip paced at the nodes' rate (1 kHz: the same wake-ups from sleep per sample).
// The figure is the master's round trip at use: when its controller steps with the slave's reply,
// minus the stamp of its own sample that reply answers (the node's rtt_ms column; the slave's hold
// is 0 because it answers in the cycle the sample arrived): two DDS hops, the slave's cycle and
// the master's wake-up. The remote sample's age at use (r_age_ms: use - the remote's stamp) is
// printed for both nodes. Same statistics as the other passes (per second, first dropped).

std::string find_example(const std::string& rel) {
  namespace fs = std::filesystem;
  char exe[PATH_MAX] = {};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  const fs::path bin = fs::path(std::string(exe, n > 0 ? static_cast<std::size_t>(n) : 0)).parent_path();
  for (const fs::path& p : {bin / "../.." / rel, bin / ".." / rel, fs::path(rel)}) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return fs::canonical(p, ec).string();
  }
  return {};
}

/// One column of a node's CSV log as (t_s, value) samples, NaN rows skipped.
std::vector<Sample> csv_column(const std::string& path, const std::string& col) {
  std::ifstream in(path);
  std::string line;
  std::vector<Sample> out;
  if (!std::getline(in, line)) return out;
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) names.push_back(c);
  }
  const auto it_t = std::find(names.begin(), names.end(), "t_s");
  const auto it_v = std::find(names.begin(), names.end(), col);
  if (it_t == names.end() || it_v == names.end()) return out;
  const auto it = static_cast<std::size_t>(it_t - names.begin()), iv = static_cast<std::size_t>(it_v - names.begin());
  std::vector<std::string> f;
  while (std::getline(in, line)) {
    f.clear();
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) f.push_back(c);
    if (f.size() <= std::max(it, iv)) continue;
    const double t = std::strtod(f[it].c_str(), nullptr), v = std::strtod(f[iv].c_str(), nullptr);
    if (std::isfinite(t) && std::isfinite(v)) out.push_back({static_cast<std::int64_t>(t * 1e9), v * 1e3});  // ms -> us
  }
  return out;
}

// The tuned phase lock (docs/timing.md): the waits poll from 150 us before the expected sample,
// and Cyclone's threads run above the node loop (90 > 80) so that the polling loop cannot hold
// off the receive thread it waits for. The target is on this variant; the defaults are printed.
constexpr double kLockSpinUs = 150.0;
constexpr int kLockDdsPriority = 90;

// The nodes' loop priority (examples/scara_pid.yaml leaves <role>.realtime at its default): the
// phase-lock pass's ddsperf runs SCHED_FIFO at it too, so that both sides of the ratio are
// scheduled alike (on a loaded host a SCHED_OTHER ddsperf's median moves with the load, which a
// SCHED_FIFO node's does not in the same way).
constexpr int kNodeLoopPriority = 80;

struct NodesResult {
  Stats rtt_at_use, master_age, slave_age;
  std::string error;
  std::string policy;  // the master's, from its summary
};

NodesResult run_nodes(bool phase_lock, int seconds, const std::string& tmp_prefix, double spin_us = 0.0,
                      int dds_thread_priority = 70) {
  NodesResult r;
  namespace fs = std::filesystem;
  const std::string config = find_example("examples/scara_pid.yaml");
  char exe[PATH_MAX] = {};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  const std::string teleop =
      (fs::path(std::string(exe, n > 0 ? static_cast<std::size_t>(n) : 0)).parent_path() / "teleop").string();
  if (config.empty()) {
    r.error = "examples/scara_pid.yaml not found (run from the source tree)";
    return r;
  }
  const std::string out = tmp_prefix + (phase_lock ? "-locked" : "-periodic") + std::to_string(static_cast<int>(spin_us));
  Child c = spawn({teleop, "run", config, "--out", out, "--duration", std::to_string(seconds + 1), "--quiet", "--set",
                   std::string("dds.phase_lock=") + (phase_lock ? "true" : "false"), "--set",
                   "dds.phase_lock_spin_us=" + std::to_string(spin_us), "--set",
                   "dds.thread_priority=" + std::to_string(dds_thread_priority)},
                  "TELEOP_BENCH=1", out + ".log");
  const bool ok = c.wait_exit(std::chrono::seconds(seconds + 40));
  std::error_code ec;
  if (!ok || !fs::exists(out + "/master.csv")) {
    std::ifstream in(out + ".log");
    r.error = std::string("teleop run (phase_lock ") + (phase_lock ? "on" : "off") +
              ") failed: " + std::string(std::istreambuf_iterator<char>(in), {});
  } else {
    // t_s counts from each node's first cycle: the first second (start-up) is dropped.
    r.rtt_at_use = combine_rows(rows_per_second(csv_column(out + "/master.csv", "rtt_ms"), 0));
    r.master_age = combine_rows(rows_per_second(csv_column(out + "/master.csv", "r_age_ms"), 0));
    r.slave_age = combine_rows(rows_per_second(csv_column(out + "/slave.csv", "r_age_ms"), 0));
    if (r.rtt_at_use.samples == 0) r.error = "the master logged no round trip after its first second";
    std::ifstream mj(out + "/master.json");
    const auto j = nlohmann::json::parse(mj, nullptr, false);
    if (j.is_object() && j.contains("policy") && j["policy"].is_string()) r.policy = j["policy"].get<std::string>();
  }
  fs::remove_all(out, ec);
  std::remove((out + ".log").c_str());
  return r;
}

// Runs the pass and adds it to `v`: project.phase_lock, baseline.ddsperf_1khz, the ratios and the
// target (rtt_at_use_p50_project_over_ddsperf_1khz).
void phase_lock_pass(std::uint32_t domain, const tdds::QosProfile& qos, int seconds, double target,
                     const teleop::bench::CommonFlags& flags, const std::string& uri_file, const std::string& prefix,
                     teleop::bench::Verdict& v) {
  const double rate_hz = 1000.0;  // examples/scara_pid.yaml's master.rate_hz and slave.rate_hz
  Baseline base;
  if (flags.skip_baseline) {
    base.error = "skipped (--skip-baseline)";
  } else {
    base = run_ddsperf(domain, uri_file, qos.kind == tdds::QosKind::Udp, sizeof(teleop_msg_State), seconds, rate_hz,
                       prefix, kNodeLoopPriority);
  }
  // A paced round trip longer than the ping period means ddsperf's pings queued behind each other
  // (seen once here: p50 22 ms): not a round trip of one sample in flight, so no baseline.
  if (base.error.empty() && base.rtt.p50_us > 1e6 / rate_hz) {
    char why[160];
    std::snprintf(why, sizeof why, "p50 %.0f us is longer than the %.0f us ping period: its pings queued; re-run",
                  base.rtt.p50_us, 1e6 / rate_hz);
    base.error = why;
    base.rtt = Stats{};  // no ratio from it
  }
  // For information: the same ddsperf at SCHED_OTHER (what this pass compared with before; on a
  // loaded host its median follows the load).
  Baseline other;
  if (!flags.skip_baseline) {
    other = run_ddsperf(domain, uri_file, qos.kind == tdds::QosKind::Udp, sizeof(teleop_msg_State), seconds, rate_hz,
                        prefix);
  }
  const NodesResult locked = run_nodes(true, seconds, prefix);
  const NodesResult periodic = run_nodes(false, seconds, prefix);
  const NodesResult spun = run_nodes(true, seconds, prefix, kLockSpinUs, kLockDdsPriority);
  std::printf("phase-locked cycles: examples/scara_pid.yaml live (teleop run, two processes), 1 kHz, %d s per pass, "
              "first second dropped, per-second percentiles averaged by count\n",
              seconds);
  print_header();
  print_row("rtt at use, locked, tuned", spun.rtt_at_use);
  print_row("rtt at use, locked, defaults", locked.rtt_at_use);
  print_row("rtt at use, periodic", periodic.rtt_at_use);
  print_row("age at use, master, tuned", spun.master_age);
  print_row("age at use, slave, tuned", spun.slave_age);
  print_row("age at use, master, defaults", locked.master_age);
  print_row("age at use, slave, defaults", locked.slave_age);
  print_row("age at use, master, periodic", periodic.master_age);
  print_row("age at use, slave, periodic", periodic.slave_age);
  std::printf("scheduling: nodes %s, ddsperf %s\n", spun.policy.empty() ? "?" : spun.policy.c_str(), base.policy.c_str());
  if (other.error.empty() && other.rtt.samples > 0) print_row("ddsperf 1 kHz SCHED_OTHER (info)", other.rtt);
  if (base.error.empty()) {
    print_row("ddsperf ping-pong 1 kHz", base.rtt);
  } else {
    std::printf("baseline ddsperf 1 kHz: %s\n", base.error.c_str());
    v.baseline_missing("ddsperf 1 kHz", base.error);
  }
  if (!locked.error.empty()) v.project_failed(locked.error);
  if (!periodic.error.empty()) v.project_failed(periodic.error);
  if (!spun.error.empty()) v.project_failed(spun.error);
  const double r50 = v.ratio("rtt_at_use_p50_project_over_ddsperf_1khz", spun.rtt_at_use.p50_us, base.rtt.p50_us);
  const double r99 = v.ratio("rtt_at_use_p99_project_over_ddsperf_1khz", spun.rtt_at_use.p99_us, base.rtt.p99_us);
  const double rd = v.ratio("rtt_at_use_defaults_p50_project_over_ddsperf_1khz", locked.rtt_at_use.p50_us,
                            base.rtt.p50_us);
  const double rp = v.ratio("rtt_at_use_periodic_p50_project_over_ddsperf_1khz", periodic.rtt_at_use.p50_us,
                            base.rtt.p50_us);
  std::printf("%-30s %10.2f %10.2f   (phase lock with defaults p50: %.2f; periodic p50: %.2f)\n",
              "ratio tuned/ddsperf 1 kHz", r50, r99, rd, rp);
  v.target("rtt_at_use_p50_project_over_ddsperf_1khz", r50, teleop::bench::Cmp::AtMost, target);
  v.project["phase_lock"] = {{"rate_hz", rate_hz},
                             {"policy", spun.policy},
                             {"settings", {{"dds.phase_lock", true},
                                           {"dds.phase_lock_spin_us", kLockSpinUs},
                                           {"dds.thread_priority", kLockDdsPriority}}},
                             {"rtt_at_use", stats_json(spun.rtt_at_use)},
                             {"age_at_use_master", stats_json(spun.master_age)},
                             {"age_at_use_slave", stats_json(spun.slave_age)},
                             {"defaults", {{"settings", {{"dds.phase_lock", true}}},
                                           {"rtt_at_use", stats_json(locked.rtt_at_use)},
                                           {"age_at_use_master", stats_json(locked.master_age)},
                                           {"age_at_use_slave", stats_json(locked.slave_age)}}},
                             {"periodic", {{"rtt_at_use", stats_json(periodic.rtt_at_use)},
                                           {"age_at_use_master", stats_json(periodic.master_age)},
                                           {"age_at_use_slave", stats_json(periodic.slave_age)}}}};
  nlohmann::json b = stats_json(base.rtt);
  b["tool"] = "ddsperf";
  b["rate_hz"] = rate_hz;
  b["policy"] = base.policy;
  if (!base.error.empty()) b["error"] = base.error;
  v.baseline["ddsperf_1khz"] = b;
  if (other.error.empty() && other.rtt.samples > 0) {
    nlohmann::json o = stats_json(other.rtt);
    o["policy"] = other.policy;
    v.baseline["ddsperf_1khz_sched_other"] = o;  // information, no ratio
  }
}

// --security: secured against unsecured project round trips, both measured here the same way.
int run_security(std::uint32_t domain, const tdds::QosProfile& qos, const std::string& qos_name,
                 const std::string& credentials, int seconds, double rate_hz, const teleop::bench::CommonFlags& flags,
                 const std::string& tmp_prefix) {
  Credentials cred;
  std::string xml_m, xml_s;
  try {
    make_credentials(cred, credentials, tmp_prefix);
    xml_m = secured_xml(cred.dir, "master");
    xml_s = secured_xml(cred.dir, "slave");
  } catch (const std::exception& e) {
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 2;
  }
  const std::string plain = tdds::localhost_config_xml();
  const auto period_ns = rate_hz > 0 ? static_cast<std::int64_t>(1e9 / rate_hz) : std::int64_t{0};
  ProjectRuns sec, base;
  try {
    if (!flags.skip_baseline) base = run_project(domain, plain, plain, qos, seconds, period_ns);
    sec = run_project(domain, xml_m, xml_s, qos, seconds, period_ns);
  } catch (const std::exception& e) {
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 1;
  }
  const std::size_t payload = sizeof(teleop_msg_State);
  std::printf("bench-rtt --security  qos=%s  payload=%zu B  domain=%u  profile=localhost  rate=%s  %d s per pass "
              "(two processes each)\n",
              qos_name.c_str(), payload, domain, rate_label(rate_hz).c_str(), seconds);
  print_header();
  print_row("secured (listener)", sec.listener.stats, &sec.listener.pool);
  print_row("secured (waitset)", sec.waitset.stats, &sec.waitset.pool);
  teleop::bench::Verdict v("rtt", flags);
  if (flags.skip_baseline) {
    v.baseline_missing("unsecured round trip", "skipped (--skip-baseline)");
  } else {
    print_row("unsecured (listener)", base.listener.stats, &base.listener.pool);
    print_row("unsecured (waitset)", base.waitset.stats, &base.waitset.pool);
  }
  report_pass("secured listener", sec.listener, v, true);
  report_pass("secured waitset", sec.waitset, v, true);
  if (!flags.skip_baseline) {
    report_pass("unsecured listener", base.listener, v, false);
    report_pass("unsecured waitset", base.waitset, v, false);
  }
  const double r50 = v.ratio("rtt_p50_secured_over_unsecured", sec.listener.stats.p50_us, base.listener.stats.p50_us);
  const double r99 = v.ratio("rtt_p99_secured_over_unsecured", sec.listener.stats.p99_us, base.listener.stats.p99_us);
  v.ratio("rtt_waitset_p50_secured_over_unsecured", sec.waitset.stats.p50_us, base.waitset.stats.p50_us);
  std::printf("%-30s %10.2f %10.2f   (secured/unsecured, listener)\n", "ratio", r50, r99);
  v.project = result_json(sec.listener);
  v.project["security"] = "auth PKI-DH, access control, payload ENCRYPT, submessages SIGN, discovery ENCRYPT";
  v.project["waitset"] = result_json(sec.waitset);
  if (!flags.skip_baseline) {
    nlohmann::json b = result_json(base.listener);
    b["security"] = "none";
    b["waitset"] = result_json(base.waitset);
    if (v.baseline.contains("error")) b["error"] = v.baseline["error"];
    v.baseline = b;
  }
  for (auto* side : {&v.project, &v.baseline}) {
    (*side)["qos"] = qos_name;
    (*side)["mode"] = "listener";
    (*side)["rate_hz"] = rate_hz;
    (*side)["payload_bytes"] = payload;
  }
  return v.finish();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-rtt: teleop State round trip over DDS vs ddsperf ping-pong (localhost profile)"};
  std::string qos_name = "udp";
  bool security = false;
  int seconds = 3;
  long long domain_opt = -1;
  double rate_hz = 0.0;
  double target_p50 = 1.2, target_p99 = 1.5;
  teleop::bench::CommonFlags flags;
  app.add_option("--seconds", seconds,
                 "measured seconds per pass, both sides (each runs one second more, dropped: discovery, warm-up)")
      ->check(CLI::Range(1, 60));
  app.add_option("--qos", qos_name, "QoS profile: udp | reliable");
  app.add_option("--domain", domain_opt, "DDS domain id (default: a private one from the pid)");
  app.add_option("--rate-hz", rate_hz,
                 "ping rate for both sides, e.g. 1000 as a teleop loop (0 = next ping on each echo, ddsperf's default)")
      ->check(CLI::Range(0.0, 20000.0));
  app.add_option("--target-rtt-ratio", target_p50, "target: round trip p50 project/ddsperf at most this");
  app.add_option("--target-rtt-p99-ratio", target_p99, "target: round trip p99 project/ddsperf at most this");
  bool phase_lock = true;
  double target_lock = 3.0;
  app.add_flag("--phase-lock,!--no-phase-lock", phase_lock,
               "pass with the live nodes (teleop run examples/scara_pid.yaml) with dds.phase_lock, and without: the "
               "master's round trip at use against ddsperf paced at 1 kHz (default on; --no-phase-lock drops it and "
               "its target)");
  app.add_option("--target-lock-ratio", target_lock,
                 "with --phase-lock, target: round trip at use p50 / ddsperf 1 kHz p50 at most this");
  std::string credentials;
  app.add_flag("--security", security,
               "secured round trip (DDS Security) against unsecured, same run; ddsperf is not run (no target)");
  app.add_option("--credentials", credentials,
                 "with --security: directory from deploy/security/make-credentials.sh (identities master, slave); "
                 "default: made in a temporary directory");
  flags.add_to(app);
  teleop::bench::CpuLatencyFlag cpu_latency_flag;
  cpu_latency_flag.add_to(app);
  CLI11_PARSE(app, argc, argv);
  // Both sides alike: the live nodes would hold their own request (realtime.cpu_latency_us), ddsperf none.
  const teleop::core::CpuLatencyRequest cpu_latency = cpu_latency_flag.hold();
  std::printf("bench-rtt: %s for the whole run\n", cpu_latency.describe().c_str());

  tdds::QosProfile qos;
  std::uint32_t domain = 0;
  try {
    qos = tdds::parse_qos_profile(qos_name);
    domain = domain_opt < 0 ? tdds::auto_domain_id(static_cast<std::uint64_t>(getpid()) * 7919u +
                                                    static_cast<std::uint64_t>(teleop::core::wall_ns()))
                            : tdds::validate_domain_id(domain_opt);
  } catch (const std::exception& e) {
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 2;
  }
  if (security) {
    if (domain > 230) {
      std::cerr << "bench-rtt: --domain " << domain << ": DDS Security allows 0..230\n";
      return 2;
    }
    char dtmpl[] = "/tmp/teleop-bench-rtt-sec-XXXXXX";
    const int dfd = mkstemp(dtmpl);
    if (dfd < 0) {
      std::cerr << "bench-rtt: cannot create a temporary file\n";
      return 1;
    }
    close(dfd);
    std::remove(dtmpl);
    return run_security(domain, qos, qos_name, credentials, seconds, rate_hz, flags, dtmpl);
  }
  const std::string xml = tdds::localhost_config_xml();
  const std::size_t payload = sizeof(teleop_msg_State);  // 168: CDR of this @final struct is the same size

  // The same Cyclone config for ddsperf, through CYCLONEDDS_URI.
  char tmpl[] = "/tmp/teleop-bench-rtt-XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) {
    std::cerr << "bench-rtt: cannot create a temporary file\n";
    return 1;
  }
  const std::string prefix = tmpl;
  if (write(fd, xml.data(), xml.size()) != static_cast<ssize_t>(xml.size())) {
    close(fd);
    std::remove(prefix.c_str());
    std::cerr << "bench-rtt: cannot write the Cyclone config\n";
    return 1;
  }
  close(fd);

  Baseline base;
  ProjectRuns runs;
  const auto period_ns = rate_hz > 0 ? static_cast<std::int64_t>(1e9 / rate_hz) : std::int64_t{0};
  try {
    if (!flags.skip_baseline) {
      base = run_ddsperf(domain, prefix, qos.kind == tdds::QosKind::Udp, payload, seconds, rate_hz, prefix);
    } else {
      base.error = "skipped (--skip-baseline)";
    }
    runs = run_project(domain, xml, xml, qos, seconds, period_ns);
  } catch (const std::exception& e) {
    std::remove(prefix.c_str());
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 1;
  }

  const ProjectResult& proj = runs.listener;  // the headline: the path ddsperf's default uses too
  std::printf("bench-rtt  qos=%s  payload=%zu B  domain=%u  profile=localhost  rate=%s  %d s per pass, first second "
              "dropped, per-second percentiles averaged by count on both sides (two processes each)\n",
              qos_name.c_str(), payload, domain, rate_label(rate_hz).c_str(), seconds);
  print_header();
  print_row("teleop State (listener)", runs.listener.stats, &runs.listener.pool);
  print_row("teleop State (waitset)", runs.waitset.stats, &runs.waitset.pool);
  teleop::bench::Verdict v("rtt", flags);
  if (base.error.empty()) {
    print_row("ddsperf ping-pong (2 x half)", base.rtt);
  } else {
    std::printf("baseline ddsperf: %s\n", base.error.c_str());
    v.baseline_missing("ddsperf", base.error);
  }
  report_pass("listener", runs.listener, v, true);
  report_pass("waitset", runs.waitset, v, true);
  if (!proj.hold_us.empty()) {
    std::printf("echo hold time (inside every round trip, as in ddsperf's pong): p50 %.1f us\n", median_of(proj.hold_us));
  }
  const double r50 = v.ratio("rtt_p50_project_over_ddsperf", proj.stats.p50_us, base.rtt.p50_us);
  const double r99 = v.ratio("rtt_p99_project_over_ddsperf", proj.stats.p99_us, base.rtt.p99_us);
  v.ratio("rtt_waitset_p50_project_over_ddsperf", runs.waitset.stats.p50_us, base.rtt.p50_us);
  if (base.error.empty()) std::printf("%-30s %10.2f %10.2f\n", "ratio listener/ddsperf", r50, r99);
  v.target("rtt_p50_project_over_ddsperf", r50, teleop::bench::Cmp::AtMost, target_p50);
  v.target("rtt_p99_project_over_ddsperf", r99, teleop::bench::Cmp::AtMost, target_p99);

  v.project = result_json(proj);
  v.project["qos"] = qos_name;
  v.project["mode"] = "listener";
  v.project["rate_hz"] = rate_hz;
  v.project["payload_bytes"] = payload;
  v.project["waitset"] = result_json(runs.waitset);
  nlohmann::json b = stats_json(base.rtt);
  b["tool"] = "ddsperf";
  if (v.baseline.contains("error")) b["error"] = v.baseline["error"];
  v.baseline = b;
  if (phase_lock) {
    try {
      phase_lock_pass(domain, qos, seconds, target_lock, flags, prefix, prefix, v);
    } catch (const std::exception& e) {
      v.project_failed(std::string("phase-lock pass: ") + e.what());
    }
  }
  std::remove(prefix.c_str());
  return v.finish();
}
