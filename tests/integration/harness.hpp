#pragma once
// Runs the project's executables as a user would and reads what they wrote; tells a live run's
// faults caused by host stalls from the rest (audit_faults, live_run_ok); the delay bounds shared
// by the emulator tests (one_way_bound, rtt_bound).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../unit/capability.hpp"
#include "../unit/temp_dir.hpp"
#include "teleop/core/error.hpp"
#include "teleop/runner/process.hpp"

extern char** environ;

namespace harness {

inline std::string bin(const std::string& name) { return std::string(TELEOP_BIN_DIR) + "/" + name; }
inline std::string src(const std::string& rel) { return std::string(TELEOP_SOURCE_DIR) + "/" + rel; }

struct Result {
  int exit_code = -1;
  std::string output;  ///< stdout + stderr
};

/// A fresh directory under /tmp, removed by the destructor (the unit tests' helper).
using TempDir = teleop::test_support::TempDir;

/// Starts argv (argv[0] a path) with its output in out_file, in network namespace `netns` when
/// given; -1 when it cannot start.
inline pid_t start(const std::vector<std::string>& argv_s, const std::string& out_file, const std::string& netns = "") {
  try {
    return teleop::runner::spawn_process(argv_s.at(0), {argv_s.begin() + 1, argv_s.end()}, out_file, netns);
  } catch (const teleop::core::ConfigError&) {
    return -1;
  }
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Waits for pid up to timeout; kills it (by PID) if it overruns. Returns the exit code or 128+sig.
inline int wait_for(pid_t pid, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int st = 0;
    const pid_t r = waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      return -9;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

inline Result run(const std::vector<std::string>& argv, double timeout_s = 120) {
  char tmpl[] = "/tmp/teleop-out-XXXXXX";
  const int fd = mkstemp(tmpl);
  close(fd);
  Result r;
  const pid_t pid = start(argv, tmpl);
  r.exit_code = pid < 0 ? -1 : wait_for(pid, timeout_s);
  r.output = slurp(tmpl);
  unlink(tmpl);
  return r;
}

inline nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) return nlohmann::json();
  return nlohmann::json::parse(in, nullptr, false);
}

// ------------------------------------------------------------------ node CSV logs

/// A node's CSV log (t_s, t_mono_s, state, ...) as numbers; lines that do not parse are counted.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  bool ends_with_newline = true;  ///< false: an unterminated last line (not parsed)
  std::size_t bad_lines = 0;      ///< complete lines that did not parse into header.size() numbers
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
};

inline Csv read_csv(const std::string& path) {
  Csv c;
  const std::string text = slurp(path);
  c.ends_with_newline = text.empty() || text.back() == '\n';
  std::size_t pos = 0;
  bool first = true;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;  // unterminated last line
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    std::vector<std::string> f;
    std::size_t s = 0;
    for (;;) {
      const std::size_t comma = line.find(',', s);
      f.push_back(line.substr(s, comma == std::string::npos ? std::string::npos : comma - s));
      if (comma == std::string::npos) break;
      s = comma + 1;
    }
    if (first) {
      c.header = f;
      first = false;
      continue;
    }
    std::vector<double> row;
    bool ok = f.size() == c.header.size();
    for (const auto& v : f) {
      char* end = nullptr;
      row.push_back(std::strtod(v.c_str(), &end));
      if (v.empty() || end != v.c_str() + v.size()) ok = false;
    }
    if (ok) c.rows.push_back(std::move(row)); else ++c.bad_lines;
  }
  return c;
}

// ------------------------------------------------------------------ host stalls vs faults
//
// The shared 2-core test VM stops all of its processes for 20-100 ms every few seconds (the host
// schedules it out). A live run's deadline/staleness/liveliness watchdog then trips, correctly:
// no sample arrived within its bound. Such a fault is a measurement of the host, not of the code
// under test, and the loops measure it themselves: the nodes run SCHED_FIFO at 1 kHz, so on a
// working host consecutive cycles (t_mono_s in the CSV) are a period apart, and a gap of many
// periods means the host did not run the process at all (the run's own load, SCHED_OTHER, cannot
// preempt a SCHED_FIFO loop).

