// teleop: the user's front door. `run` one experiment (live processes or virtual time), `sweep` a
// grid of experiments, `report` plots and a summary, `design hinf` the cantilever's H∞ design.
// Thin: the work is in the library.
#include <CLI/CLI.hpp>
#include <cmath>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>

#include "teleop/core/error.hpp"
#include "teleop/core/main.hpp"
#include "teleop/metrics/report.hpp"
#include "teleop/runner/run.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/runner/sweep.hpp"
#include "teleop/setup/piezo.hpp"
#include "teleop/runner/view.hpp"
#include "teleop/core/signals.hpp"

namespace {
using namespace teleop;

// Each add_* declares one verb's flags (a flat list of CLI11 options) into the variables it is given.

CLI::App* add_run(CLI::App& app, runner::RunRequest& rr, runner::RunFlags& flags) {
  auto* run = app.add_subcommand("run", "run one experiment (all processes, or in virtual time)");
  run->add_option("config", rr.config_path, "experiment YAML file")->required();
  run->add_option("--out", rr.out_dir, "output directory (config.yaml, CSV logs, metrics.json)")->required();
  run->add_option("--set", rr.overrides, "override a key: --set scheme.gains.link1.kp=4 (repeatable)");
  run->add_flag("--virtual", rr.is_virtual, "one process on a discrete-event clock: deterministic, fast");
  run->add_option("--duration", flags.duration_s, "experiment.duration_s override, seconds (> 0)")
      ->check(CLI::Validator(
          [](const std::string& v) {
            double d = 0;
            try {
              d = std::stod(v);
            } catch (const std::exception&) {
              return "--duration '" + v + "': not a number of seconds";
            }
            return d > 0 && std::isfinite(d) ? std::string() : "--duration " + v + ": must be > 0 seconds";
          },
          "SECONDS > 0"));
  run->add_option("--netem-m2s", flags.netem_m2s, "netem words for master->slave, e.g. \"delay 100ms 10ms distribution normal\"");
  run->add_option("--netem-s2m", flags.netem_s2m, "netem words for slave->master, e.g. \"loss 5%\"");
  run->add_flag("--quiet", rr.quiet, "no summary or status line on stdout");
  run->add_flag("--force", rr.force, "--out may hold a previous run: its contents are removed first");
  run->add_option("--testbed", rr.testbed,
                  "run master, emulator (link mode) and slave in the network namespaces NAME-m, NAME-e,\n"
                  "NAME-s made by `deploy/netns-testbed.sh up NAME` (root): all traffic crosses the emulator");

  run->add_option("--view", rr.view_port,
                  "serve the live view on http://127.0.0.1:PORT/ during the run (default 8080; 0 = any free port)")
      ->expected(0, 1)
      ->default_str("8080");
  return run;
}

CLI::App* add_sweep(CLI::App& app, runner::SweepRequest& sr, std::string& shard_text) {
  auto* sweep = app.add_subcommand("sweep", "run a grid of experiments (virtual time unless --live)");
  sweep->add_option("sweep", sr.sweep_path, "sweep YAML file (base config + axes)")->required();
  sweep->add_option("--out", sr.out_dir, "sweep directory (summary.csv + one run directory per point)")->required();
  // A sane maximum: more workers than this only thrash the machine (each is a whole experiment).
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  sweep->add_option("--jobs", sr.jobs, "points run in parallel, 1.." + std::to_string(4 * cores) + " (default: number of cores)")
      ->check(CLI::Range(1, 4 * cores));
  sweep->add_flag("--live", sr.live, "run real processes with the emulator instead of virtual time");
  sweep->add_flag("--quiet", sr.quiet, "no status line and no progress lines (failures still go to stderr)");
  sweep->add_option("--status-every", sr.status_every_s,
                    "when stdout is not a TTY: a plain status line every SECONDS (default 10; a TTY gets one line\n"
                    "rewritten in place)")
      ->check(CLI::Range(0.05, 86400.0));
  sweep->add_option("--shard", shard_text,
                    "run only shard I of N (points with index % N == I, 0 <= I < N), e.g. from a Slurm array:\n"
                    "--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT; no summary.csv (see --merge)");
  sweep->add_flag("--merge", sr.merge,
                  "run nothing: check that every point finished (lists missing and failed ones, exit 1 if any)\n"
                  "and write summary.csv as a one-machine sweep would");
  return sweep;
}

CLI::App* add_report(CLI::App& app, std::vector<std::string>& dirs, std::string& out) {
  auto* report = app.add_subcommand(
      "report", "draw PNG plots and report.md for a run or sweep directory; several runs: compare.png/.md/.csv;\n"
                "a master and a slave directory from two machines: one run directory with the full metrics.json");
  report->add_option("dir", dirs, "run or sweep directories (or MASTER_DIR SLAVE_DIR)")->required();
  report->add_option("--out", out, "where to write (default: the directory; required to compare runs)");
  return report;
}

struct ViewArgs {
  std::string dir, profile = "localhost", interface;
  int port = 8080, domain = -1;
  std::uint64_t session = 0;
};

CLI::App* add_view(CLI::App& app, ViewArgs& v) {
  auto* view = app.add_subcommand("view", "web view of a run on http://127.0.0.1:PORT/: from its directory's logs, or\n"
                                          "live over DDS (--domain / --session) as a separate, best-effort participant");
  view->add_option("dir", v.dir, "a run directory (teleop run --out, or a node's --out); with --domain/--session\n"
                                 "only its config.yaml is read (units, scaling)");
  view->add_option("--port", v.port, "TCP port on 127.0.0.1 (0 = any free port)")->check(CLI::Range(0, 65535));
  view->add_option("--domain", v.domain, "DDS domain of the running experiment (default: the --session's own)")
      ->check(CLI::Range(0, 229));
  view->add_option("--profile", v.profile, "DDS network profile: localhost (default), lan, default");
  view->add_option("--interface", v.interface, "network interface for --profile lan");
  view->add_option("--session", v.session,
                   "the run's experiment.session_id (its config.yaml; `teleop run` prints it); default: the newest\n"
                   "session seen on the domain");
  return view;
}

int view_command(const CLI::App& view, const ViewArgs& v) {
  const bool dds = view.count("--domain") > 0 || view.count("--session") > 0;
  if (!dds && v.dir.empty()) throw core::ConfigError("teleop view: give RUN_DIR, --domain N or --session ID");
  std::optional<runner::FeedOptions> feed;
  if (dds) feed = runner::feed_options(v.domain, v.profile, v.session, v.interface);
  return runner::run_view(v.dir, v.port, core::install_stop_signals(), feed);
}

// Returns the `hinf` subcommand (its parent `design` only groups it).
CLI::App* add_design(CLI::App& app, std::string& config, std::vector<std::string>& overrides) {
  auto* design = app.add_subcommand("design", "controller design for a setup");
  auto* hinf = design->add_subcommand("hinf", "synthesise the cantilever's H∞ controllers: γ, order, poles, step figures");
  hinf->add_option("config", config, "experiment YAML file (slave.device.plant: cantilever)")->required();
  hinf->add_option("--set", overrides, "override a key (repeatable)");
  design->require_subcommand(1);
  return hinf;
}

int design_hinf_command(const std::string& config, const std::vector<std::string>& overrides) {
  const auto d = setup::design_cantilever_hinf(setup::load_experiment(config, overrides));
  std::printf("%s (%s)\n", config.c_str(), d.cached ? "loaded from the design cache" : "synthesised");
  std::printf("%s", d.report.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace teleop;
  CLI::App app{"teleop: bilateral teleoperation over DDS with delay emulation.\n"
               "  teleop run CONFIG --out DIR [--set key=value]... [--virtual] [--duration S] [--testbed NAME]\n"
               "             [--view [PORT]] [--force] [--quiet]\n"
               "  teleop sweep SWEEP.yaml --out DIR [--jobs N] [--live] [--shard I/N] [--merge] [--quiet] [--status-every S]\n"
               "  teleop report DIR... [--out DIR]   (a run, a sweep, runs to compare, or MASTER_DIR SLAVE_DIR)\n"
               "  teleop view RUN_DIR [--port PORT]   (a run's logs, live or finished)\n"
               "  teleop view --domain N [--profile P] [--session ID] [RUN_DIR] [--port PORT]   (a live run over DDS)\n"
               "  teleop design hinf CONFIG [--set key=value]...\n"
               "Exit codes: 0 success, 1 the experiment ran but faulted or failed its checks, 2 bad usage/config."};
  app.require_subcommand(1);
  runner::RunRequest rr;
  runner::RunFlags run_flags;
  auto* run = add_run(app, rr, run_flags);
  runner::SweepRequest sr;
  std::string shard_text;
  auto* sweep = add_sweep(app, sr, shard_text);
  std::vector<std::string> report_dirs;
  std::string report_out;
  auto* report = add_report(app, report_dirs, report_out);
  ViewArgs view_args;
  auto* view = add_view(app, view_args);
  std::string design_config;
  std::vector<std::string> design_overrides;
  auto* hinf = add_design(app, design_config, design_overrides);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : core::kExitUsage;
  }
  return core::guarded_main("teleop", [&]() -> int {
    if (*run) {
      run_flags.view = run->count("--view") > 0;
      return runner::run_command(rr, run_flags);
    }
    if (*sweep) {
      if (!shard_text.empty() || sweep->count("--shard")) sr.shard = runner::parse_shard(shard_text);
      return runner::run_sweep(sr);
    }
    if (*report) return metrics::make_report(report_dirs, report_out);
    if (*view) return view_command(*view, view_args);
    if (*hinf) return design_hinf_command(design_config, design_overrides);
    return core::kExitUsage;
  });
}
