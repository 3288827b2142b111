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
// Link pass (--link, default on as root; --no-link skips it, and it says why when it cannot run):
// teleop-netem --link on the netns testbed (deploy/netns-testbed.sh: NAME-m -- m0 [NAME-e] s0 --
// NAME-s). A pinger (--role pinger) in NAME-m sends one State a millisecond to the echo in NAME-s
// over eth0 (profile lan, direct partitions); between m0 and s0 alternately the kernel bridge
// (`bridge NAME`, the baseline) and the emulator at 0 ms, phases bridge / link / bridge / link with
// the same processes and participants throughout, so the ratio is "same run". Then two link phases
// with "delay 10ms" / "delay 100ms" m2s: one-way error = echo arrival - sender stamp - delay - the
// bridge's one-way p50 (the namespaces share CLOCK_MONOTONIC). Each link phase has its own emulator
// process (started after `unbridge`, stopped before `bridge`), whose netem.json gives the release
// lateness.
//
// Both this process and the echo apply SCHED_FIFO (when permitted) before creating their
// participant, as teleop-netem does, so that Cyclone's receive threads run at real-time priority on
// every hop. Bounded: about 2 minutes with the defaults (10 s per delay phase: docs/benchmarks.md
// says why; the planned time is printed first); children are ended by PID (the echo and the
// pinger also die with us, PR_SET_PDEATHSIG); the relay and the link emulator end by themselves
// after their duration in any case; the testbed is taken down however the pass ends.
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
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

#include "teleop/setup/dds.hpp"
#include "teleop/core/signals.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/dds.hpp"
#include "teleop/net/inline_link.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/runner/live.hpp"
#include "teleop/runner/process.hpp"
#include "teleop/emulator/relay.hpp"
#include "child.hpp"
#include "table.hpp"
#include "machine.hpp"
#include "verdict.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
namespace tdds = teleop::dds;
namespace fs = std::filesystem;
namespace tb = teleop::bench;
using teleop::core::mono_ns;
using nlohmann::json;

struct Pct {
  double min = teleop::bench::kNotMeasured, p50 = teleop::bench::kNotMeasured, p99 = teleop::bench::kNotMeasured,
         max = teleop::bench::kNotMeasured;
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

using teleop::bench::Child;
using teleop::bench::spawn;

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

std::string direct_m2s(const teleop::setup::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.m2s"; }
std::string direct_s2m(const teleop::setup::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.s2m"; }
// The inline path: direct partitions, each receiver passing arrivals through net::InlineLink.
std::string inline_m2s(const teleop::setup::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.im2s"; }
std::string inline_s2m(const teleop::setup::ExperimentConfig& c) { return "teleop/" + std::to_string(c.session_id) + "/bench.is2m"; }


teleop::net::InlineLink make_inline(const std::string& words, std::uint64_t seed) {
  return teleop::net::InlineLink(teleop::net::Schedule::constant(teleop::net::parse_netem(words)), seed, mono_ns(),
                                 teleop::net::kStateWireBytes, 1 << 16);
}

// A receiving end in network.mode: inline: the reader's samples go through an InlineLink, stamped
// on arrival in the listener, as a node takes them.
struct InlineEnd {
  teleop::net::InlineLink link;
  std::vector<teleop_msg_State> raw;
  std::vector<teleop::core::StateMsg> due;
  InlineEnd(const std::string& words, std::uint64_t seed) : link(make_inline(words, seed)) {
    raw.reserve(8);
    due.reserve(8);
  }
  /// The reader's samples into the link, arrived at `t`.
  void arrive(tdds::Reader<teleop_msg_State>& r, std::int64_t t) {
    raw.clear();
    r.take_all(raw);
    for (const auto& x : raw) link.arrive(teleop::dds::from_dds(x), t);
  }
  /// arrive(), then the copies due now (in `due`).
  std::vector<teleop::core::StateMsg>& pass(tdds::Reader<teleop_msg_State>& r, std::int64_t t) {
    arrive(r, t);
    due.clear();
    link.take_due(mono_ns(), due);
    return due;
  }
};

std::string apply_rt(bool rt) {
  if (!rt) return "SCHED_OTHER (--no-rt)";
  teleop::core::RealtimeOptions o;
  o.priority = 80;
  const auto r = teleop::core::apply_realtime(o);
  return r.policy_string() + (r.warning.empty() ? "" : " (" + r.warning + ")");
}

// The run's participant, State topic and QoS, as every process of the bench makes them.
struct StateBus {
  tdds::Participant pp;
  tdds::Topic<teleop_msg_State> topic;
  tdds::QosProfile qos;
  explicit StateBus(const teleop::setup::ExperimentConfig& cfg)
      : pp(teleop::setup::effective_domain(cfg), teleop::setup::cyclone_xml_for(cfg)),
        topic(pp, "teleop_state"),
        qos(tdds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth)) {}
};

// Every child role (echo, sender, pinger) dies with its parent and does not start under another
// one, ends on SIGTERM / SIGINT (the flag returned), and applies SCHED_FIFO when asked, before its
// participant exists (Cyclone's threads inherit it). Null: the parent is already gone.
std::atomic<bool>* start_role(pid_t parent, bool rt) {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) return nullptr;
  std::atomic<bool>* stop = &teleop::core::install_stop_signals();
  apply_rt(rt);
  return stop;
}

// ---------------------------------------------------------------------------------------------
// --role echo: returns every sample on the matching path, its own arrival stamp in echo_t_mono_ns.

int run_echo(const std::string& config_path, pid_t parent, bool rt) {
  std::atomic<bool>* stop_flag = start_role(parent, rt);
  if (!stop_flag) return 1;
  std::atomic<bool>& stop = *stop_flag;
  const auto cfg = teleop::setup::load_experiment(config_path, {});
  const auto parts = teleop::setup::partitions_for(cfg);
  StateBus bus(cfg);
  auto& pp = bus.pp;
  auto& topic = bus.topic;
  const auto& qos = bus.qos;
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
  // The inline path at 0 ms: arrivals through an InlineLink (as a node in network.mode: inline
  // takes them), due at once, echoed from the listener.
  InlineEnd ie("delay 0ms", 2);
  tdds::Writer<teleop_msg_State> w_inline(pp, topic, qos, inline_s2m(cfg));
  tdds::Reader<teleop_msg_State> r_inline(pp, topic, qos, inline_m2s(cfg));
  r_inline.on_data([&] {
    const std::int64_t t = mono_ns();
    for (auto& m : ie.pass(r_inline, t)) {
      m.hdr.echo_t_mono_ns = t;
      w_inline.write(teleop::dds::to_dds(m));
    }
  });
  r_relay.on_data([&] { echo(r_relay, w_relay); });
  r_direct.on_data([&] { echo(r_direct, w_direct); });
  const std::int64_t end = mono_ns() + teleop::core::s_to_ns(120.0);  // never outlive a run by much
  while (!stop.load() && mono_ns() < end && getppid() == parent) std::this_thread::sleep_for(20ms);
  return 0;
}

// ---------------------------------------------------------------------------------------------

// --role sender: `count` States at 1 kHz on the inline partition, seq from `seq_base`, each stamped
// right before its write (the sending node of an inline run); starts once the reader matched.
int run_sender(const std::string& config_path, pid_t parent, bool rt, std::uint64_t seq_base, std::uint64_t count) {
  std::atomic<bool>* stop_flag = start_role(parent, rt);
  if (!stop_flag) return 1;
  std::atomic<bool>& stop = *stop_flag;
  const auto cfg = teleop::setup::load_experiment(config_path, {});
  StateBus bus(cfg);
  auto& pp = bus.pp;
  auto& topic = bus.topic;
  const auto& qos = bus.qos;
  tdds::Writer<teleop_msg_State> w(pp, topic, qos, inline_m2s(cfg));
  if (!w.wait_matched(1, 10s)) return 1;
  std::this_thread::sleep_for(50ms);  // the reader's side matched too
  teleop_msg_State s{};
  s.hdr.session_id = cfg.session_id;
  std::int64_t next = mono_ns() + 1'000'000;
  for (std::uint64_t i = 0; i < count && !stop.load() && getppid() == parent; ++i) {
    teleop::core::sleep_until_ns(next);
    next += 1'000'000;
    s.hdr.seq = seq_base + i;
    s.hdr.t_mono_ns = mono_ns();
    w.write(s);
  }
  std::this_thread::sleep_for(100ms);
  return 0;
}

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
  double seconds = 10.0;     // measured seconds per delay phase (--seconds)
  double rtt_seconds = 3.0;  // measured seconds per path of the zero-delay round trip (--rtt-seconds)
  double spin_us = 100.0;
  int cpu_latency_us = 0;  // --cpu-latency-us, this process's request and every teleop-netem's
  bool rt = true;
  bool hop_comp = true;
  bool link_busy_poll = false;
  bool skip_baseline = false;  // no direct pings in the zero-delay phase
  teleop::setup::ExperimentConfig cfg;  // the session's (domain, partitions, XML)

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
    std::vector<std::string> args = {bin_dir + "/teleop-netem", "--config", cfgp, "--out", out, "--spin-us", spin.str(),
                                     "--cpu-latency-us", std::to_string(cpu_latency_us)};
    if (!hop_comp) args.emplace_back("--no-hop-compensation");
    return spawn(args, out + ".log");
  }
};

