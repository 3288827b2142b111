// bench-rtt: teleop's DDS round trip with the real State type and QoS profile, against ddsperf's
// ping-pong with the same payload size, both on the localhost profile in a private domain.
//
// Project side: a "master" (this process) writes State on partition m2s; a "slave" echo (a forked
// child, so two processes as in a real run) takes it and republishes on s2m with the echo fields
// filled; the master computes RTT = now - echo_t_mono_ns - echo_hold_ns (docs/architecture.md: the header's
// echo lets each side measure round trip without synchronized clocks). One sample in flight at a
// time, as ddsperf's ping does. Measured twice: with Reader::on_data (the sample handled on
// Cyclone's delivery thread, ddsperf's default "listener" mode: the headline and the ratio) and
// with Reader::wait + take on an application thread (one extra thread wake-up per hop; measured
// here at about 2x the listener's median, as `ddsperf ping waitset` is against its listener).
// Baseline: `ddsperf [-u] ping size 168` + `ddsperf pong` (two processes), same Cyclone XML via
// CYCLONEDDS_URI. ddsperf reports half the round trip per second of run; we double it, drop the
// first second (discovery, warm-up) and weight the per-second percentiles by their counts.
// --rate-hz paces both sides (e.g. 1000, a teleop loop) instead of pinging back-to-back.
// --security: the same project round trip with DDS Security (authenticated participants,
// encrypted payload, signed submessages: deploy/security/make-credentials.sh's governance) against
// without it, in the same run; "project" is the secured one, "baseline" the unsecured one, and
// ddsperf is not run. Credentials: --credentials DIR (identities master and slave), else made
// into a temporary directory with deploy/security/make-credentials.sh (found from the current
// directory or two levels above this executable, i.e. a build dir inside the source tree).
// Bounded: ddsperf <= baseline-s + 6 s, the project <= budget-s plus matching; children are
// ended by PID (and the echo also dies with us through PR_SET_PDEATHSIG).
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
#include <thread>
#include <utility>
#include <vector>

#include "teleop/core/time.hpp"
#include "teleop/dds/dds.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
namespace tdds = teleop::dds;
using teleop::core::mono_ns;

constexpr const char* kDdsperf = "/usr/bin/ddsperf";

struct Stats {
  double p50_us = 0, p99_us = 0, max_us = 0;
  std::size_t samples = 0;
};

double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const auto idx = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(idx, sorted.size() - 1)];
}

// ---------------------------------------------------------------------------------------------
// Child processes, always ended by PID.

struct Child {
  pid_t pid = -1;
  Child() = default;
  Child(Child&& o) noexcept : pid(std::exchange(o.pid, -1)) {}
  Child& operator=(Child&&) = delete;
  Child(const Child&) = delete;
  /// SIGTERM, then SIGKILL if it has not gone within `grace`; reaps it.
  void stop(std::chrono::milliseconds grace = 1000ms) {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    const auto end = std::chrono::steady_clock::now() + grace;
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > end) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(5ms);
    }
    pid = -1;
  }
  /// Waits up to `bound` for a normal exit; false (and killed) if it did not come.
  bool wait_exit(std::chrono::milliseconds bound) {
    const auto end = std::chrono::steady_clock::now() + bound;
    int status = 0;
    while (pid > 0) {
      const pid_t r = waitpid(pid, &status, WNOHANG);
      if (r == pid) {
        pid = -1;
        return WIFEXITED(status);
      }
      if (std::chrono::steady_clock::now() > end) {
        stop();
        return false;
      }
      std::this_thread::sleep_for(10ms);
    }
    return false;
  }
  ~Child() { stop(); }
};

