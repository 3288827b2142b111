// bench-netem: how precisely the DDS relay (teleop-netem, a child process) realizes a configured
// delay, and what it costs at zero delay.
//
// Delay phases (1, 10, 100, 1000 ms by default): this process writes State at 1 kHz on m2s.tx
// (stamp = CLOCK_MONOTONIC right before dds_write), teleop-netem holds each sample for
// "delay D" and republishes it on m2s.rx, a reader in this process (its DATA_AVAILABLE listener,
// on Cyclone's receive thread) stamps the arrival. Error = arrival - stamp - D: the relay's release
// lateness plus the hop out of the relay (the hop in is absorbed by the sender-stamp anchor).
// Same host, one clock: no synchronization involved.
//
// Zero-delay phase: round trip through the relay ("delay 0ms" both ways) against the direct round
// trip (no relay), measured interleaved in the same seconds: every millisecond one ping, on the
// relay path and the direct path alternately; an echo process (this binary, --role echo) returns
// each sample on the matching path with its own arrival stamp in hdr.echo_t_mono_ns, so the one-way
// legs are known too. Baseline = the direct path: same types, QoS, participants and processes.
//
// The relay's hop compensation (on by default) brings each
// release forward by its estimate of the hop out, so the error is centred near 0 and can be
// negative (err_min_us). Baseline for the error: the spread of one direct DDS hop in the same run.
//
// Both this process and the echo apply SCHED_FIFO (when permitted) before creating their
// participant, as teleop-netem does, so that Cyclone's receive threads run at real-time priority on
// every hop. Bounded: about 20 s with the defaults; children are ended by PID (the echo also dies
// with us, PR_SET_PDEATHSIG); the relay ends by itself after the phase's duration in any case.
#include <fcntl.h>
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
#include <cstring>
#include <functional>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/dds.hpp"
#include "teleop/node/experiment.hpp"
#include "teleop/node/live.hpp"
#include "teleop/node/process.hpp"
#include "teleop/node/relay.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
namespace tdds = teleop::dds;
namespace fs = std::filesystem;
using teleop::core::mono_ns;
using nlohmann::json;

struct Pct {
  double min = 0, p50 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};

Pct pct(std::vector<double> v) {
  Pct p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))]; };
  p.min = v.front();
  p.p50 = at(0.5);
  p.p99 = at(0.99);
  p.max = v.back();
  return p;
}

// A child process, ended by PID: SIGTERM, then SIGKILL after a grace period.
struct Child {
  pid_t pid = -1;
  Child() = default;
  explicit Child(pid_t p) : pid(p) {}
  Child(Child&& o) noexcept : pid(std::exchange(o.pid, -1)) {}
  Child& operator=(Child&& o) noexcept {
    stop();
    pid = std::exchange(o.pid, -1);
    return *this;
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Returns the exit status (waitpid) or -1.
  int stop(std::chrono::milliseconds grace = 3000ms) {
    if (pid <= 0) return -1;
    kill(pid, SIGTERM);
    int st = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      if (waitpid(pid, &st, WNOHANG) == pid) break;
      if (std::chrono::steady_clock::now() - t0 > grace) {
        kill(pid, SIGKILL);
        waitpid(pid, &st, 0);
        break;
      }
      std::this_thread::sleep_for(5ms);
    }
    pid = -1;
    return st;
  }
  ~Child() { stop(); }
};

Child spawn(const std::vector<std::string>& args, const std::string& log_path, const std::string& netns = "") {
  return Child(teleop::node::spawn_process(args.at(0), {args.begin() + 1, args.end()}, log_path, netns));
}

// The experiment file the relay reads: the SCARA setup (the relay needs a valid experiment), the
// run's session id (partitions, domain) and the phase's netem words.
// link = true: the testbed's variant (profile lan on eth0, no `network:` section, so the direct
// partitions: the link-mode emulator is a wire the participants do not see).
std::string config_yaml(std::uint64_t session, const std::string& m2s, const std::string& s2m, double duration_s,
                        bool link = false) {
  std::ostringstream y;
  y << "experiment: {name: bench_netem, duration_s: " << duration_s << ", seed: 1, session_id: " << session << "}\n"
    << "dds: {domain_id: auto, qos: udp, deadline_ms: 5000, lease_ms: 5000, "
    << (link ? "profile: lan, interface: eth0" : "profile: localhost") << ", match_timeout_s: 10}\n"
    << "master:\n  device: {kind: sim, plant: scara}\n"
    << "  operator: {kind: sine, amplitude_rad: [0.5, 0.3], frequency_hz: 0.5}\n"
    << "slave:\n  device: {kind: sim, plant: scara}\n  environment: {kind: free}\n"
    << "scheme:\n  kind: pid_coupling\n  gains: {link1: {kp: 5, ki: 1, kd: 2}, link2: {kp: 8, ki: 2, kd: 3}}\n"
    << "log: {flush_ms: 100}\n";
  if (!link) y << "network: {m2s: \"" << m2s << "\", s2m: \"" << s2m << "\"}\n";
  return y.str();
}