struct DelayResult {
  double delay_ms;
  Pct err_us, late_us;
  std::size_t sent = 0;
  std::vector<double> err;  // every error, in the order the samples were seen (stalls show as runs)
};

// What both delay passes (relay, inline) send in a phase: warm-up samples, then the measured ones,
// 1 kHz, at a constant delay.
struct DelayPlan {
  std::string words;  // "delay Dms"
  double warm_s = 0.2;
  std::uint64_t n_warm = 0, n_meas = 0;
  std::int64_t d_ns = 0;
  DelayPlan(const Bench& B, double delay_ms)
      : n_warm(static_cast<std::uint64_t>(warm_s * 1000.0)),
        n_meas(static_cast<std::uint64_t>(B.seconds * 1000.0)),
        d_ns(static_cast<std::int64_t>(delay_ms * 1e6)) {
    std::ostringstream w;
    w << "delay " << delay_ms << "ms";
    words = w.str();
  }
};

DelayResult run_delay_phase(Bench& B, tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic,
                            const tdds::QosProfile& qos, double delay_ms, std::uint64_t seq_base) {
  const auto parts = teleop::setup::partitions_for(B.cfg);
  const DelayPlan plan(B, delay_ms);
  const std::string name = "delay_" + std::to_string(static_cast<long>(delay_ms)) + "ms";
  Child relay = B.start_relay(name, plan.words, plan.warm_s + B.seconds + delay_ms * 1e-3 + 2.0);
  Recv rec;  // before the reader: its listener writes here until the reader is gone
  tdds::Writer<teleop_msg_State> wr(pp, topic, qos, parts.m2s_tx);
  tdds::Reader<teleop_msg_State> rd(pp, topic, qos, parts.m2s_rx);
  const std::uint64_t n_meas = plan.n_meas, n_warm = plan.n_warm;
  const std::int64_t d_ns = plan.d_ns;
  rec.seq_lo = seq_base + n_warm;
  rec.seq_hi = rec.seq_lo + n_meas;
  rec.a.reserve(n_meas);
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
    throw std::runtime_error("relay for '" + plan.words + "' did not match within 10 s (log: " + B.tmp + "/" + name + ".log)");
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
    r.err = std::move(rec.a);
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

// Inline, delay accuracy: a sender process writes State at 1 kHz on the inline partition; here,
// as in a node with network.mode: inline, the reader's listener passes each arrival to an
// InlineLink ("delay D"), and a consumer thread waits for the releases (sleep, then spin: the
// node's wait) and stamps when it has each. Error = that time - sender stamp - D.
DelayResult run_inline_delay_phase(Bench& B, tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic,
                                   const tdds::QosProfile& qos, double delay_ms, std::uint64_t seq_base,
                                   const std::string& self) {
  const DelayPlan plan(B, delay_ms);
  const std::uint64_t n_meas = plan.n_meas, n_warm = plan.n_warm;
  const std::int64_t d_ns = plan.d_ns;
  InlineEnd ie(plan.words, 4);
  teleop::net::InlineLink& il = ie.link;
  std::vector<double> err_us;
  err_us.reserve(n_meas);
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    std::vector<teleop::core::StateMsg> due;
    due.reserve(64);
    while (!done.load()) {
      if (!il.wait_due(mono_ns() + 20'000'000, teleop::net::kDefaultSpinNs)) continue;
      due.clear();
      il.take_due(mono_ns(), due);
      const std::int64_t t = mono_ns();
      for (const auto& m : due) {
        if (m.hdr.seq >= seq_base + n_warm && m.hdr.seq < seq_base + n_warm + n_meas) {
          err_us.push_back(static_cast<double>(t - m.hdr.t_mono_ns - d_ns) * 1e-3);
        }
      }
    }
  });
  struct Join {
    std::atomic<bool>& done;
    std::thread& t;
    ~Join() {
      done = true;
      if (t.joinable()) t.join();
    }
  } join{done, consumer};
  {
    tdds::Reader<teleop_msg_State> rd(pp, topic, qos, inline_m2s(B.cfg));
    rd.on_data([&] { ie.arrive(rd, mono_ns()); });
    Child sender = spawn({self, "--role", "sender", "--config", B.tmp + "/session.yaml", "--parent",
                          std::to_string(getpid()), B.rt ? "--rt" : "--no-rt", "--seq-base", std::to_string(seq_base),
                          "--count", std::to_string(n_warm + n_meas)},
                         B.tmp + "/sender.log");
    // Bounded: matching (<= 10 s), the samples, the delay and the sender's exit.
    const std::int64_t end = mono_ns() + teleop::core::s_to_ns(12.0 + plan.warm_s + B.seconds) + d_ns;
    int st = 0;
    while (mono_ns() < end && waitpid(sender.pid, &st, WNOHANG) == 0) std::this_thread::sleep_for(10ms);
    if (sender.pid > 0 && waitpid(sender.pid, &st, WNOHANG) != 0) sender.pid = -1;
    std::this_thread::sleep_for(std::chrono::nanoseconds(d_ns) + 100ms);  // the last releases
  }
  done = true;
  consumer.join();
  DelayResult r;
  r.delay_ms = delay_ms;
  r.sent = n_meas;
  r.err_us = pct(err_us);
  r.err = std::move(err_us);
  return r;
}

