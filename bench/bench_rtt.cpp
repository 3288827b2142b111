// bench-rtt: teleop's DDS round trip with the real State type and QoS profile, against ddsperf's
// ping-pong with the same payload size, both on the localhost profile in a private domain.
//
// Project side: a "master" (this process) writes State on partition m2s; a "slave" echo (a forked
// child, so two processes as in a real run) takes it and republishes on s2m with the echo fields
// filled; the master computes RTT = now - echo_t_mono_ns - echo_hold_ns (DESIGN.md: the header's
// echo lets each side measure round trip without synchronized clocks). One sample in flight at a
// time, as ddsperf's ping does.
// Baseline: `ddsperf ping size S` + `ddsperf pong` (two processes). ddsperf reports half the
// round trip per second of run; we double it and weight the per-second percentiles by count.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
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
                     int seconds, const std::string& tmp_prefix) {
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
  ping.insert(ping.end(), {"-D", std::to_string(seconds + 1), "-Qminmatch:1", "-Qinitwait:5", "ping", "size",
                           std::to_string(size)});
  Child pong_p = spawn(pong, env, tmp_prefix + "-pong.log");
  Child ping_p = spawn(ping, env, tmp_prefix + "-ping.log");
  const bool ok = ping_p.wait_exit(std::chrono::seconds(seconds + 10));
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
// Project: master (this process) and slave echo (forked child).

constexpr const char* kM2S = "m2s";
constexpr const char* kS2M = "s2m";

[[noreturn]] void run_echo(std::uint32_t domain, const std::string& xml, const tdds::QosProfile& qos,
                           double max_runtime_s) {
  // Dies with the master, whatever happens to it.
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  try {
    tdds::Participant pp(domain, xml);
    tdds::Topic<teleop_msg_State> topic(pp);
    tdds::Reader<teleop_msg_State> rd(pp, topic, qos, kM2S);
    tdds::Writer<teleop_msg_State> wr(pp, topic, qos, kS2M);
    teleop_msg_State in{}, out{};
    std::uint64_t seq = 0;
    const std::int64_t end = mono_ns() + teleop::core::s_to_ns(max_runtime_s);
    while (mono_ns() < end) {
      if (!rd.wait(100ms)) continue;
      const std::int64_t t_rx = mono_ns();
      if (!rd.take_latest(in)) continue;
      out = in;  // the slave's own state would go here; the echo is what the bench measures
      out.hdr.seq = ++seq;
      out.hdr.echo_seq = in.hdr.seq;
      out.hdr.echo_t_mono_ns = in.hdr.t_mono_ns;
      const std::int64_t t_tx = mono_ns();
      out.hdr.t_mono_ns = t_tx;
      out.hdr.echo_hold_ns = t_tx - t_rx;
      (void)wr.write(out);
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

ProjectResult run_project(std::uint32_t domain, const std::string& xml, const tdds::QosProfile& qos,
                          std::size_t samples, std::size_t warmup, double budget_s) {
  ProjectResult res;
  Child echo;
  std::fflush(nullptr);
  // Fork before this process touches DDS: the child starts Cyclone from scratch.
  echo.pid = fork();
  if (echo.pid < 0) {
    res.error = "fork failed";
    return res;
  }
  if (echo.pid == 0) run_echo(domain, xml, qos, budget_s + 5.0);

  tdds::Participant pp(domain, xml);
  tdds::Topic<teleop_msg_State> topic(pp);
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, kM2S);
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, kS2M);
  if (!wr.wait_matched(1, 10s) || !rd.wait_matched(1, 10s)) {
    res.error = "the echo process did not match within 10 s";
    return res;
  }
  const std::int64_t t_end = mono_ns() + teleop::core::s_to_ns(budget_s);
  std::vector<double> rtt_us;
  rtt_us.reserve(samples);
  teleop_msg_State out{}, in{};
  out.hdr.session_id = static_cast<std::uint64_t>(getpid());
  std::uint64_t seq = 0;
  const std::size_t total = samples + warmup;
  for (std::size_t i = 0; i < total && mono_ns() < t_end; ++i) {
    out.hdr.seq = ++seq;
    out.hdr.t_mono_ns = mono_ns();
    out.hdr.t_wall_ns = teleop::core::wall_ns();
    out.position[0] = static_cast<double>(i);
    if (!wr.write(out)) {
      ++res.lost;
      continue;
    }
    // Wait for this sample's echo (older echoes of a lost round are skipped); a best-effort loss
    // costs one 100 ms timeout.
    const std::int64_t give_up = mono_ns() + 100'000'000;
    bool got = false;
    while (!got) {
      const std::int64_t left = give_up - mono_ns();
      if (left <= 0) break;
      if (!rd.wait(std::chrono::nanoseconds(left))) continue;
      if (rd.take_latest(in) && in.hdr.echo_seq == seq) got = true;
    }
    const std::int64_t now = mono_ns();
    if (!got) {
      ++res.lost;
      continue;
    }
    if (i >= warmup) rtt_us.push_back(static_cast<double>(now - in.hdr.echo_t_mono_ns - in.hdr.echo_hold_ns) * 1e-3);
  }
  echo.stop();
  std::sort(rtt_us.begin(), rtt_us.end());
  res.rtt.samples = rtt_us.size();
  res.rtt.p50_us = percentile(rtt_us, 0.50);
  res.rtt.p99_us = percentile(rtt_us, 0.99);
  res.rtt.max_us = rtt_us.empty() ? 0.0 : rtt_us.back();
  if (rtt_us.size() < samples) res.error = "only " + std::to_string(rtt_us.size()) + " round trips within the budget";
  return res;
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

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
  double budget_s = 15.0;
  long long domain_opt = -1;
  app.add_option("--samples", samples, "round trips measured (after the warm-up)")->check(CLI::Range(1, 1000000));
  app.add_option("--warmup", warmup, "round trips discarded first")->check(CLI::Range(0, 100000));
  app.add_option("--qos", qos_name, "QoS profile: udp | reliable");
  app.add_option("--baseline-s", baseline_s, "seconds of ddsperf ping-pong")->check(CLI::Range(1, 10));
  app.add_option("--budget-s", budget_s, "time bound of the project's run (s)")->check(CLI::Range(1.0, 120.0));
  app.add_option("--domain", domain_opt, "DDS domain id (default: a private one from the pid)");
  app.add_flag("--json", json, "end with one JSON line");
  app.add_flag("--security", security, "DDS Security (not built yet)");
  app.add_flag("--skip-baseline", skip_baseline, "do not run ddsperf (ratios are then 0)");
  CLI11_PARSE(app, argc, argv);

  if (security) {
    std::cerr << "bench-rtt: --security: DDS Security profiles are not built yet\n";
    return 2;
  }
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
  ProjectResult proj;
  try {
    if (!skip_baseline) {
      base = run_ddsperf(domain, prefix, qos.kind == tdds::QosKind::Udp, payload, baseline_s, prefix);
    } else {
      base.error = "skipped";
    }
    proj = run_project(domain, xml, qos, samples, warmup, budget_s);
  } catch (const std::exception& e) {
    std::remove(prefix.c_str());
    std::cerr << "bench-rtt: " << e.what() << "\n";
    return 1;
  }
  std::remove(prefix.c_str());

  std::printf("bench-rtt  qos=%s  payload=%zu B  domain=%u  profile=localhost\n", qos_name.c_str(), payload, domain);
  std::printf("%-26s %10s %10s %10s %10s\n", "round trip (us)", "p50", "p99", "max", "samples");
  std::printf("%-26s %10.1f %10.1f %10.1f %10zu\n", "teleop State (waitset)", proj.rtt.p50_us, proj.rtt.p99_us,
              proj.rtt.max_us, proj.rtt.samples);
  if (base.error.empty()) {
    std::printf("%-26s %10.1f %10.1f %10.1f %10zu\n", "ddsperf ping-pong (x2)", base.rtt.p50_us, base.rtt.p99_us,
                base.rtt.max_us, base.rtt.samples);
    std::printf("%-26s %10.2f %10.2f   (targets: p50 <= 1.2, p99 <= 1.5)\n", "ratio project/baseline",
                ratio(proj.rtt.p50_us, base.rtt.p50_us), ratio(proj.rtt.p99_us, base.rtt.p99_us));
  } else {
    std::printf("baseline: %s\n", base.error.c_str());
  }
  if (proj.lost) std::printf("lost or timed-out round trips: %zu\n", proj.lost);
  if (!proj.error.empty()) std::printf("project: %s\n", proj.error.c_str());

  if (json) {
    nlohmann::json j;
    j["bench"] = "rtt";
    j["project"] = {{"p50_us", proj.rtt.p50_us}, {"p99_us", proj.rtt.p99_us}, {"max_us", proj.rtt.max_us},
                    {"samples", proj.rtt.samples}, {"qos", qos_name},        {"lost", proj.lost},
                    {"payload_bytes", payload}};
    j["baseline"] = {{"p50_us", base.rtt.p50_us}, {"p99_us", base.rtt.p99_us}, {"max_us", base.rtt.max_us},
                     {"samples", base.rtt.samples}, {"tool", "ddsperf"}};
    if (!base.error.empty()) j["baseline"]["error"] = base.error;
    j["ratio"] = {{"p50", ratio(proj.rtt.p50_us, base.rtt.p50_us)}, {"p99", ratio(proj.rtt.p99_us, base.rtt.p99_us)}};
    std::cout << j.dump() << std::endl;
  }
  return proj.error.empty() ? 0 : 1;
}