std::string direct_m2s(const teleop::node::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.m2s"; }
std::string direct_s2m(const teleop::node::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.s2m"; }

std::string apply_rt(bool rt) {
  if (!rt) return "SCHED_OTHER (--no-rt)";
  teleop::core::RealtimeOptions o;
  o.priority = 80;
  const auto r = teleop::core::apply_realtime(o);
  return r.policy_string() + (r.warning.empty() ? "" : " (" + r.warning + ")");
}

// ---------------------------------------------------------------------------------------------
// --role echo: returns every sample on the matching path, its own arrival stamp in echo_t_mono_ns.

int run_echo(const std::string& config_path, pid_t parent, bool rt) {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) return 1;
  auto& stop = teleop::node::install_stop_signals();
  apply_rt(rt);
  const auto cfg = teleop::node::load_experiment(config_path, {});
  const auto parts = teleop::node::partitions_for(cfg);
  tdds::Participant pp(teleop::node::effective_domain(cfg), teleop::node::cyclone_xml_for(cfg));
  tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");
  const auto qos = tdds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth);
  tdds::Writer<teleop_msg_State> w_relay(pp, topic, qos, parts.s2m_tx), w_direct(pp, topic, qos, direct_s2m(cfg));
  tdds::Reader<teleop_msg_State> r_relay(pp, topic, qos, parts.m2s_rx), r_direct(pp, topic, qos, direct_m2s(cfg));
  auto echo = [](tdds::Reader<teleop_msg_State>& r, tdds::Writer<teleop_msg_State>& w) {
    const std::int64_t t = mono_ns();
    std::vector<teleop_msg_State> b;  // small; the listener runs once per sample
    b.reserve(8);
    r.take_all(b);
    for (auto& s : b) {
      s.hdr.echo_t_mono_ns = t;
      w.write(s);
    }
  };
  r_relay.on_data([&] { echo(r_relay, w_relay); });
  r_direct.on_data([&] { echo(r_direct, w_direct); });
  const std::int64_t end = mono_ns() + teleop::core::s_to_ns(120.0);  // never outlive a run by much
  while (!stop.load() && mono_ns() < end && getppid() == parent) std::this_thread::sleep_for(20ms);
  return 0;
}

// ---------------------------------------------------------------------------------------------

struct Recv {
  std::mutex mu;
  std::uint64_t seq_lo = 0, seq_hi = 0;  // the phase's measured samples: seq in [lo, hi)
  std::vector<double> a, b, c;           // per path: whatever the phase records
  std::size_t got = 0;
};