constexpr double kRttWarmS = 0.3;  // the zero-delay phase's warm-up pings per path, seconds

struct RttResult {
  Pct rtt_relay, rtt_direct, fwd_relay, fwd_direct, rtt_inline, fwd_inline;
  double relay_inside_p50_us = 0, relay_inside_p99_us = 0;  // arrival at the relay -> written
};

RttResult run_rtt_phase(Bench& B, tdds::Participant& pp, tdds::Topic<teleop_msg_State>& topic,
                        const tdds::QosProfile& qos, std::uint64_t seq_base, const std::string& self) {
  const auto parts = teleop::setup::partitions_for(B.cfg);
  const double warm_s = kRttWarmS;
  const std::string name = "rtt_0ms";
  // The paths take turns, one ping a millisecond: the pings last 3 x (warm_s + rtt_seconds), which
  // the relay's duration must cover (it adds its match timeout and 10 s; stopped by PID after the
  // phase in any case). It was warm_s + seconds + 12, short of the pings from --seconds ~15 on.
  const double pings_s = 3.0 * (warm_s + B.rtt_seconds);
  Child relay = B.start_relay(name, "delay 0ms", pings_s + 12.0);
  const std::string echo_cfg = B.tmp + "/" + name + ".yaml";
  Child echo = spawn({self, "--role", "echo", "--config", echo_cfg, "--parent", std::to_string(getpid()),
                      B.rt ? "--rt" : "--no-rt"},
                     B.tmp + "/echo.log");
  Recv rel, dir, inl;  // before the readers (their listeners write here)
  InlineEnd ie("delay 0ms", 3);
  tdds::Writer<teleop_msg_State> w_relay(pp, topic, qos, parts.m2s_tx), w_direct(pp, topic, qos, direct_m2s(B.cfg));
  tdds::Writer<teleop_msg_State> w_inline(pp, topic, qos, inline_m2s(B.cfg));
  tdds::Reader<teleop_msg_State> r_relay(pp, topic, qos, parts.s2m_rx), r_direct(pp, topic, qos, direct_s2m(B.cfg));
  tdds::Reader<teleop_msg_State> r_inline(pp, topic, qos, inline_s2m(B.cfg));
  // Every path stamps its round trip when the sample is in this side's hands: after take_all here,
  // after the inline link's take_due below (stamping the direct path before its take_all would
  // leave that cost out of the baseline only).
  auto handler = [](tdds::Reader<teleop_msg_State>& r, Recv& rec) {
    std::vector<teleop_msg_State> b;
    b.reserve(8);
    r.take_all(b);
    const std::int64_t t = mono_ns();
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
  // Inline: through this side's InlineLink (0 ms: due at once), then recorded as the others.
  r_inline.on_data([&] {
    const auto& due = ie.pass(r_inline, mono_ns());
    const std::int64_t t_use = mono_ns();
    std::lock_guard<std::mutex> lk(inl.mu);
    for (const auto& m : due) {
      ++inl.got;
      if (m.hdr.seq < inl.seq_lo || m.hdr.seq >= inl.seq_hi) continue;
      inl.a.push_back(static_cast<double>(t_use - m.hdr.t_mono_ns) * 1e-3);
      inl.b.push_back(static_cast<double>(m.hdr.echo_t_mono_ns - m.hdr.t_mono_ns) * 1e-3);
    }
  });
  const auto n_meas = static_cast<std::uint64_t>(B.rtt_seconds * 1000.0);  // pings per path
  for (Recv* r : {&rel, &dir, &inl}) {
    r->seq_lo = seq_base + static_cast<std::uint64_t>(warm_s * 1000.0) * 3;
    r->seq_hi = r->seq_lo + 3 * n_meas;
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
        w_inline.write(s);
        std::lock_guard<std::mutex> l1(rel.mu), l2(dir.mu), l3(inl.mu);
        return rel.got >= 20 && inl.got >= 20 && (B.skip_baseline || dir.got >= 20);
      },
      15.0);
  if (!ok) throw std::runtime_error("no echo through the relay / direct / inline within 15 s (logs in " + B.tmp + ")");
  std::this_thread::sleep_for(50ms);
  // One ping a millisecond, the paths in turn (seq % 3: relay, direct, inline), one in flight.
  std::int64_t next = mono_ns() + 1'000'000;
  const std::uint64_t total = static_cast<std::uint64_t>(warm_s * 1000.0) * 3 + 3 * n_meas;
  for (std::uint64_t i = 0; i < total; ++i) {
    teleop::core::sleep_until_ns(next);
    next += 1'000'000;
    s.hdr.seq = seq_base + i;
    s.hdr.t_mono_ns = mono_ns();
    if (i % 3 == 0) {
      w_relay.write(s);
    } else if (i % 3 == 2) {
      w_inline.write(s);
    } else if (!B.skip_baseline) {
      w_direct.write(s);
    }
  }
  std::this_thread::sleep_for(100ms);
  echo.stop();
  relay.stop();
  RttResult r;
  std::lock_guard<std::mutex> l1(rel.mu), l2(dir.mu), l3(inl.mu);
  r.rtt_inline = pct(inl.a);
  r.fwd_inline = pct(inl.b);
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

// ---------------------------------------------------------------------------------------------
// Link pass: the DDS round trip through teleop-netem --link at 0 ms against the kernel bridge, on
// the netns testbed (deploy/netns-testbed.sh): echo in NAME-s, pinger in NAME-m, alternately the
// bridge and the emulator between m0 and s0 in NAME-e. The same processes and participants answer
// in every phase (they stay matched across the switch, lease 5 s), so the ratio is "same run".

// --role pinger: one ping a millisecond on the direct partition until SIGTERM or --duration;
// writes every ping (send stamp, the echo's arrival stamp, back; 0 = no answer) to --out.
// Ready (out + ".ready") once 20 pings came back.
int run_pinger(const std::string& config_path, pid_t parent, bool rt, const std::string& out, double duration_s) {
  std::atomic<bool>* stop_flag = start_role(parent, rt);
  if (!stop_flag) return 1;
  std::atomic<bool>& stop = *stop_flag;
  const auto cfg = teleop::setup::load_experiment(config_path, {});
  const auto parts = teleop::setup::partitions_for(cfg);
  struct Ping {
    std::int64_t sent = 0, echo = 0, back = 0;
  };
  const auto n = static_cast<std::size_t>(duration_s * 1000.0) + 16;
  std::vector<Ping> pings(n);
  std::mutex mu;
  std::size_t answered = 0;
  StateBus bus(cfg);
  auto& pp = bus.pp;
  auto& topic = bus.topic;
  const auto& qos = bus.qos;
  tdds::Writer<teleop_msg_State> w(pp, topic, qos, parts.m2s_tx);
  tdds::Reader<teleop_msg_State> r(pp, topic, qos, parts.s2m_rx);
  r.on_data([&] {
    const std::int64_t t = mono_ns();
    std::vector<teleop_msg_State> b;
    b.reserve(8);
    r.take_all(b);
    std::lock_guard<std::mutex> lk(mu);
    for (const auto& s : b) {
      if (s.hdr.session_id != cfg.session_id || s.hdr.seq >= n) continue;
      Ping& p = pings[s.hdr.seq];
      if (p.back != 0 || p.sent != s.hdr.t_mono_ns) continue;  // a duplicate, or not ours
      p.back = t;
      p.echo = s.hdr.echo_t_mono_ns;
      ++answered;
    }
  });
  teleop_msg_State s{};
  s.hdr.session_id = cfg.session_id;
  bool ready = false;
  std::int64_t next = mono_ns() + 1'000'000;
  for (std::size_t i = 0; i < n && !stop.load() && getppid() == parent; ++i) {
    teleop::core::sleep_until_ns(next);
    next += 1'000'000;
    const std::int64_t t = mono_ns();
    {
      std::lock_guard<std::mutex> lk(mu);
      pings[i].sent = t;
      if (!ready && answered >= 20) {
        std::ofstream(out + ".ready") << "ready\n";
        ready = true;
      }
    }
    s.hdr.seq = i;
    s.hdr.t_mono_ns = t;
    w.write(s);
  }
  std::this_thread::sleep_for(50ms);  // the last answers
  std::lock_guard<std::mutex> lk(mu);
  std::ofstream f(out + ".tmp");
  f << "sent_ns,echo_ns,back_ns\n";
  for (const auto& p : pings) {
    if (p.sent != 0) f << p.sent << "," << p.echo << "," << p.back << "\n";
  }
  f.close();
  fs::rename(out + ".tmp", out);
  return 0;
}

struct ScriptResult {
  int rc = -1;
  std::string output;
};

// Runs deploy/netns-testbed.sh ARGS (bounded: killed by PID after 30 s).
ScriptResult run_script(const std::string& script, const std::vector<std::string>& args, const std::string& log) {
  ScriptResult r;
  std::vector<std::string> a = {script};
  a.insert(a.end(), args.begin(), args.end());
  Child c = spawn(a, log);
  int st = 0;
  const std::int64_t end = mono_ns() + teleop::core::s_to_ns(30.0);
  for (;;) {
    if (waitpid(c.pid, &st, WNOHANG) == c.pid) {
      c.pid = -1;
      r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      break;
    }
    if (mono_ns() > end) break;  // ~Child ends it
    std::this_thread::sleep_for(5ms);
  }
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  while (!r.output.empty() && r.output.back() == '\n') r.output.pop_back();
  return r;
}

// The testbed of the link pass; `down` however the pass ends.
struct TestbedGuard {
  std::string script, name, log;
  bool up = false;
  ~TestbedGuard() {
    if (!up) return;
    const ScriptResult r = run_script(script, {"down", name}, log);
    if (r.rc != 0) std::fprintf(stderr, "bench-netem: netns-testbed.sh down %s failed: %s\n", name.c_str(), r.output.c_str());
  }
};

// deploy/netns-testbed.sh next to the build tree (build*/bin/bench-netem -> ../../deploy).
std::string find_testbed_script(const std::string& bin_dir) {
  fs::path p = fs::path(bin_dir);
  for (int i = 0; i < 4 && !p.empty(); ++i, p = p.parent_path()) {
    const fs::path c = p / "deploy" / "netns-testbed.sh";
    if (fs::exists(c)) return c.string();
  }
  return "";
}

struct LinkPhase {
  std::string label;
  bool link = false;         // emulator (true) or kernel bridge
  std::string m2s;           // emulator's m2s words ("" = perfect wire)
  double delay_ms = 0;
  std::int64_t t0 = 0, t1 = 0;  // measured window (send stamps)
  std::size_t sent = 0;
  std::vector<double> rtt_us, fwd_us;
  Pct late_us;  // emulator m2s release lateness (netem.json)
};

struct LinkResult {
  std::vector<LinkPhase> phases;
  Pct rtt_link, rtt_bridge, fwd_link, fwd_bridge, late_link;
  std::size_t sent_link = 0, sent_bridge = 0;
};

struct LinkBench {
  Bench& B;
  std::string script, self;
  double phase_s = 1.5;
  std::atomic<bool>* stop = nullptr;

  void check_stop() const {
    if (stop && stop->load()) throw std::runtime_error("interrupted");
  }
  void sleep_s(double s) const {
    const std::int64_t end = mono_ns() + teleop::core::s_to_ns(s);
    while (mono_ns() < end) {
      check_stop();
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(10'000'000, std::max<std::int64_t>(0, end - mono_ns()))));
    }
  }
  void script_or_throw(const std::vector<std::string>& args, const std::string& tag) const {
    const ScriptResult r = run_script(script, args, B.tmp + "/testbed_" + tag + ".log");
    if (r.rc != 0) throw std::runtime_error("netns-testbed.sh " + args.at(0) + " failed (exit " + std::to_string(r.rc) + "): " + r.output);
  }

  // false (with `skip` saying why) when the testbed cannot be made here: as root, only when the
  // kernel refuses network namespaces (or iproute2 is missing).
  bool run(const std::string& name, LinkResult& res, std::string& skip) {
    TestbedGuard tb{script, name, B.tmp + "/testbed_down.log"};
    {
      const ScriptResult r = run_script(script, {"up", name}, B.tmp + "/testbed_up.log");
      if (r.rc != 0) {
        skip = "netns-testbed.sh up " + name + " failed (exit " + std::to_string(r.rc) + "): " + r.output;
        return false;
      }
      tb.up = true;
    }
    const std::string ns_m = name + "-m", ns_e = name + "-e", ns_s = name + "-s";
    const std::string cfgp = B.tmp + "/link.yaml";
    std::ofstream(cfgp) << config_yaml(B.session + 2, "", "", 10, true);
    script_or_throw({"bridge", name}, "bridge0");
    bool bridged = true;

    res.phases = {{"bridge", false, "", 0}, {"link 0ms", true, "", 0}, {"bridge", false, "", 0}, {"link 0ms", true, "", 0},
                  {"link m2s 10ms", true, "delay 10ms", 10}, {"link m2s 100ms", true, "delay 100ms", 100}};
    double planned_s = 20.0;
    for (const auto& p : res.phases) planned_s += phase_s + 1.0 + p.delay_ms * 1e-3;
    const std::string parent = std::to_string(getpid()), rtf = B.rt ? "--rt" : "--no-rt";
    const std::string pings_csv = B.tmp + "/link_pings.csv";
    Child echo = spawn({self, "--role", "echo", "--config", cfgp, "--parent", parent, rtf}, B.tmp + "/link_echo.log", ns_s);
    std::ostringstream dur;
    dur << planned_s;
    Child pinger = spawn({self, "--role", "pinger", "--config", cfgp, "--parent", parent, rtf, "--ping-out", pings_csv,
                          "--ping-duration", dur.str()},
                         B.tmp + "/link_pinger.log", ns_m);
    // Discovery over the bridge, then answers: both participants are matched.
    const std::int64_t ready_by = mono_ns() + teleop::core::s_to_ns(15.0);
    while (!fs::exists(pings_csv + ".ready")) {
      if (mono_ns() > ready_by) throw std::runtime_error("link pass: no echo over the bridge within 15 s (logs in " + B.tmp + ")");
      sleep_s(0.01);
    }
    Child emu;
    int emu_count = 0;
    std::string emu_out;
    auto stop_emulator = [&](LinkPhase* p) {
      if (emu.pid <= 0) return;
      emu.stop();
      const json nj = read_json(emu_out + "/netem.json");
      if (p && nj.is_object() && nj["m2s"]["release_late_us"]["p99"].is_number()) {
        const auto& l = nj["m2s"]["release_late_us"];
        p->late_us.p50 = l["p50"].get<double>();
        p->late_us.p99 = l["p99"].get<double>();
        p->late_us.max = l["max"].get<double>();
        p->late_us.n = l["n"].get<std::size_t>();
      }
    };
    LinkPhase* running = nullptr;  // the phase whose emulator runs
    for (auto& p : res.phases) {
      check_stop();
      if (emu.pid > 0) stop_emulator(running);  // every link phase gets its own emulator (and netem.json)
      running = nullptr;
      if (p.link) {
        if (bridged) script_or_throw({"unbridge", name}, "unbridge" + std::to_string(emu_count));
        bridged = false;
        emu_out = B.tmp + "/link_emu" + std::to_string(emu_count++);
        fs::create_directories(emu_out);
        std::ostringstream spin, bound;
        spin << B.spin_us;
        bound << phase_s + p.delay_ms * 1e-3 + 15.0;  // never outlives the pass by much
        std::vector<std::string> a = {B.bin_dir + "/teleop-netem", "--link", "m0,s0", "--out", emu_out, "--spin-us",
                                      spin.str(), "--duration", bound.str(), "--cpu-latency-us",
                                      std::to_string(B.cpu_latency_us)};
        if (!p.m2s.empty()) a.insert(a.end(), {"--netem-m2s", p.m2s});
        if (B.link_busy_poll) a.emplace_back("--busy-poll");
        emu = spawn(a, emu_out + ".log", ns_e);
        running = &p;
        // Forwarding once it logged its interfaces (both sockets open).
        const std::int64_t by = mono_ns() + teleop::core::s_to_ns(5.0);
        for (;;) {
          std::ifstream in(emu_out + ".log");
          std::stringstream ss;
          ss << in.rdbuf();
          if (ss.str().find("netem link:") != std::string::npos) break;
          int st = 0;
          if (waitpid(emu.pid, &st, WNOHANG) == emu.pid) {
            emu.pid = -1;
            throw std::runtime_error("link pass: teleop-netem --link exited at start: " + ss.str());
          }
          if (mono_ns() > by) throw std::runtime_error("link pass: teleop-netem --link not forwarding within 5 s (" + emu_out + ".log)");
          sleep_s(0.005);
        }
      } else if (!bridged) {
        script_or_throw({"bridge", name}, "bridge" + std::to_string(emu_count));
        bridged = true;
      }
      // With --link-busy-poll the emulator keeps one CPU awake, which speeds every wake-up on the
      // host (a halted vCPU is slow to wake); the bridge phases then get the same SCHED_OTHER
      // spinner, so that the baseline is not handicapped by idle CPUs.
      std::atomic<bool> spin_stop{false};
      std::thread spinner;
      if (!p.link && B.link_busy_poll) {
        spinner = std::thread([&spin_stop] {
          sched_param sp{};
          (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
          while (!spin_stop.load(std::memory_order_relaxed)) teleop::core::cpu_relax();
        });
      }
      sleep_s(0.15 + p.delay_ms * 1e-3);  // settle: pings sent before the switch are back or lost
      p.t0 = mono_ns();
      sleep_s(phase_s);
      p.t1 = mono_ns();
      spin_stop = true;
      if (spinner.joinable()) spinner.join();
      sleep_s(0.03 + p.delay_ms * 1e-3);  // the window's last pings come back
    }
    stop_emulator(running);
    pinger.stop(10000ms);
    echo.stop();

    std::ifstream in(pings_csv);
    if (!in) throw std::runtime_error("link pass: the pinger wrote no " + pings_csv + " (log " + B.tmp + "/link_pinger.log)");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      long long sent = 0, echo_t = 0, back = 0;
      if (std::sscanf(line.c_str(), "%lld,%lld,%lld", &sent, &echo_t, &back) != 3) continue;
      for (auto& p : res.phases) {
        if (sent < p.t0 || sent > p.t1) continue;
        ++p.sent;
        if (back > 0) {
          p.rtt_us.push_back(static_cast<double>(back - sent) * 1e-3);
          p.fwd_us.push_back(static_cast<double>(echo_t - sent) * 1e-3);
        }
      }
    }
    std::vector<double> rl, rb, fl, fb;
    res.late_link = Pct{0, 0, 0, 0, 0};
    for (const auto& p : res.phases) {
      if (p.delay_ms != 0) continue;
      auto& r = p.link ? rl : rb;
      auto& f = p.link ? fl : fb;
      r.insert(r.end(), p.rtt_us.begin(), p.rtt_us.end());
      f.insert(f.end(), p.fwd_us.begin(), p.fwd_us.end());
      (p.link ? res.sent_link : res.sent_bridge) += p.sent;
      if (p.link) {
        res.late_link.p50 = std::max(res.late_link.p50, p.late_us.p50);
        res.late_link.p99 = std::max(res.late_link.p99, p.late_us.p99);
        res.late_link.max = std::max(res.late_link.max, p.late_us.max);
        res.late_link.n += p.late_us.n;
      }
    }
    res.rtt_link = pct(rl);
    res.rtt_bridge = pct(rb);
    res.fwd_link = pct(fl);
    res.fwd_bridge = pct(fb);
    return true;
  }
};

