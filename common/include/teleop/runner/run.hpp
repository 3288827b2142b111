#pragma once
// `teleop run`: one experiment, live (three processes over DDS) or in virtual time (one process),
// into one output directory: config.yaml (as run), <role>.csv, <role>.json, netem.json and trace
// (with an emulator), metrics.json (docs/architecture.md, Contracts). A run that did not finish leaves FAILED
// (with the reason) instead of metrics.json, so a partial directory is never taken for a result.
#include <nlohmann/json.hpp>

#include <atomic>
#include <string>
#include <vector>

#include "teleop/setup/experiment.hpp"

namespace teleop::runner {

struct RunRequest {
  std::string config_path;
  std::string out_dir;
  std::vector<std::string> overrides;  ///< --set key=value, in order
  bool is_virtual = false;
  bool quiet = false;                  ///< no summary on stdout (sweeps)
  bool force = false;                  ///< --force: prepare_out_dir may clear a previous run
  int view_port = -1;                  ///< --view [PORT]: serve the live view (runner/view.hpp); -1 = none, 0 = any port
  std::string bin_dir;                 ///< where teleop-master/-slave/-netem live (live runs)
  /// Live runs across network namespaces: master in TESTBED-m, slave in TESTBED-s, teleop-netem in
  /// link mode between m0 and s0 in TESTBED-e (deploy/netns-testbed.sh up TESTBED makes them).
  /// load_for_run adds dds.profile=lan and dds.interface=eth0. Empty = all on this namespace.
  std::string testbed;
};

/// The namespace names of a testbed (deploy/netns-testbed.sh): {NAME-m, NAME-e, NAME-s}.
struct TestbedNames {
  std::string master, emulator, slave;
};
TestbedNames testbed_names(const std::string& name);
/// Throws core::ConfigError naming the missing namespace and the command that creates it.
void check_testbed(const std::string& name);

/// Loads the config with the request's overrides (throws core::ConfigError -> exit 2).
setup::ExperimentConfig load_for_run(const RunRequest& req);
/// Runs an already validated config; returns the exit code and fills `metrics` when it finished.
/// `stop` (optional) ends a virtual run early (it then leaves no metrics.json).
int run_experiment(const RunRequest& req, const setup::ExperimentConfig& cfg, nlohmann::json* metrics = nullptr,
                   const std::atomic<bool>* stop = nullptr);
/// `teleop run --out DIR`: refuses (core::ConfigError -> exit 2) a DIR that already holds a run
/// (config.yaml, metrics.json, a node log or FAILED) unless `force`, which then removes DIR's
/// contents, so results of two runs are never mixed (e.g. an old report.md beside new CSVs).
void prepare_out_dir(const std::string& out_dir, bool force);
/// The `teleop run` flags that become config overrides after the --set ones.
struct RunFlags {
  double duration_s = 0;             ///< --duration: experiment.duration_s (0 = the config's)
  std::string netem_m2s, netem_s2m;  ///< --netem-m2s / --netem-s2m words (setup::netem_overrides)
  bool view = false;                 ///< --view given (its port is RunRequest::view_port)
};
/// Appends the flags' overrides to req.overrides (duration, netem words, a fresh
/// experiment.session_id, and with --view a 20 ms log flush) and checks --view (a port 0..65535,
/// default 8080; live runs only). Throws core::ConfigError (exit 2).
void apply_run_flags(RunRequest& req, const RunFlags& flags);
/// `teleop run`: apply_run_flags, load_for_run (everything is validated before anything is
/// written), prepare_out_dir, run_experiment. Returns the exit code.
int run_command(RunRequest req, const RunFlags& flags);
/// Writes the resolved config to DIR/config.yaml (creating DIR).
void write_resolved_config(const setup::ExperimentConfig& cfg, const std::string& out_dir);

}  // namespace teleop::runner