bool wait_until(const std::function<bool()>& f, double timeout_s) {
  const std::int64_t end = mono_ns() + teleop::core::s_to_ns(timeout_s);
  while (mono_ns() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return f();
}

json read_json(const std::string& p) {
  std::ifstream in(p);
  if (!in) return json();
  return json::parse(in, nullptr, false);
}

// The run's scratch directory (configs, relay outputs, logs), removed however the run ends.
struct ScratchDir {
  std::string path;
  ScratchDir() {
    char tmpl[] = "/tmp/bench-netem-XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("mkdtemp failed");
    path = tmpl;
  }
  bool keep = false;
  ~ScratchDir() {
    if (keep) {
      std::fprintf(stderr, "bench-netem: kept %s\n", path.c_str());
      return;
    }
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Bench {
  std::string bin_dir, tmp;
  std::uint64_t session = 0;
  double seconds = 2.0;
  double spin_us = 100.0;
  bool rt = true;
  bool hop_comp = true;
  teleop::node::ExperimentConfig cfg;  // the session's (domain, partitions, XML)

  std::string write_config(const std::string& name, const std::string& m2s, const std::string& s2m, double dur) {
    const std::string p = tmp + "/" + name + ".yaml";
    std::ofstream(p) << config_yaml(session, m2s, s2m, dur);
    return p;
  }

  Child start_relay(const std::string& name, const std::string& words, double dur) {
    const std::string cfgp = write_config(name, words, words, dur);
    const std::string out = tmp + "/" + name;
    fs::create_directories(out);
    std::ostringstream spin;
    spin << spin_us;
    std::vector<std::string> args = {bin_dir + "/teleop-netem", "--config", cfgp, "--out", out, "--spin-us", spin.str()};
    if (!hop_comp) args.emplace_back("--no-hop-compensation");
    return spawn(args, out + ".log");
  }
};

struct DelayResult {
  double delay_ms;
  Pct err_us, late_us;
  std::size_t sent = 0;
};

DelayResult run_delay_phase(Bench& B, tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic,
                            const tdds::QosProfile& qos, double delay_ms, std::uint64_t seq_base) {
  const auto parts = teleop::node::partitions_for(B.cfg);
  std::ostringstream w;
  w << "delay " << delay_ms << "ms";
  const std::string name = "delay_" + std::to_string(static_cast<long>(delay_ms)) + "ms";
  const double warm_s = 0.2;
  Child relay = B.start_relay(name, w.str(), warm_s + B.seconds + delay_ms * 1e-3 + 2.0);
  Recv rec;  // before the reader: its listener writes here until the reader is gone
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, parts.m2s_tx);
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, parts.m2s_rx);
  const auto n_meas = static_cast<std::uint64_t>(B.seconds * 1000.0);
  const auto n_warm = static_cast<std::uint64_t>(warm_s * 1000.0);
  rec.seq_lo = seq_base + n_warm;
  rec.seq_hi = rec.seq_lo + n_meas;
  rec.a.reserve(n_meas);
  const auto d_ns = static_cast<std::int64_t>(delay_ms * 1e6);
  rd.on_data([&] {
    const std::int64_t t = mono_ns();
    std::vector<teleop_msg_State> b;
    b.reserve(8);
    rd.take_all(b);
    std::lock_guard<std::mutex> lk(rec.mu);
    for (const auto& s : b) {
      if (s.hdr.seq < rec.seq_lo || s.hdr.seq >= rec.seq_hi) continue;
      rec.a.push_back(static_cast<double>(t - s.hdr.t_mono_ns - d_ns) * 1e-3);
    }
  });
  if (!wait_until([&] { return wr.matched_count() >= 1 && rd.matched_count() >= 1; }, 10.0)) {
    throw std::runtime_error("relay for '" + w.str() + "' did not match within 10 s (log: " + B.tmp + "/" + name + ".log)");
  }
  teleop_msg_State s{};
  s.hdr.session_id = B.session;
  std::int64_t next = mono_ns() + 1'000'000;
  for (std::uint64_t i = 0; i < n_warm + n_meas; ++i) {
    teleop::core::sleep_until_ns(next);
    next += 1'000'000;
    s.hdr.seq = seq_base + i;
    s.hdr.t_mono_ns = mono_ns();
    wr.write(s);
  }
  std::this_thread::sleep_for(std::chrono::nanoseconds(d_ns) + 300ms);
  relay.stop();
  DelayResult r;
  r.delay_ms = delay_ms;
  r.sent = n_meas;
  {
    std::lock_guard<std::mutex> lk(rec.mu);
    r.err_us = pct(rec.a);
  }
  const json nj = read_json(B.tmp + "/" + name + "/netem.json");
  if (nj.is_object() && nj["m2s"]["release_late_us"]["p99"].is_number()) {
    r.late_us.p50 = nj["m2s"]["release_late_us"]["p50"].get<double>();
    r.late_us.p99 = nj["m2s"]["release_late_us"]["p99"].get<double>();
    r.late_us.max = nj["m2s"]["release_late_us"]["max"].get<double>();
    r.late_us.n = nj["m2s"]["release_late_us"]["n"].get<std::size_t>();
  }
  return r;
}

struct RttResult {
  Pct rtt_relay, rtt_direct, fwd_relay, fwd_direct;
  double relay_inside_p50_us = 0, relay_inside_p99_us = 0;  // arrival at the relay -> written
};

RttResult run_rtt_phase(Bench& B, tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic,
                        const tdds::QosProfile& qos, std::uint64_t seq_base, const std::string& self) {
  const auto parts = teleop::node::partitions_for(B.cfg);
  const double warm_s = 0.3;
  const std::string name = "rtt_0ms";
  Child relay = B.start_relay(name, "delay 0ms", warm_s + B.seconds + 12.0);
  const std::string echo_cfg = B.tmp + "/" + name + ".yaml";
  Child echo = spawn({self, "--role", "echo", "--config", echo_cfg, "--parent", std::to_string(getpid()),
                      B.rt ? "--rt" : "--no-rt"},
                     B.tmp + "/echo.log");
  Recv rel, dir;  // before the readers (their listeners write here)
  tdds::Writer<teleop_msg_State> w_relay(pp, topic, qos, parts.m2s_tx), w_direct(pp, topic, qos, direct_m2s(B.cfg));
  tdds::Reader<teleop_msg_State> r_relay(pp, topic, qos, parts.s2m_rx), r_direct(pp, topic, qos, direct_s2m(B.cfg));
  auto handler = [](tdds::Reader<teleop_msg_State>& r, Recv& rec) {
    const std::int64_t t = mono_ns();
    std::vector<teleop_msg_State> b;
    b.reserve(8);
    r.take_all(b);
    std::lock_guard<std::mutex> lk(rec.mu);
    for (const auto& s : b) {
      ++rec.got;
      if (s.hdr.seq < rec.seq_lo || s.hdr.seq >= rec.seq_hi) continue;
      rec.a.push_back(static_cast<double>(t - s.hdr.t_mono_ns) * 1e-3);                 // round trip
      rec.b.push_back(static_cast<double>(s.hdr.echo_t_mono_ns - s.hdr.t_mono_ns) * 1e-3);  // there
    }
  };
  r_relay.on_data([&] { handler(r_relay, rel); });
  r_direct.on_data([&] { handler(r_direct, dir); });
  const auto n_meas = static_cast<std::uint64_t>(B.seconds * 1000.0);  // pings per path
  for (Recv* r : {&rel, &dir}) {
    r->seq_lo = seq_base + static_cast<std::uint64_t>(warm_s * 1000.0) * 2;
    r->seq_hi = r->seq_lo + 2 * n_meas;
    r->a.reserve(n_meas);
    r->b.reserve(n_meas);
  }
  // Both paths answer (every hop matched, the relay's listeners installed) before measuring.
  teleop_msg_State s{};
  s.hdr.session_id = B.session;
  std::uint64_t seq = 1;
  const bool ok = wait_until(
      [&] {
        s.hdr.seq = seq++;
        s.hdr.t_mono_ns = mono_ns();
        w_relay.write(s);
        w_direct.write(s);
        std::lock_guard<std::mutex> l1(rel.mu), l2(dir.mu);
        return rel.got >= 20 && dir.got >= 20;
      },
      15.0);
  if (!ok) throw std::runtime_error("no echo through the relay / direct within 15 s (logs in " + B.tmp + ")");
  std::this_thread::sleep_for(50ms);
  // One ping a millisecond, alternating paths (even seq: relay, odd: direct), one in flight.
  std::int64_t next = mono_ns() + 1'000'000;
  const std::uint64_t total = static_cast<std::uint64_t>(warm_s * 1000.0) * 2 + 2 * n_meas;
  for (std::uint64_t i = 0; i < total; ++i) {
    teleop::core::sleep_until_ns(next);
    next += 1'000'000;
    s.hdr.seq = seq_base + i;
    s.hdr.t_mono_ns = mono_ns();
    (i % 2 == 0 ? w_relay : w_direct).write(s);
  }
  std::this_thread::sleep_for(100ms);
  echo.stop();
  relay.stop();
  RttResult r;
  std::lock_guard<std::mutex> l1(rel.mu), l2(dir.mu);
  r.rtt_relay = pct(rel.a);
  r.fwd_relay = pct(rel.b);
  r.rtt_direct = pct(dir.a);
  r.fwd_direct = pct(dir.b);
  const json nj = read_json(B.tmp + "/" + name + "/netem.json");
  if (nj.is_object() && nj["m2s"]["on_arrival_us"]["p50"].is_number()) {
    r.relay_inside_p50_us = nj["m2s"]["on_arrival_us"]["p50"].get<double>();
    r.relay_inside_p99_us = nj["m2s"]["on_arrival_us"]["p99"].get<double>();
  }
  return r;
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ',')) v.push_back(std::stod(t));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-netem: realized delay error of teleop-netem (1 kHz State stream) and its zero-delay round "
               "trip against direct DDS"};
  bool as_json = false, rt = true, keep = false;
  double seconds = 2.0, spin_us = teleop::node::RelayOptions{}.spin_us;
  std::string delays = "1,10,100,1000", role, config;
  bool no_hop_comp = false;
  int parent = 0;
  app.add_flag("--json", as_json, "end with one JSON line");
  app.add_option("--seconds", seconds, "measured seconds per phase")->check(CLI::Range(0.1, 30.0));
  app.add_option("--delays", delays, "comma-separated delays in ms");
  app.add_option("--spin-us", spin_us, "teleop-netem --spin-us")->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--no-hop-compensation", no_hop_comp, "teleop-netem --no-hop-compensation");
  app.add_flag("--rt,!--no-rt", rt, "SCHED_FIFO in this process and the echo (when permitted)");
  app.add_flag("--keep", keep, "keep the scratch directory (relay traces, netem.json, logs)");
  app.add_option("--role", role, "internal: echo")->group("");
  app.add_option("--config", config, "internal")->group("");
  app.add_option("--parent", parent, "internal")->group("");
  CLI11_PARSE(app, argc, argv);
  try {
    if (role == "echo") return run_echo(config, static_cast<pid_t>(parent), rt);

    const std::string self = fs::read_symlink("/proc/self/exe").string();
    Bench B;
    B.bin_dir = fs::path(self).parent_path().string();
    B.seconds = seconds;
    B.spin_us = spin_us;
    B.rt = rt;
    B.hop_comp = !no_hop_comp;
    ScratchDir scratch;
    scratch.keep = keep;
    B.tmp = scratch.path;
    std::random_device rd;
    B.session = ((static_cast<std::uint64_t>(rd()) << 20) ^ static_cast<std::uint64_t>(getpid())) | 1u;
    B.cfg = teleop::node::load_experiment(B.write_config("session", "delay 0ms", "delay 0ms", 10), {});
    const std::vector<double> ds = parse_list(delays);
    for (double d : ds) {
      if (!(d > 0 && d <= 5000)) throw std::runtime_error("--delays: each delay must be in (0, 5000] ms");
    }

    const std::string policy = apply_rt(rt);
    tdds::Participant pp(teleop::node::effective_domain(B.cfg), teleop::node::cyclone_xml_for(B.cfg));
    tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");
    const auto qos = tdds::make_qos_profile(B.cfg.dds.qos, B.cfg.dds.deadline_ms, B.cfg.dds.lease_ms, B.cfg.dds.depth);

    json proj, base_j, ratio;
    bool targets_ok = true;
    std::uint64_t base = 1'000'000;
    std::printf("bench-netem: teleop-netem relay on localhost, State at 1 kHz, %.1f s per phase, spin %.0f us, %s, "
                "hop compensation %s\n",
                seconds, spin_us, policy.c_str(), B.hop_comp ? "on" : "off");
    {
      std::vector<DelayResult> res;
      for (double d : ds) {
        res.push_back(run_delay_phase(B, pp, topic, qos, d, base));
        base += 1'000'000;
      }
      const RttResult rr = run_rtt_phase(B, pp, topic, qos, base, self);
      base += 1'000'000;
      const std::string sfx;
      std::printf("error = arrival - sender stamp - delay (release lateness + the hop out of the relay%s)\n",
                  B.hop_comp ? ", less its estimate" : "");
      std::printf("%10s %8s %10s %10s %10s %10s %12s\n", "delay_ms", "n", "err_min_us", "err_p50_us", "err_p99_us",
                  "err_max_us", "late_p99_us");
      bool err_ok = true;
      for (const auto& r : res) {
        std::printf("%10g %8zu %10.1f %10.1f %10.1f %10.1f %12.1f\n", r.delay_ms, r.err_us.n, r.err_us.min, r.err_us.p50,
                    r.err_us.p99, r.err_us.max, r.late_us.p99);
        const std::string k = "err_" + std::to_string(static_cast<long>(r.delay_ms)) + "ms_";
        proj[k + "min_us" + sfx] = r.err_us.min;
        proj[k + "p50_us" + sfx] = r.err_us.p50;
        proj[k + "p99_us" + sfx] = r.err_us.p99;
        proj[k + "max_us" + sfx] = r.err_us.max;
        proj[k + "received" + sfx] = r.err_us.n;
        proj["release_late_" + std::to_string(static_cast<long>(r.delay_ms)) + "ms_p99_us" + sfx] = r.late_us.p99;
        err_ok = err_ok && r.err_us.n > 0 && r.err_us.p99 <= 100.0;
      }
      std::printf("zero delay, interleaved pings (one per ms, alternating paths):\n");
      std::printf("%-22s %8s %10s %10s %10s %14s %14s\n", "path", "n", "rtt_p50_us", "rtt_p99_us", "rtt_max_us",
                  "there_p50_us", "there_p99_us");
      std::printf("%-22s %8zu %10.1f %10.1f %10.1f %14.1f %14.1f\n", "relay (delay 0ms)", rr.rtt_relay.n,
                  rr.rtt_relay.p50, rr.rtt_relay.p99, rr.rtt_relay.max, rr.fwd_relay.p50, rr.fwd_relay.p99);
      std::printf("%-22s %8zu %10.1f %10.1f %10.1f %14.1f %14.1f\n", "direct (baseline)", rr.rtt_direct.n,
                  rr.rtt_direct.p50, rr.rtt_direct.p99, rr.rtt_direct.max, rr.fwd_direct.p50, rr.fwd_direct.p99);
      std::printf("time inside the relay at 0 ms (arrival -> written, m2s): p50 %.1f us, p99 %.1f us\n",
                  rr.relay_inside_p50_us, rr.relay_inside_p99_us);
      // What one direct DDS hop jitters in the same run: the floor under any relay's delay error.
      const double hop_spread = rr.fwd_direct.p99 - rr.fwd_direct.min;
      const double r50 = rr.rtt_direct.p50 > 0 ? rr.rtt_relay.p50 / rr.rtt_direct.p50 : 0.0;
      const double r99 = rr.rtt_direct.p99 > 0 ? rr.rtt_relay.p99 / rr.rtt_direct.p99 : 0.0;
      std::printf("direct one-way hop spread (p99 - min) in this run: %.1f us\n", hop_spread);
      std::printf("ratio relay/direct: rtt p50 %.2f, p99 %.2f (target <= 1.5); delay error p99 <= 100 us: %s\n", r50,
                  r99, err_ok ? "yes" : "NO");
      targets_ok = targets_ok && err_ok && r50 <= 1.5;
      proj["rtt_relay_0ms_p50_us" + sfx] = rr.rtt_relay.p50;
      proj["rtt_relay_0ms_p99_us" + sfx] = rr.rtt_relay.p99;
      proj["rtt_relay_0ms_max_us" + sfx] = rr.rtt_relay.max;
      proj["one_way_relay_0ms_p50_us" + sfx] = rr.fwd_relay.p50;
      proj["one_way_relay_0ms_p99_us" + sfx] = rr.fwd_relay.p99;
      proj["rtt_relay_0ms_n" + sfx] = rr.rtt_relay.n;
      proj["relay_inside_0ms_p50_us" + sfx] = rr.relay_inside_p50_us;
      proj["relay_inside_0ms_p99_us" + sfx] = rr.relay_inside_p99_us;
      base_j["rtt_direct_p50_us" + sfx] = rr.rtt_direct.p50;
      base_j["rtt_direct_p99_us" + sfx] = rr.rtt_direct.p99;
      base_j["rtt_direct_max_us" + sfx] = rr.rtt_direct.max;
      base_j["one_way_direct_min_us" + sfx] = rr.fwd_direct.min;
      base_j["one_way_direct_p50_us" + sfx] = rr.fwd_direct.p50;
      base_j["one_way_direct_p99_us" + sfx] = rr.fwd_direct.p99;
      base_j["one_way_direct_spread_us" + sfx] = hop_spread;
      base_j["rtt_direct_n" + sfx] = rr.rtt_direct.n;
      ratio["rtt_p50" + sfx] = r50;
      ratio["rtt_p99" + sfx] = r99;
    }
    proj["spin_us"] = spin_us;
    proj["policy"] = policy;
    proj["hop_compensation"] = B.hop_comp;
    std::printf("all targets met: %s\n", targets_ok ? "yes" : "NO");
    if (as_json) {
      std::cout << json{{"bench", "netem"}, {"project", proj}, {"baseline", base_j}, {"ratio", ratio}}.dump() << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-netem: %s\n", e.what());
    return 1;
  }
}