// The passes' sending and holding time as planned (the phases of LinkBench::run: 4 at 0 ms, 10 and
// 100 ms, each settling 0.18 s + twice its delay); link_s 0 = no link pass.
double planned_s(const Bench& B, const std::vector<double>& delays_ms, double link_s) {
  double s = 0;
  for (const double d : delays_ms) s += 2.0 * (DelayPlan(B, d).warm_s + B.seconds + d * 1e-3);  // relay, inline
  s += 3.0 * (kRttWarmS + B.rtt_seconds);                                                      // the paths in turn
  if (link_s > 0) s += 6.0 * (link_s + 0.18) + 2.0 * (0.010 + 0.100);
  return s;
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ',')) v.push_back(std::stod(t));
  return v;
}


struct Targets {
  double err_p99_us = 100.0;     // issue 3 (relay) and issue 10 (inline): delay error p99
  double relay_rtt_ratio = 1.5;  // issue 3: relay round trip at 0 ms / direct, p50
  double link_rtt_ratio = 1.5;   // issue 3: link round trip at 0 ms / kernel bridge, p50
  double inline_rtt_ratio = 1.1; // issue 10: inline round trip at 0 ms / direct, p50
};

std::string ms_key(double delay_ms) { return std::to_string(static_cast<long>(delay_ms)) + "ms"; }