/// One gap in a node's cycle times: the loop did not run from from_mono_s to to_mono_s.
struct Stall {
  std::string node;
  double from_mono_s = 0, to_mono_s = 0;
  double ms() const { return (to_mono_s - from_mono_s) * 1e3; }
};

/// The gaps longer than min_gap_ms between consecutive cycles of a node's CSV log.
inline std::vector<Stall> loop_stalls(const Csv& c, const std::string& node, double min_gap_ms) {
  std::vector<Stall> out;
  const int tm = c.col("t_mono_s");
  if (tm < 0) return out;
  for (std::size_t i = 1; i < c.rows.size(); ++i) {
    const double a = c.rows[i - 1][static_cast<std::size_t>(tm)], b = c.rows[i][static_cast<std::size_t>(tm)];
    if ((b - a) * 1e3 > min_gap_ms) out.push_back({node, a, b});
  }
  return out;
}

/// Every fault of a live run, sorted into those a measured host stall explains and the rest.
struct FaultAudit {
  std::vector<std::string> explained;    ///< one line each: the fault and the stall behind it
  std::vector<std::string> unexplained;  ///< one line each: the fault and why no stall explains it
  std::vector<std::string> expected;     ///< faults the test caused on purpose (audit_faults' `expected`)
  std::size_t faults() const { return explained.size() + unexplained.size() + expected.size(); }
  bool all_explained() const { return unexplained.empty(); }
  std::string text() const {
    std::string s;
    for (const auto& e : explained) s += "  explained:   " + e + "\n";
    for (const auto& e : unexplained) s += "  UNEXPLAINED: " + e + "\n";
    for (const auto& e : expected) s += "  expected:    " + e + "\n";
    return s;
  }
};

/// The watchdog trips that a stall of the host can cause: no (valid) sample within a bound.
inline bool is_timing_trip(const std::string& cause) {
  for (const char* k : {"stale_timeout", "deadline_missed", "liveliness_lost", "remote_stale"}) {
    if (cause.find(k) != std::string::npos) return true;
  }
  return false;
}

