#pragma once
// What a summary needs beyond the figures: how the run ended (completed, interrupted by the user,
// time limit, a process died: which, by which signal, when), the netem words per direction, the
// share of arrivals rejected and why, every fault with its time and cause (also for a node that
// died before writing its summary: from the state column of its CSV), whether DDS Security was on,
// and the one-way delay over all arrivals beside the one over accepted samples. Adds keys to a
// compute_metrics() object; never changes the contract keys (docs/metrics.md).
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "teleop/setup/experiment.hpp"

namespace teleop::metrics {

enum class EndHow { Completed, Interrupted, TimeLimit, ProcessDied, ProcessFailed };
const char* to_string(EndHow h);

struct ProcessEnd {
  std::string name;        ///< "master", "slave", "netem"
  int exit_code = -1;      ///< when it exited
  int signal = 0;          ///< when a signal ended it (then exit_code = -1)
  double t_s = NAN;        ///< since the run started (host monotonic clock)
};

struct RunEnd {
  EndHow how = EndHow::Completed;
  std::string detail;                 ///< one line, e.g. "teleop-slave killed by signal 9 (SIGKILL) at 3.2 s"
  double t_s = NAN;                   ///< when the run ended, since it started
  std::vector<ProcessEnd> processes;  ///< live runs: every child
};

/// "SIGKILL" for 9 etc. (strsignal's abbreviation), "signal N" when unknown.
std::string signal_name(int sig);

/// A run directory's JSON file, or a discarded/null value when it is missing or unreadable.
nlohmann::json read_json_file(const std::string& path);

/// Adds to `m` (from compute_metrics(dir, cfg, ...)): completed, ended, run_s, netem_words,
/// security, arrivals (per direction: arrivals, accepted, rejected share and by cause),
/// one_way_ms_all, and faults of nodes without a summary (from their CSV state column).
void explain(nlohmann::json& m, const std::string& dir, const setup::ExperimentConfig& cfg, const RunEnd& end);

/// The netem words of one direction as written in the config ("" = none; a schedule is joined as
/// "t=0s: delay 0ms; t=10s: delay 500ms").
std::string netem_words(const setup::ExperimentConfig& cfg, bool m2s);

}  // namespace teleop::metrics