Child spawn(const std::vector<std::string>& args, const std::string& env_extra, const std::string& out_path) {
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
  Child c;
  const int rc = posix_spawn(&c.pid, args[0].c_str(), &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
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
  std::string error;  // empty when it ran
};

Baseline run_ddsperf(std::uint32_t domain, const std::string& uri_file, bool best_effort, std::size_t size,
                     int seconds, double rate_hz, const std::string& tmp_prefix) {
  Baseline b;
  if (access(kDdsperf, X_OK) != 0) {
    b.error = std::string(kDdsperf) + " not found (package cyclonedds-tools)";
    return b;
  }
  const std::string env = "CYCLONEDDS_URI=file://" + uri_file;
  const std::string dom = std::to_string(domain);
  std::vector<std::string> common{kDdsperf};
  if (best_effort) common.push_back("-u");
  common.insert(common.end(), {"-i", dom});
  std::vector<std::string> pong = common;
  pong.insert(pong.end(), {"-D", std::to_string(seconds + 8), "pong"});
  // -W is rejected by 0.10.2: -Qinitwait/-Qminmatch make ping wait for pong before starting.
  std::vector<std::string> ping = common;
  ping.insert(ping.end(), {"-D", std::to_string(seconds + 1), "-Qminmatch:1", "-Qinitwait:5", "ping"});
  if (rate_hz > 0) ping.push_back(std::to_string(static_cast<long>(rate_hz)) + "Hz");
  ping.insert(ping.end(), {"size", std::to_string(size)});
  Child pong_p = spawn(pong, env, tmp_prefix + "-pong.log");
  Child ping_p = spawn(ping, env, tmp_prefix + "-ping.log");
  const bool ok = ping_p.wait_exit(std::chrono::seconds(seconds + 6));
  pong_p.stop();
  std::ifstream in(tmp_prefix + "-ping.log");
  std::string line;
  // "[pid] 2.000  host:pid size 168 mean 18.1us min 10.6us 50% 17.5us 90% 18.9us 99% 36.2us max 984.9us cnt 27473"
  const std::regex re(R"(size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+))");
  struct Row {
    double p50, p99, max;
    double cnt;
  };
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, re)) {
      rows.push_back({std::stod(m[4]), std::stod(m[6]), std::stod(m[7]), std::stod(m[8])});
    }
  }
  std::remove((tmp_prefix + "-ping.log").c_str());
  std::remove((tmp_prefix + "-pong.log").c_str());
  // The first second includes discovery and warm-up (as our warm-up samples do): drop it.
  if (rows.size() > 1) rows.erase(rows.begin());
  if (rows.empty()) {
    b.error = ok ? "ddsperf printed no latency line" : "ddsperf ping did not finish";
    return b;
  }
  double w = 0, p50 = 0, p99 = 0, mx = 0;
  for (const auto& r : rows) {
    w += r.cnt;
    p50 += r.p50 * r.cnt;
    p99 += r.p99 * r.cnt;
    mx = std::max(mx, r.max);
  }
  // ddsperf prints half the round trip.
  b.rtt.p50_us = 2.0 * p50 / w;
  b.rtt.p99_us = 2.0 * p99 / w;
  b.rtt.max_us = 2.0 * mx;
  b.rtt.samples = static_cast<std::size_t>(w);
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
  Stats rtt;
  std::size_t lost = 0;
  std::string error;
};

ProjectResult summarize(std::vector<double>& rtt_us, std::size_t lost, std::size_t wanted) {
  ProjectResult res;
  std::sort(rtt_us.begin(), rtt_us.end());
  res.rtt.samples = rtt_us.size();
  res.rtt.p50_us = percentile(rtt_us, 0.50);
  res.rtt.p99_us = percentile(rtt_us, 0.99);
  res.rtt.max_us = rtt_us.empty() ? 0.0 : rtt_us.back();
  res.lost = lost;
  if (rtt_us.size() < wanted) res.error = "only " + std::to_string(rtt_us.size()) + " round trips within the budget";
  return res;
}

double rtt_of(const teleop_msg_State& echo, std::int64_t t_rx) {
  return static_cast<double>(t_rx - echo.hdr.echo_t_mono_ns - echo.hdr.echo_hold_ns) * 1e-3;
}