/// Reads run_dir/{master,slave}.{json,csv} and config.yaml (as `teleop run` writes them). A fault is
/// explained when (1) its cause is a timing trip (is_timing_trip) and (2) a loop of the run (this
/// node's or its peer's: a stalled sender starves the receiver) stalled for at least half the trip's
/// own bound (deadline_ms for deadline_missed, lease_ms for liveliness_lost, else the node's
/// stale_timeout_ms) within the B before the trip. B = the largest of the node's stale_timeout_ms and the
/// DDS deadline_ms and lease_ms of config.yaml: each trip means nothing valid arrived for its own
/// bound, so the window [t - B, t] holds the silence whatever tripped. Half the own bound: what stops a
/// SCHED_FIFO loop for that long stops the rest of the VM with it (the receive threads, the emulator),
/// and their share of the stall is not in the loop's log; a trip with no such stall (a lost link, a
/// dead peer, a device fault, an e-stop, a scheme event) stays unexplained.
/// Faults whose cause contains one of `expected` (what the test itself did: "stop signal" for a
/// SIGINT) are listed as expected, not judged.
inline FaultAudit audit_faults(const std::string& run_dir, const std::vector<std::string>& expected = {}) {
  FaultAudit a;
  double deadline_ms = 20, lease_ms = 50;
  std::map<std::string, double> stale_ms = {{"master", 50}, {"slave", 50}};
  try {
    const YAML::Node cfg = YAML::LoadFile(run_dir + "/config.yaml");
    if (cfg["dds"]["deadline_ms"]) deadline_ms = cfg["dds"]["deadline_ms"].as<double>();
    if (cfg["dds"]["lease_ms"]) lease_ms = cfg["dds"]["lease_ms"].as<double>();
    for (auto& [node, v] : stale_ms) {
      if (cfg[node]["stale_timeout_ms"]) v = cfg[node]["stale_timeout_ms"].as<double>();
    }
  } catch (const YAML::Exception& e) {
    a.unexplained.push_back(run_dir + "/config.yaml unreadable: " + e.what());
    return a;
  }
  std::map<std::string, Csv> csv;
  std::vector<Stall> stalls;
  for (const char* n : {"master", "slave"}) {
    csv[n] = read_csv(run_dir + "/" + n + ".csv");
    // 5 periods at 1 kHz: far above a SCHED_FIFO loop's own jitter (tens of us), far below any bound.
    const auto s = loop_stalls(csv[n], n, 5.0);
    stalls.insert(stalls.end(), s.begin(), s.end());
  }
  for (const char* n : {"master", "slave"}) {
    const nlohmann::json j = read_json(run_dir + "/" + n + ".json");
    if (!j.is_object() || !j["faults"].is_array()) {
      a.unexplained.push_back(std::string(n) + ".json missing or without faults[]");
      continue;
    }
    const Csv& c = csv[n];
    const int ts = c.col("t_s"), tm = c.col("t_mono_s");
    for (const auto& f : j["faults"]) {
      const double t_s = f.value("t_s", -1.0);
      const std::string cause = f.value("cause", std::string("?"));
      char head[96];
      std::snprintf(head, sizeof head, "%s t=%.3f s ", n, t_s);
      const std::string what = head + cause;
      if (std::any_of(expected.begin(), expected.end(), [&](const std::string& e) { return cause.find(e) != std::string::npos; })) {
        a.expected.push_back(what);
        continue;
      }
      if (!is_timing_trip(cause)) {
        a.unexplained.push_back(what + " (not a timing trip)");
        continue;
      }
      // The trip's CLOCK_MONOTONIC time: the logged cycle at (or just after) its t_s.
      double t_mono = -1;
      for (const auto& r : c.rows) {
        if (ts >= 0 && tm >= 0 && r[static_cast<std::size_t>(ts)] >= t_s - 1e-6) {
          t_mono = r[static_cast<std::size_t>(tm)];
          break;
        }
      }
      if (t_mono < 0) {
        a.unexplained.push_back(what + " (no logged cycle at that time)");
        continue;
      }
      const double bound_ms = std::max({stale_ms[n], deadline_ms, lease_ms});
      // The trip's own bound: a deadline trip needs only deadline_ms of silence, not the largest.
      const double own_ms = cause.find("deadline_missed") != std::string::npos ? deadline_ms
                            : cause.find("liveliness_lost") != std::string::npos ? lease_ms
                                                                                 : stale_ms[n];
      const Stall* best = nullptr;
      for (const auto& st : stalls) {
        // Overlaps [t - B, t] (+ 5 ms: the trip is acted on in the first cycle after the stall).
        const bool in_window = st.to_mono_s >= t_mono - bound_ms * 1e-3 && st.from_mono_s <= t_mono + 0.005;
        if (in_window && (best == nullptr || st.ms() > best->ms())) best = &st;
      }
      char tail[160];
      if (best != nullptr && best->ms() >= own_ms / 2) {
        std::snprintf(tail, sizeof tail, ": %s loop stalled %.1f ms, from %.1f to %+.1f ms of the trip (bound %.0f ms)",
                      best->node.c_str(), best->ms(), (best->from_mono_s - t_mono) * 1e3,
                      (best->to_mono_s - t_mono) * 1e3, own_ms);
        a.explained.push_back(what + tail);
      } else {
        std::snprintf(tail, sizeof tail, ": longest loop stall in the %.0f ms before it %.1f ms, below half its %.0f ms bound",
                      bound_ms, best ? best->ms() : 0.0, own_ms);
        a.unexplained.push_back(what + tail);
      }
    }
  }
  return a;
}