// One table of delay errors, a row per delay, and its keys `<err_key>Dms_{min,p50,p99,max}_us` and
// `_received`; with `late_key` the emulator's release lateness p99 too (a column and
// `<late_key>Dms_p99_us`); with `target` each p99 against the error target.
struct DelayTable {
  std::string err_key;
  std::string late_key;  // "" = no lateness column
  bool target = true;
};

// Errors above `limit_us`, and the longest run of consecutive ones: a host stall of S ms makes
// about min(S, D) samples of a 1 kHz stream at delay D late one after the other (the ones in flight
// when it began), so a run as long as the count says one stall decided the p99.
struct OverLimit {
  std::size_t n = 0, longest_run = 0;
};
OverLimit over_limit(const std::vector<double>& err, double limit_us) {
  OverLimit o;
  std::size_t run = 0;
  for (const double e : err) {
    run = e > limit_us ? run + 1 : 0;
    if (run > 0) ++o.n;
    o.longest_run = std::max(o.longest_run, run);
  }
  return o;
}

void report_delays(const std::vector<DelayResult>& res, const DelayTable& t, const Targets& tg, tb::Verdict& v) {
  const bool late = !t.late_key.empty();
  std::vector<tb::Column> cols = {{"n", 8, 0},           {"err_min_us", 10}, {"err_p50_us", 10}, {"err_p99_us", 10},
                                  {"err_max_us", 10},    {"n_over", 7, 0},   {"over_run", 8, 0}};
  if (late) cols.push_back({"late_p99_us", 12});
  const tb::Table table("delay_ms", 10, cols);
  std::printf("n_over: errors above %g us, over_run: the longest run of consecutive ones (one host stall)\n",
              tg.err_p99_us);
  table.header();
  for (const auto& r : res) {
    const OverLimit o = over_limit(r.err, tg.err_p99_us);
    char label[32];
    std::snprintf(label, sizeof label, "%g", r.delay_ms);
    const double n = static_cast<double>(r.err_us.n), no = static_cast<double>(o.n),
                 nr = static_cast<double>(o.longest_run);
    if (late) {
      table.row(label, {n, r.err_us.min, r.err_us.p50, r.err_us.p99, r.err_us.max, no, nr, r.late_us.p99});
    } else {
      table.row(label, {n, r.err_us.min, r.err_us.p50, r.err_us.p99, r.err_us.max, no, nr});
    }
    const std::string k = t.err_key + ms_key(r.delay_ms) + "_";
    v.project[k + "over_target"] = o.n;
    v.project[k + "over_target_longest_run"] = o.longest_run;
    v.project[k + "min_us"] = r.err_us.min;
    v.project[k + "p50_us"] = r.err_us.p50;
    v.project[k + "p99_us"] = r.err_us.p99;
    v.project[k + "max_us"] = r.err_us.max;
    v.project[k + "received"] = r.err_us.n;
    if (late) v.project[t.late_key + ms_key(r.delay_ms) + "_p99_us"] = r.late_us.p99;
    if (t.target) v.target(k + "p99_us", r.err_us.p99, tb::Cmp::AtMost, tg.err_p99_us);
  }
}