// One ping in flight; the next one is sent from the listener on the echo's arrival (ddsperf's
// ping does the same). This thread only watches: a best-effort loss stalls the chain, and after
// 100 ms without progress it sends a new ping and counts the loss.
// With period_ns > 0 this thread sends instead, one ping per period (absolute-time sleeps), and a
// ping whose echo has not come by the next one counts as lost.
ProjectResult ping_listener(tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic, const tdds::QosProfile& qos,
                            std::size_t samples, std::size_t warmup, std::int64_t t_end, std::int64_t period_ns) {
  // Everything the listener uses is declared before the reader: the reader goes first, and its
  // deletion waits for a callback in progress.
  const std::size_t total = samples + warmup;
  std::vector<double> rtt_us;
  rtt_us.reserve(total);
  std::mutex mu;  // uncontended except when the watcher re-pings
  std::uint64_t seq = 0;
  std::size_t done = 0;
  std::uint64_t last_echo = 0;
  std::atomic<std::size_t> progress{0};
  teleop_msg_State out{};
  out.hdr.session_id = static_cast<std::uint64_t>(getpid());
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, m2s_of(Mode::Listener));
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, s2m_of(Mode::Listener));
  if (!wr.wait_matched(1, 5s) || !rd.wait_matched(1, 5s)) return {{}, 0, "the echo process did not match within 5 s"};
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
    if (done >= total || (period_ns == 0 ? in.hdr.echo_seq != seq : in.hdr.echo_seq <= last_echo)) return;
    last_echo = in.hdr.echo_seq;
    if (done++ >= warmup) rtt_us.push_back(rtt_of(in, t_rx));
    progress.store(done, std::memory_order_relaxed);
    if (done < total && period_ns == 0) send_next();
  });
  std::size_t lost = 0, seen = 0;
  if (period_ns > 0) {
    const std::int64_t t0 = mono_ns();
    for (std::int64_t i = 0; progress.load(std::memory_order_relaxed) < total && mono_ns() < t_end; ++i) {
      const timespec at = teleop::core::to_timespec(t0 + i * period_ns);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
      std::lock_guard<std::mutex> lock(mu);
      send_next();
    }
    std::this_thread::sleep_for(20ms);  // the last echo
    std::lock_guard<std::mutex> lock(mu);
    lost = static_cast<std::size_t>(seq) - done;
    done = total;
    std::vector<double> copy = rtt_us;
    return summarize(copy, lost, samples);
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    send_next();
  }
  while (mono_ns() < t_end) {
    std::this_thread::sleep_for(100ms);
    const std::size_t p = progress.load(std::memory_order_relaxed);
    if (p >= total) break;
    if (p == seen) {
      std::lock_guard<std::mutex> lock(mu);
      ++lost;
      send_next();
    }
    seen = p;
  }
  std::lock_guard<std::mutex> lock(mu);
  done = total;  // stops the listener from sending while the reader goes away
  std::vector<double> copy = rtt_us;
  return summarize(copy, lost, samples);
}

ProjectResult ping_waitset(tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic, const tdds::QosProfile& qos,
                           std::size_t samples, std::size_t warmup, std::int64_t t_end, std::int64_t period_ns) {
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, m2s_of(Mode::Waitset));
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, s2m_of(Mode::Waitset));
  if (!wr.wait_matched(1, 5s) || !rd.wait_matched(1, 5s)) return {{}, 0, "the echo process did not match within 5 s"};
  std::vector<double> rtt_us;
  rtt_us.reserve(samples);
  teleop_msg_State out{}, in{};
  out.hdr.session_id = static_cast<std::uint64_t>(getpid());
  std::uint64_t seq = 0;
  std::size_t lost = 0;
  const std::int64_t t0 = mono_ns();
  std::size_t collected = 0;
  for (std::int64_t i = 0; collected < samples + warmup && mono_ns() < t_end; ++i) {
    if (period_ns > 0) {
      const timespec at = teleop::core::to_timespec(t0 + static_cast<std::int64_t>(i) * period_ns);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
    }
    out.hdr.seq = ++seq;
    out.hdr.t_mono_ns = mono_ns();
    out.hdr.t_wall_ns = teleop::core::wall_ns();
    if (!wr.write(out)) {
      ++lost;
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
      ++lost;
      continue;
    }
    if (collected++ >= warmup) rtt_us.push_back(rtt_of(in, t_rx));
  }
  return summarize(rtt_us, lost, samples);
}