/// Whether a live `teleop run` must also have judged the experiment stable.
enum class Stability { Required, NotJudged };

/// A live run the test can read: metrics.json written, no process failed (no FAILED), and exit 0,
/// or exit 1 only because of faults that audit_faults() explains by host stalls (those are printed
/// as "[ stalled  ]", not failed) or, with Stability::NotJudged, because the experiment's own
/// stability judgement said no.
inline ::testing::AssertionResult live_run_ok(const Result& r, const std::string& run_dir,
                                              Stability stability = Stability::Required) {
  const nlohmann::json m = read_json(run_dir + "/metrics.json");
  if (std::filesystem::exists(run_dir + "/FAILED") || !m.is_object() || (r.exit_code != 0 && r.exit_code != 1)) {
    return ::testing::AssertionFailure() << "exit " << r.exit_code << (m.is_object() ? "" : ", no metrics.json") << "\n"
                                         << r.output << "\n" << slurp(run_dir + "/FAILED");
  }
  if (r.exit_code == 0) return ::testing::AssertionSuccess();
  const FaultAudit audit = audit_faults(run_dir);
  if (!audit.all_explained()) {
    return ::testing::AssertionFailure() << "exit 1 with a fault no host stall explains:\n" << audit.text() << r.output;
  }
  const bool stable = m.value("stable", false);
  if (!stable && stability == Stability::Required) {
    return ::testing::AssertionFailure() << "exit 1: judged unstable (" << m.value("stability_reason", "") << ")\n"
                                         << audit.text() << r.output;
  }
  std::cout << "[ stalled  ] " << run_dir << ": " << audit.faults() << " fault(s), each a timing trip during a "
            << "measured host stall (reported, not failed)" << (stable ? "" : "; not judged stable") << "\n"
            << audit.text();
  return ::testing::AssertionSuccess();
}

/// Polls until pred() holds or timeout_s passes (10 ms apart); whether it held.
template <class Pred>
bool wait_until(Pred pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    if (pred()) return true;
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

/// Waits (bounded) until process `pid` has taken signal `sig` off its pending set (/proc/PID/status
/// SigPnd and ShdPnd): its handler has run or is running. A second signal of the same kind sent
/// before that merges with the first (standard signals do not queue), so "twice" needs this.
inline bool signal_taken(pid_t pid, int sig, double timeout_s) {
  const unsigned long long bit = 1ull << (sig - 1);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  // Polled every 0.2 ms, not 10: the caller's next signal should follow the first closely.
  while (std::chrono::steady_clock::now() < end) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    if (!in) return true;  // gone: nothing pending either
    bool pending = false;
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("SigPnd:", 0) == 0 || line.rfind("ShdPnd:", 0) == 0) {
        pending |= (std::stoull(line.substr(7), nullptr, 16) & bit) != 0;
      }
    }
    if (!pending) return true;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return false;
}

/// The CSV log at path has at least `rows` complete data rows (the node is running its loop).
inline bool csv_has_rows(const std::string& path, std::size_t rows) {
  std::ifstream in(path);
  std::size_t lines = 0;
  for (std::string l; std::getline(in, l) && lines <= rows;) ++lines;
  return lines > rows;  // the header plus `rows`
}