// The zero-delay paths' table: a row per path, its round trip and its one-way leg ("there").
tb::Table path_table(const std::string& label) {
  return {label, -22,
          {{"n", 8, 0}, {"rtt_p50_us", 10}, {"rtt_p99_us", 10}, {"rtt_max_us", 10}, {"there_p50_us", 14},
           {"there_p99_us", 14}}};
}
void path_row(const tb::Table& t, const std::string& label, const Pct& rtt, const Pct& fwd) {
  t.row(label, {static_cast<double>(rtt.n), rtt.p50, rtt.p99, rtt.max, fwd.p50, fwd.p99});
}

// A path's zero-delay round trip against its baseline (`base`: direct, bridge): the ratio line, the
// target on the p50 ratio, and the path's keys rtt_<path>_0ms_{p50,p99,max}_us, rtt_<path>_0ms_n,
// one_way_<path>_0ms_{p50,p99}_us.
void report_rtt(const std::string& path, const std::string& base, const Pct& rtt, const Pct& fwd, double base_p50,
                double base_p99, double target, tb::Verdict& v) {
  const std::string k = "rtt_" + path + "_0ms_";
  const double r50 = v.ratio(k + "p50_project_over_" + base, rtt.p50, base_p50);
  const double r99 = v.ratio(k + "p99_project_over_" + base, rtt.p99, base_p99);
  std::printf("ratio %s/%s: rtt p50 %.2f, p99 %.2f (p99 for information)\n", path.c_str(), base.c_str(), r50, r99);
  v.target(k + "p50_project_over_" + base, r50, tb::Cmp::AtMost, target);
  v.project[k + "p50_us"] = rtt.p50;
  v.project[k + "p99_us"] = rtt.p99;
  v.project[k + "max_us"] = rtt.max;
  v.project[k + "n"] = rtt.n;
  v.project["one_way_" + path + "_0ms_p50_us"] = fwd.p50;
  v.project["one_way_" + path + "_0ms_p99_us"] = fwd.p99;
}

// The relay passes: delay error per delay (absolute target) and the zero-delay round trip against
// the direct one (ratio target).
void report_relay(const std::vector<DelayResult>& res, const RttResult& rr, const Bench& B, const Targets& tg,
                  tb::Verdict& v) {
  std::printf("error = arrival - sender stamp - delay (release lateness + the hop out of the relay%s)\n",
              B.hop_comp ? ", less its estimate" : "");
  report_delays(res, {"err_", "release_late_", true}, tg, v);
  std::printf("zero delay, interleaved pings (one per ms, the paths relay / direct / inline in turn):\n");
  const tb::Table paths = path_table("path");
  paths.header();
  path_row(paths, "relay (delay 0ms)", rr.rtt_relay, rr.fwd_relay);
  if (!B.skip_baseline) path_row(paths, "direct (baseline)", rr.rtt_direct, rr.fwd_direct);
  std::printf("time inside the relay at 0 ms (arrival -> written, m2s): p50 %.1f us, p99 %.1f us\n",
              rr.relay_inside_p50_us, rr.relay_inside_p99_us);
  // What one direct DDS hop jitters in the same run: the floor under any relay's delay error.
  const double hop_spread = rr.fwd_direct.p99 - rr.fwd_direct.min;
  if (!B.skip_baseline) std::printf("direct one-way hop spread (p99 - min) in this run: %.1f us\n", hop_spread);
  report_rtt("relay", "direct", rr.rtt_relay, rr.fwd_relay, rr.rtt_direct.p50, rr.rtt_direct.p99, tg.relay_rtt_ratio, v);
  v.project["relay_inside_0ms_p50_us"] = rr.relay_inside_p50_us;
  v.project["relay_inside_0ms_p99_us"] = rr.relay_inside_p99_us;
  if (B.skip_baseline) {
    v.baseline_missing("direct DDS round trip", "skipped (--skip-baseline)");
    return;
  }
  if (rr.rtt_direct.n == 0) v.baseline_missing("direct DDS round trip", "no direct ping came back");
  v.baseline["rtt_direct_p50_us"] = rr.rtt_direct.p50;
  v.baseline["rtt_direct_p99_us"] = rr.rtt_direct.p99;
  v.baseline["rtt_direct_max_us"] = rr.rtt_direct.max;
  v.baseline["one_way_direct_min_us"] = rr.fwd_direct.min;
  v.baseline["one_way_direct_p50_us"] = rr.fwd_direct.p50;
  v.baseline["one_way_direct_p99_us"] = rr.fwd_direct.p99;
  v.baseline["one_way_direct_spread_us"] = hop_spread;
  v.baseline["rtt_direct_n"] = rr.rtt_direct.n;
}