struct ProjectRuns {
  ProjectResult listener, waitset;
};

// `xml` for this process (the master), `echo_xml` for the echo (they differ in the identity
// when secured).
ProjectRuns run_project(std::uint32_t domain, const std::string& xml, const std::string& echo_xml,
                        const tdds::QosProfile& qos, std::size_t samples, std::size_t warmup, double budget_s,
                        std::int64_t period_ns) {
  ProjectRuns runs;
  Child echo;
  std::fflush(nullptr);
  // Fork with no participant of ours alive: the child starts Cyclone from scratch.
  echo.pid = fork();
  if (echo.pid < 0) throw std::runtime_error("fork failed");
  if (echo.pid == 0) run_echo(domain, echo_xml, qos, budget_s + 10.0);
  {
    tdds::Participant pp(domain, xml);
    tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");  // the nodes' topic (permitted by the credentials)
    const std::int64_t t0 = mono_ns();
    const std::int64_t half = teleop::core::s_to_ns(budget_s / 2.0);
    runs.listener = ping_listener(pp, topic, qos, samples, warmup, t0 + half, period_ns);
    runs.waitset = ping_waitset(pp, topic, qos, samples, warmup, mono_ns() + half, period_ns);
  }
  echo.stop();
  return runs;
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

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

void print_row(const std::string& label, const ProjectResult& r) {
  std::printf("%-28s %10.1f %10.1f %10.1f %10zu\n", label.c_str(), r.rtt.p50_us, r.rtt.p99_us, r.rtt.max_us,
              r.rtt.samples);
}

nlohmann::json stats_json(const ProjectResult& r) {
  return {{"p50_us", r.rtt.p50_us}, {"p99_us", r.rtt.p99_us}, {"max_us", r.rtt.max_us}, {"samples", r.rtt.samples},
          {"lost", r.lost}};
}

// --security: secured against unsecured project round trips, both measured here.
int run_security(std::uint32_t domain, const tdds::QosProfile& qos, const std::string& qos_name,
                 const std::string& credentials, std::size_t samples, std::size_t warmup, double budget_s,
                 double rate_hz, bool json, const std::string& tmp_prefix) {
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
    base = run_project(domain, plain, plain, qos, samples, warmup, budget_s, period_ns);
    sec = run_project(domain, xml_m, xml_s, qos, samples, warmup, budget_s, period_ns);
  } catch (const std::exception& e) {
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 1;
  }
  const std::size_t payload = sizeof(teleop_msg_State);
  std::printf("bench-rtt --security  qos=%s  payload=%zu B  domain=%u  profile=localhost  rate=%s  (two processes each)\n",
              qos_name.c_str(), payload, domain,
              rate_hz > 0 ? (std::to_string(static_cast<long>(rate_hz)) + " Hz").c_str() : "back-to-back");
  std::printf("%-28s %10s %10s %10s %10s\n", "round trip (us)", "p50", "p99", "max", "samples");
  print_row("secured (listener)", sec.listener);
  print_row("secured (waitset)", sec.waitset);
  print_row("unsecured (listener)", base.listener);
  print_row("unsecured (waitset)", base.waitset);
  std::printf("%-28s %10.2f %10.2f   (secured/unsecured, listener)\n", "ratio",
              ratio(sec.listener.rtt.p50_us, base.listener.rtt.p50_us),
              ratio(sec.listener.rtt.p99_us, base.listener.rtt.p99_us));
  bool ok = true;
  for (const auto* r : {&sec.listener, &sec.waitset, &base.listener, &base.waitset}) {
    const char* m = r == &sec.listener ? "secured listener"
                    : r == &sec.waitset ? "secured waitset"
                    : r == &base.listener ? "unsecured listener"
                                          : "unsecured waitset";
    if (r->lost) std::printf("%s: lost or timed-out round trips: %zu\n", m, r->lost);
    if (!r->error.empty()) {
      std::printf("%s: %s\n", m, r->error.c_str());
      ok = false;
    }
  }
  if (json) {
    nlohmann::json j;
    j["bench"] = "rtt";
    j["project"] = stats_json(sec.listener);
    j["project"]["security"] = "auth PKI-DH, access control, payload ENCRYPT, submessages SIGN, discovery ENCRYPT";
    j["project"]["waitset"] = stats_json(sec.waitset);
    j["baseline"] = stats_json(base.listener);
    j["baseline"]["security"] = "none";
    j["baseline"]["waitset"] = stats_json(base.waitset);
    for (auto* side : {&j["project"], &j["baseline"]}) {
      (*side)["qos"] = qos_name;
      (*side)["mode"] = "listener";
      (*side)["rate_hz"] = rate_hz;
      (*side)["payload_bytes"] = payload;
    }
    j["ratio"] = {{"p50", ratio(sec.listener.rtt.p50_us, base.listener.rtt.p50_us)},
                  {"p99", ratio(sec.listener.rtt.p99_us, base.listener.rtt.p99_us)},
                  {"waitset_p50", ratio(sec.waitset.rtt.p50_us, base.waitset.rtt.p50_us)}};
    std::cout << j.dump() << std::endl;
  }
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-rtt: teleop State round trip over DDS vs ddsperf ping-pong (localhost profile)"};
  std::size_t samples = 2000;
  std::size_t warmup = 200;
  std::string qos_name = "udp";
  bool json = false;
  bool security = false;
  bool skip_baseline = false;
  int baseline_s = 3;
  double budget_s = 12.0;  // with ddsperf (<= 9 s) and matching, the whole run stays < 30 s
  long long domain_opt = -1;
  double rate_hz = 0.0;
  app.add_option("--samples", samples, "round trips measured (after the warm-up)")->check(CLI::Range(1, 1000000));
  app.add_option("--warmup", warmup, "round trips discarded first")->check(CLI::Range(0, 100000));
  app.add_option("--qos", qos_name, "QoS profile: udp | reliable");
  app.add_option("--baseline-s", baseline_s, "seconds of ddsperf ping-pong")->check(CLI::Range(1, 10));
  app.add_option("--budget-s", budget_s, "time bound of the project's run (s)")->check(CLI::Range(1.0, 120.0));
  app.add_option("--domain", domain_opt, "DDS domain id (default: a private one from the pid)");
  app.add_option("--rate-hz", rate_hz,
                 "ping rate for both sides, e.g. 1000 as a teleop loop (0 = next ping on each echo, ddsperf's default)")
      ->check(CLI::Range(0.0, 20000.0));
  app.add_flag("--json", json, "end with one JSON line");
  std::string credentials;
  app.add_flag("--security", security,
               "secured round trip (DDS Security) against unsecured, same run; ddsperf is not run");
  app.add_option("--credentials", credentials,
                 "with --security: directory from deploy/security/make-credentials.sh (identities master, slave); "
                 "default: made in a temporary directory");
  app.add_flag("--skip-baseline", skip_baseline, "do not run ddsperf (ratios are then 0)");
  CLI11_PARSE(app, argc, argv);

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
    return run_security(domain, qos, qos_name, credentials, samples, warmup, budget_s, rate_hz, json, dtmpl);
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
  try {
    if (!skip_baseline) {
      base = run_ddsperf(domain, prefix, qos.kind == tdds::QosKind::Udp, payload, baseline_s, rate_hz, prefix);
    } else {
      base.error = "skipped";
    }
    const auto period_ns = rate_hz > 0 ? static_cast<std::int64_t>(1e9 / rate_hz) : std::int64_t{0};
    runs = run_project(domain, xml, xml, qos, samples, warmup, budget_s, period_ns);
  } catch (const std::exception& e) {
    std::remove(prefix.c_str());
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 1;
  }
  std::remove(prefix.c_str());

  const ProjectResult& proj = runs.listener;  // the headline: the path ddsperf's default uses too
  std::printf("bench-rtt  qos=%s  payload=%zu B  domain=%u  profile=localhost  rate=%s  (two processes each)\n",
              qos_name.c_str(), payload, domain,
              rate_hz > 0 ? (std::to_string(static_cast<long>(rate_hz)) + " Hz").c_str() : "back-to-back");
  std::printf("%-28s %10s %10s %10s %10s\n", "round trip (us)", "p50", "p99", "max", "samples");
  for (const auto* r : {&runs.listener, &runs.waitset}) {
    const std::string label = std::string("teleop State (") + (r == &runs.listener ? "listener" : "waitset") + ")";
    std::printf("%-28s %10.1f %10.1f %10.1f %10zu\n", label.c_str(), r->rtt.p50_us, r->rtt.p99_us, r->rtt.max_us,
                r->rtt.samples);
  }
  if (base.error.empty()) {
    std::printf("%-28s %10.1f %10.1f %10.1f %10zu\n", "ddsperf ping-pong (2 x half)", base.rtt.p50_us,
                base.rtt.p99_us, base.rtt.max_us, base.rtt.samples);
    std::printf("%-28s %10.2f %10.2f   (targets: p50 <= 1.2, p99 <= 1.5)\n", "ratio listener/ddsperf",
                ratio(proj.rtt.p50_us, base.rtt.p50_us), ratio(proj.rtt.p99_us, base.rtt.p99_us));
  } else {
    std::printf("baseline: %s\n", base.error.c_str());
  }
  for (const auto* r : {&runs.listener, &runs.waitset}) {
    const char* m = r == &runs.listener ? "listener" : "waitset";
    if (r->lost) std::printf("%s: lost or timed-out round trips: %zu\n", m, r->lost);
    if (!r->error.empty()) std::printf("%s: %s\n", m, r->error.c_str());
  }

  if (json) {
    nlohmann::json j;
    j["bench"] = "rtt";
    j["project"] = {{"p50_us", proj.rtt.p50_us},
                    {"p99_us", proj.rtt.p99_us},
                    {"max_us", proj.rtt.max_us},
                    {"samples", proj.rtt.samples},
                    {"qos", qos_name},
                    {"mode", "listener"},
                    {"rate_hz", rate_hz},
                    {"lost", proj.lost},
                    {"payload_bytes", payload},
                    {"waitset", {{"p50_us", runs.waitset.rtt.p50_us},
                                 {"p99_us", runs.waitset.rtt.p99_us},
                                 {"max_us", runs.waitset.rtt.max_us},
                                 {"samples", runs.waitset.rtt.samples}}}};
    j["baseline"] = {{"p50_us", base.rtt.p50_us}, {"p99_us", base.rtt.p99_us}, {"max_us", base.rtt.max_us},
                     {"samples", base.rtt.samples}, {"tool", "ddsperf"}};
    if (!base.error.empty()) j["baseline"]["error"] = base.error;
    j["ratio"] = {{"p50", ratio(proj.rtt.p50_us, base.rtt.p50_us)}, {"p99", ratio(proj.rtt.p99_us, base.rtt.p99_us)},
                  {"waitset_p50", ratio(runs.waitset.rtt.p50_us, base.rtt.p50_us)}};
    std::cout << j.dump() << std::endl;
  }
  return runs.listener.error.empty() && runs.waitset.error.empty() ? 0 : 1;
}