/// The fraction of the sender's samples that `receiver`'s own stalls can lose in a run: its reader
/// keeps the newest dds.depth samples (keep-last), so a loop that does not take them for G ms at
/// 1 kHz loses about G/1 ms - 1 - depth of them. Sum over the receiver's stalls, over its cycles.
inline double stall_loss_fraction(const std::string& run_dir, const std::string& receiver) {
  double depth = 8;
  try {
    const YAML::Node cfg = YAML::LoadFile(run_dir + "/config.yaml");
    if (cfg["dds"]["depth"]) depth = cfg["dds"]["depth"].as<double>();
  } catch (const YAML::Exception&) {
    return 0.0;  // no config: no allowance
  }
  const Csv c = read_csv(run_dir + "/" + receiver + ".csv");
  if (c.rows.empty()) return 0.0;
  double lost = 0;
  for (const auto& st : loop_stalls(c, receiver, 1.5)) lost += std::max(0.0, st.ms() / 1.0 - 1.0 - depth);
  return lost / static_cast<double>(c.rows.size());
}

/// Whether the run recorded any fault (metrics.json faults[]): a run that faulted, even for a host
/// stall, went safe and re-aligned, so its tracking is no measure of the scheme.
inline bool faulted(const std::string& run_dir) {
  const nlohmann::json m = read_json(run_dir + "/metrics.json");
  return m.is_object() && m["faults"].is_array() && !m["faults"].empty();
}

/// The RMS tracking error that the run's loop stalls alone can add, for a slave moving at up to
/// speed_per_s: while a loop is held for G s the error grows to about speed * G and back (a ramp:
/// mean square (speed G)^2 / 3 over G), so over a run of T s the stalls add
/// sqrt(sum (speed G)^2 / 3 * G / T). Both nodes' stalls count (one held node is enough).
inline double stall_tracking_rms(const std::string& run_dir, double speed_per_s) {
  double sum = 0.0, t_min = 1e300, t_max = -1e300;
  for (const char* n : {"master", "slave"}) {
    const Csv c = read_csv(run_dir + "/" + n + ".csv");
    const int tm = c.col("t_mono_s");
    if (tm < 0 || c.rows.empty()) continue;
    t_min = std::min(t_min, c.rows.front()[static_cast<std::size_t>(tm)]);
    t_max = std::max(t_max, c.rows.back()[static_cast<std::size_t>(tm)]);
    for (const auto& st : loop_stalls(c, n, 2.0)) {
      const double g = st.ms() * 1e-3;
      sum += (speed_per_s * g) * (speed_per_s * g) / 3.0 * g;
    }
  }
  return t_max > t_min ? std::sqrt(sum / (t_max - t_min)) : 0.0;
}

// ------------------------------------------------------------------ delay bounds

/// What a receiver measures as the one-way delay through an emulator adding delay_ms, and how far
/// its median may be from that. Centre: the delay plus one direction's share of the direct round
/// trip measured in the same test (a run without the emulator): that share is the DDS hop and the
/// wait for the receiver's next 1 kHz cycle (0..1 ms), the same with and without the emulator.
/// Tolerance: the direct round trip may split unevenly between the directions (up to all of it
/// in one: +-rtt/2); the emulator adds at most one more hop of its own (<= rtt/2: loopback or
/// veth, like the direct hop); and 1 ms, one cycle: a node stamps arrivals at its cycles, so these
/// medians, and the direct rtt itself, snap to whole cycles (measured: rtt_direct p50 1.0 or 2.0
/// ms). The medians' sampling error is negligible (about 5000 samples of a spread of 1 ms:
/// 1.25 * 1 ms / sqrt(12 * 5000) = 0.005 ms); the emulator releases on time to microseconds.
struct DelayBound {
  double centre_ms, tol_ms;
};
inline DelayBound one_way_bound(double delay_ms, double rtt_direct_ms) {
  return {delay_ms + rtt_direct_ms / 2, rtt_direct_ms + 1.0};
}
/// The round trip through the emulator: both delays plus the direct round trip; +- the emulator's
/// extra hop per direction (<= rtt_direct in all) and one cycle, as above.
inline DelayBound rtt_bound(double delay_m2s_ms, double delay_s2m_ms, double rtt_direct_ms) {
  return {delay_m2s_ms + delay_s2m_ms + rtt_direct_ms, rtt_direct_ms + 1.0};
}

}  // namespace harness