// The inline passes: delay error per delay at the consumer (absolute target) and the zero-delay
// round trip against the direct one, measured in the same seconds as the relay's (ratio target).
void report_inline(const std::vector<DelayResult>& res, const RttResult& rr, const Bench& B, const Targets& tg,
                   tb::Verdict& v) {
  std::printf("inline (network.mode: inline): error = release seen by the receiver's wait - sender stamp - delay\n");
  report_delays(res, {"err_inline_", "", true}, tg, v);
  for (const auto& r : res) {
    if (r.err_us.n == 0) v.project_failed("inline " + ms_key(r.delay_ms) + ": no sample came through (see --keep, sender.log)");
  }
  path_row(path_table("path"), "inline (delay 0ms)", rr.rtt_inline, rr.fwd_inline);
  report_rtt("inline", "direct", rr.rtt_inline, rr.fwd_inline, B.skip_baseline ? tb::kNotMeasured : rr.rtt_direct.p50,
             B.skip_baseline ? tb::kNotMeasured : rr.rtt_direct.p99, tg.inline_rtt_ratio, v);
}

// The link pass: round trip at 0 ms against the kernel bridge (ratio target), delay error at 10
// and 100 ms (information: the bridge's one-way p50 is subtracted, so it is not an absolute figure
// like the relay's).
void report_link(const LinkResult& lr, const std::string& testbed_script, double link_seconds, const Bench& B,
                 const Targets& tg, tb::Verdict& v) {
  std::printf("link mode on a netns testbed (%s), pings at 1 kHz from NAME-m to the echo in NAME-s, phases of %.1f s, "
              "the same participants throughout:\n",
              testbed_script.c_str(), link_seconds);
  const tb::Table phases("phase", -16,
                         {{"sent", 6, 0}, {"back", 6, 0}, {"rtt_p50_us", 10}, {"rtt_p99_us", 10}, {"rtt_max_us", 10},
                          {"there_p50_us", 12}, {"there_p99_us", 12}, {"late_p99_us", 12}});
  phases.header();
  for (const auto& p : lr.phases) {
    const Pct r = pct(p.rtt_us), f = pct(p.fwd_us);
    const double late = p.link ? p.late_us.p99 : tb::kNotMeasured;  // no emulator in a bridge phase: "-"
    phases.row(p.label, {static_cast<double>(p.sent), static_cast<double>(r.n), r.p50, r.p99, r.max, f.p50, f.p99, late});
  }
  const tb::Table paths = path_table("path (both phases)");
  paths.header();
  path_row(paths, "link (delay 0ms)", lr.rtt_link, lr.fwd_link);
  path_row(paths, "bridge (baseline)", lr.rtt_bridge, lr.fwd_bridge);
  std::printf("emulator release lateness at 0 ms (m2s, worst phase): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              lr.late_link.p50, lr.late_link.p99, lr.late_link.max);
  const double bridge50 = B.skip_baseline ? tb::kNotMeasured : lr.rtt_bridge.p50;
  const double bridge99 = B.skip_baseline ? tb::kNotMeasured : lr.rtt_bridge.p99;
  report_rtt("link", "bridge", lr.rtt_link, lr.fwd_link, bridge50, bridge99, tg.link_rtt_ratio, v);
  if (B.skip_baseline) {
    v.baseline_missing("kernel bridge round trip", "skipped (--skip-baseline)");
  } else if (lr.rtt_bridge.n == 0) {
    v.baseline_missing("kernel bridge round trip", "no ping came back over the bridge");
  }
  v.project["rtt_link_0ms_sent"] = lr.sent_link;
  v.project["link_release_late_0ms_p50_us"] = lr.late_link.p50;
  v.project["link_release_late_0ms_p99_us"] = lr.late_link.p99;
  v.project["link_release_late_0ms_max_us"] = lr.late_link.max;
  v.baseline["rtt_bridge_p50_us"] = lr.rtt_bridge.p50;
  v.baseline["rtt_bridge_p99_us"] = lr.rtt_bridge.p99;
  v.baseline["rtt_bridge_max_us"] = lr.rtt_bridge.max;
  v.baseline["rtt_bridge_n"] = lr.rtt_bridge.n;
  v.baseline["rtt_bridge_sent"] = lr.sent_bridge;
  v.baseline["one_way_bridge_p50_us"] = lr.fwd_bridge.p50;
  v.baseline["one_way_bridge_p99_us"] = lr.fwd_bridge.p99;
  // Delay accuracy through the link: one way (both namespaces read the same CLOCK_MONOTONIC),
  // less the bridge's one-way p50 (the DDS hop without an emulator) and the configured delay.
  std::printf("link delay error = (echo arrival - sender stamp) - delay - bridge one-way p50 (%.1f us):\n",
              lr.fwd_bridge.p50);
  std::vector<DelayResult> errs;
  for (const auto& p : lr.phases) {
    if (p.delay_ms == 0) continue;
    std::vector<double> e;
    e.reserve(p.fwd_us.size());
    for (double f : p.fwd_us) e.push_back(f - p.delay_ms * 1e3 - lr.fwd_bridge.p50);
    errs.push_back({p.delay_ms, pct(e), p.late_us, p.sent, e});
  }
  report_delays(errs, {"err_link_", "link_release_late_", false}, tg, v);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-netem: realized delay error of teleop-netem (1 kHz State stream) and its zero-delay round "
               "trip against direct DDS"};
  bool rt = true, keep = false;
  double seconds = Bench{}.seconds, rtt_seconds = -1, spin_us = teleop::emulator::RelayOptions{}.spin_us;
  std::string delays = "1,10,100,1000", role, config;
  bool no_hop_comp = false;
  int parent = 0;
  bool link = true;
  double link_seconds = 1.5, ping_duration = 60.0;
  bool link_busy_poll_flag = false;
  std::string testbed_script, ping_out;
  Targets tg;
  tb::CommonFlags flags;
  tb::CpuLatencyFlag cpu_latency_flag;
  app.add_option("--seconds", seconds,
                 "measured seconds per delay phase (1 kHz: 1000 samples a second; p99 = the worst 1 %, see "
                 "docs/benchmarks.md)")
      ->check(CLI::Range(0.1, 30.0));
  app.add_option("--rtt-seconds", rtt_seconds,
                 "measured seconds per path of the zero-delay round trip (the three paths take turns: 3 x this); "
                 "default: --seconds, at most 3")
      ->check(CLI::Range(0.1, 30.0));
  app.add_option("--delays", delays, "comma-separated delays in ms");
  app.add_option("--spin-us", spin_us, "teleop-netem --spin-us")->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--no-hop-compensation", no_hop_comp, "teleop-netem --no-hop-compensation");
  app.add_flag("--rt,!--no-rt", rt, "SCHED_FIFO in this process and the echo (when permitted)");
  app.add_flag("--keep", keep, "keep the scratch directory (relay traces, netem.json, logs)");
  app.add_flag("--link,!--no-link", link,
               "link pass: round trip through teleop-netem --link at 0 ms against the kernel bridge on a netns "
               "testbed (default on; needs root and network namespaces; --no-link drops it and its target)");
  app.add_flag("--link-busy-poll", link_busy_poll_flag, "teleop-netem --link ... --busy-poll in the link pass");
  app.add_option("--link-seconds", link_seconds, "measured seconds per link-pass phase")->check(CLI::Range(0.2, 30.0));
  app.add_option("--testbed-script", testbed_script, "deploy/netns-testbed.sh (default: found above the binary)");
  app.add_option("--target-err-p99-us", tg.err_p99_us, "target: delay error p99 at most this (us), every delay");
  app.add_option("--target-relay-rtt-ratio", tg.relay_rtt_ratio, "target: relay round trip at 0 ms / direct, p50");
  app.add_option("--target-link-rtt-ratio", tg.link_rtt_ratio, "target: link round trip at 0 ms / bridge, p50");
  app.add_option("--target-inline-rtt-ratio", tg.inline_rtt_ratio, "target: inline round trip at 0 ms / direct, p50");
  flags.add_to(app);
  cpu_latency_flag.add_to(app);
  app.add_option("--role", role, "internal: echo | pinger | sender")->group("");
  app.add_option("--ping-out", ping_out, "internal")->group("");
  app.add_option("--ping-duration", ping_duration, "internal")->group("");
  app.add_option("--config", config, "internal")->group("");
  app.add_option("--parent", parent, "internal")->group("");
  std::uint64_t seq_base_opt = 0, count_opt = 0;
  app.add_option("--seq-base", seq_base_opt, "internal")->group("");
  app.add_option("--count", count_opt, "internal")->group("");
  CLI11_PARSE(app, argc, argv);
  try {
    if (role == "echo") return run_echo(config, static_cast<pid_t>(parent), rt);
    if (role == "pinger") return run_pinger(config, static_cast<pid_t>(parent), rt, ping_out, ping_duration);
    if (role == "sender") return run_sender(config, static_cast<pid_t>(parent), rt, seq_base_opt, count_opt);

    const std::string self = fs::read_symlink("/proc/self/exe").string();
    Bench B;
    B.bin_dir = fs::path(self).parent_path().string();
    B.seconds = seconds;
    B.rtt_seconds = rtt_seconds > 0 ? rtt_seconds : std::min(seconds, Bench{}.rtt_seconds);
    B.spin_us = spin_us;
    B.rt = rt;
    B.hop_comp = !no_hop_comp;
    B.cpu_latency_us = cpu_latency_flag.us;
    B.link_busy_poll = link_busy_poll_flag;
    B.skip_baseline = flags.skip_baseline;
    ScratchDir scratch;
    scratch.keep = keep;
    B.tmp = scratch.path;
    std::random_device rd;
    B.session = ((static_cast<std::uint64_t>(rd()) << 20) ^ static_cast<std::uint64_t>(getpid())) | 1u;
    B.cfg = teleop::setup::load_experiment(B.write_config("session", "delay 0ms", "delay 0ms", 10), {});
    const std::vector<double> ds = parse_list(delays);
    for (double d : ds) {
      if (!(d > 0 && d <= 5000)) throw std::runtime_error("--delays: each delay must be in (0, 5000] ms");
    }

    const std::string policy = apply_rt(rt);
    const teleop::core::CpuLatencyRequest cpu_latency = cpu_latency_flag.hold();  // this run's, all passes alike
    StateBus bus(B.cfg);
    auto& pp = bus.pp;
    auto& topic = bus.topic;
    const auto& qos = bus.qos;

    tb::Verdict v("netem", flags);
    std::uint64_t base = 1'000'000;
    const std::int64_t t_start = mono_ns();
    std::printf("bench-netem: teleop-netem relay on localhost, State at 1 kHz, %.1f s per delay phase, %.1f s per "
                "zero-delay path, spin %.0f us, %s, %s, hop compensation %s\n",
                B.seconds, B.rtt_seconds, spin_us, policy.c_str(), cpu_latency.describe().c_str(),
                B.hop_comp ? "on" : "off");
    std::printf("planned: %.0f s of samples (+ about 1 s a phase to start its processes)\n",
                planned_s(B, ds, link && geteuid() == 0 ? link_seconds : 0.0));
    {
      // One phase a delay, each with its own range of sequence numbers.
      auto per_delay = [&](const auto& phase) {
        std::vector<DelayResult> out;
        for (double d : ds) {
          out.push_back(phase(d, base));
          base += 1'000'000;
        }
        return out;
      };
      const std::vector<DelayResult> res =
          per_delay([&](double d, std::uint64_t b) { return run_delay_phase(B, pp, topic, qos, d, b); });
      const std::vector<DelayResult> inl =
          per_delay([&](double d, std::uint64_t b) { return run_inline_delay_phase(B, pp, topic, qos, d, b, self); });
      const RttResult rr = run_rtt_phase(B, pp, topic, qos, base, self);
      base += 1'000'000;
      report_relay(res, rr, B, tg, v);
      report_inline(inl, rr, B, tg, v);
    }
    // Link pass (after the relay passes, which it does not touch: its processes are children in
    // the testbed's namespaces). Not run (not root, no script): its target is not measured, and
    // counts as missed; --no-link drops the pass and its target.
    std::string link_skip;
    if (!link) {
      link_skip = "--no-link";
    } else if (geteuid() != 0) {
      link_skip = "not root (network namespaces and AF_PACKET need root)";
    } else {
      if (testbed_script.empty()) testbed_script = find_testbed_script(B.bin_dir);
      if (testbed_script.empty() || !fs::exists(testbed_script)) {
        link_skip = "deploy/netns-testbed.sh not found (give --testbed-script)";
      }
    }
    LinkResult lr;
    std::string link_error;  // the pass failed: reported, the relay results still printed, exit 1
    if (link_skip.empty()) {
      LinkBench L{B, testbed_script, self, link_seconds, &teleop::core::install_stop_signals()};
      try {
        if (!L.run("bn" + std::to_string(getpid() % 1000000000), lr, link_skip)) link_error = link_skip;
      } catch (const std::exception& e) {
        link_error = e.what();
      }
    }
    if (!link_error.empty()) {
      std::printf("link pass FAILED: %s\n", link_error.c_str());
      v.project_failed("link pass: " + link_error);
      scratch.keep = true;  // its logs say why
    } else if (!link_skip.empty()) {
      std::printf("link pass not run: %s\n", link_skip.c_str());
      v.project["link_skipped"] = link_skip;
      if (link) v.target("rtt_link_0ms_p50_project_over_bridge", tb::kNotMeasured, tb::Cmp::AtMost, tg.link_rtt_ratio);
    } else {
      report_link(lr, testbed_script, link_seconds, B, tg, v);
    }
    const double bench_s = teleop::core::ns_to_s(mono_ns() - t_start);
    std::printf("bench-netem: %.0f s in all\n", bench_s);
    v.project["bench_s"] = bench_s;
    v.project["seconds_per_delay_phase"] = B.seconds;
    v.project["seconds_per_rtt_path"] = B.rtt_seconds;
    v.project["spin_us"] = spin_us;
    v.project["policy"] = policy;
    v.project["cpu_latency"] = cpu_latency.describe();
    v.project["hop_compensation"] = B.hop_comp;
    return v.finish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-netem: %s\n", e.what());
    return 1;
  }
}
