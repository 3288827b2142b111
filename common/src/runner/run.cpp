#include "teleop/runner/run.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sched.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <memory>
#include <random>
#include <thread>

#include "teleop/core/signals.hpp"
#include "teleop/core/error.hpp"
#include "teleop/metrics/format.hpp"
#include "teleop/runner/virtual.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/time.hpp"
#include "teleop/runner/live.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/metrics/explain.hpp"
#include "teleop/runner/process.hpp"
#include "teleop/runner/status.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/runner/view.hpp"
#include "teleop/node/summary.hpp"
#include "teleop/setup/dds.hpp"

extern char** environ;

namespace teleop::runner {
namespace fs = std::filesystem;

TestbedNames testbed_names(const std::string& name) { return {name + "-m", name + "-e", name + "-s"}; }

void check_testbed(const std::string& name) {
  if (name.empty() || name.size() > 12 || name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos) {
    throw core::ConfigError("--testbed: '" + name + "' must be 1..12 lowercase letters or digits");
  }
  const TestbedNames n = testbed_names(name);
  for (const auto& ns : {n.master, n.emulator, n.slave}) {
    if (!fs::exists("/run/netns/" + ns)) {
      throw core::ConfigError("--testbed " + name + ": no network namespace '" + ns +
                              "' (create the testbed first: deploy/netns-testbed.sh up " + name + ")");
    }
  }
}

setup::ExperimentConfig load_for_run(const RunRequest& req) {
  if (req.testbed.empty()) return setup::load_experiment(req.config_path, req.overrides);
  if (req.is_virtual) throw core::ConfigError("--testbed runs real processes in namespaces; it cannot be --virtual");
  check_testbed(req.testbed);
  // Every node talks over the namespace's eth0 with multicast discovery (through the emulator).
  std::vector<std::string> ov = req.overrides;
  ov.emplace_back("dds.profile=lan");
  ov.emplace_back("dds.interface=eth0");
  ov.emplace_back("network.mode=link");
  return setup::load_experiment(req.config_path, ov);
}

void write_resolved_config(const setup::ExperimentConfig& cfg, const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw core::ConfigError("--out " + out_dir + ": cannot create directory: " + ec.message());
  core::write_file_atomic(out_dir + "/config.yaml", cfg.resolved + "\n");
}

void prepare_out_dir(const std::string& out_dir, bool force) {
  std::error_code ec;
  if (!fs::exists(out_dir, ec)) return;
  if (!fs::is_directory(out_dir, ec)) throw core::ConfigError("--out " + out_dir + ": exists and is not a directory");
  std::string found;
  for (const char* f : {"config.yaml", "metrics.json", "master.csv", "slave.csv", "FAILED", "report.md"}) {
    if (fs::exists(fs::path(out_dir) / f, ec)) {
      found = f;
      break;
    }
  }
  if (found.empty()) return;
  if (!force) {
    throw core::ConfigError("--out " + out_dir + ": already holds a run (" + found +
                            "); choose another directory, or add --force to clear it first");
  }
  for (const auto& e : fs::directory_iterator(out_dir)) {
    fs::remove_all(e.path(), ec);
    if (ec) throw core::ConfigError("--out " + out_dir + ": --force cannot remove " + e.path().string() + ": " + ec.message());
  }
}

namespace {

struct Child {
  std::string name;
  pid_t pid = -1;
  int status = -1;
  bool done = false;
  bool term_sent = false;
  double t_end_s = NAN;  ///< when it ended, since the run started
};

std::string tail_of(const std::string& path, std::size_t max_lines) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  std::string out;
  for (std::size_t i = lines.size() > max_lines ? lines.size() - max_lines : 0; i < lines.size(); ++i) out += "    " + lines[i] + "\n";
  return out;
}

// Slave first, then the emulator, then the master: the master's clock starts the experiment.
// On a testbed the emulator always runs (it is the only path between the namespaces): a perfect
// wire when the config has no `network:` section. It is stopped once both nodes are done.
std::vector<Child> start_processes(const RunRequest& req, const setup::ExperimentConfig& cfg) {
  const std::string bin = req.bin_dir.empty() ? fs::read_symlink("/proc/self/exe").parent_path().string() : req.bin_dir;
  std::vector<Child> kids;
  const std::vector<std::string> args = {"--config", req.out_dir + "/config.yaml", "--out", req.out_dir};
  const bool testbed = !req.testbed.empty();
  const TestbedNames tb = testbed ? testbed_names(req.testbed) : TestbedNames{};
  auto start = [&](const std::string& name, const std::string& netns, std::vector<std::string> extra = {}) {
    Child c;
    c.name = name;
    std::vector<std::string> a = args;
    a.insert(a.end(), extra.begin(), extra.end());
    const std::string exe = bin + "/teleop-" + name, log = req.out_dir + "/" + name + ".log";
    c.pid = spawn_process(exe, a, log, netns);
    kids.push_back(c);
  };
  start("slave", tb.slave);
  if (testbed) {
    const double bound_s = cfg.duration_s + cfg.dds.match_timeout_s + 20.0;
    start("netem", tb.emulator, {"--link", "m0,s0", "--duration", std::to_string(bound_s)});
  } else if (cfg.network.enabled && cfg.network.mode == setup::NetworkMode::Relay) {
    start("netem", "");
  }
  start("master", tb.master);
  return kids;
}

// How supervise() ended the run, when it had to.
struct Supervision {
  std::int64_t t0_ns = 0;     ///< the run's start
  double limit_s = 0;         ///< duration + match timeout + 15 s
  bool terminated = false;    ///< SIGTERM sent to the processes still running
  bool interrupted = false;   ///< ... because of a stop signal (else the time limit)
  double t_stop_s = NAN;
};

// Reaps the processes until all have ended; on a stop signal or past the time limit sends them
// SIGTERM, 5 s later SIGKILL. On a testbed the emulator is stopped once both nodes are done.
Supervision supervise(const RunRequest& req, const setup::ExperimentConfig& cfg, std::vector<Child>& kids) {
  const bool testbed = !req.testbed.empty();
  std::atomic<bool>& stop = core::install_stop_signals();
  StatusLine status(req.out_dir, cfg.duration_s, isatty(STDERR_FILENO) == 1);
  Supervision sv;
  sv.limit_s = cfg.duration_s + cfg.dds.match_timeout_s + 15.0;
  sv.t0_ns = core::mono_ns();
  bool killed = false;
  for (;;) {
    bool all = true;
    for (auto& k : kids) {
      if (k.done) continue;
      int st = 0;
      const pid_t r = waitpid(k.pid, &st, WNOHANG);
      if (r == k.pid) {
        k.done = true;
        k.status = st;
        k.t_end_s = core::ns_to_s(core::mono_ns() - sv.t0_ns);
      } else {
        all = false;
      }
    }
    if (all) break;
    if (testbed) {
      bool nodes_done = true;
      for (auto& k : kids) if (k.name != "netem" && !k.done) nodes_done = false;
      for (auto& k : kids) {
        if (k.name == "netem" && nodes_done && !k.done && !k.term_sent) {
          kill(k.pid, SIGTERM);
          k.term_sent = true;
        }
      }
    }
    const double el = core::ns_to_s(core::mono_ns() - sv.t0_ns);
    if (!req.quiet) status.update(el);
    if ((stop.load() || el > sv.limit_s) && !sv.terminated) {
      for (auto& k : kids) if (!k.done) kill(k.pid, SIGTERM);
      sv.terminated = true;
      sv.interrupted = stop.load();
      sv.t_stop_s = el;
    }
    if (sv.terminated && el > sv.limit_s + 5.0 && !killed) {
      for (auto& k : kids) if (!k.done) kill(k.pid, SIGKILL);
      killed = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!req.quiet) status.finish();
  return sv;
}

// Each process's end into `end`; a process that failed makes the run fail, with its log's last
// lines in `why`. Returns the exit code.
int account_ends(const RunRequest& req, const std::vector<Child>& kids, metrics::RunEnd& end, std::string& why) {
  int rc = core::kExitOk;
  for (const auto& k : kids) {
    metrics::ProcessEnd pe;
    pe.name = k.name;
    pe.t_s = k.t_end_s;
    if (WIFEXITED(k.status)) pe.exit_code = WEXITSTATUS(k.status);
    if (WIFSIGNALED(k.status)) pe.signal = WTERMSIG(k.status);
    end.processes.push_back(pe);
    const bool ok = WIFEXITED(k.status) && WEXITSTATUS(k.status) == 0;
    if (ok) continue;
    rc = core::kExitFailed;
    char at[48];
    std::snprintf(at, sizeof at, " at %.2f s", k.t_end_s);
    const std::string what = "teleop-" + k.name + " " +
                             (WIFEXITED(k.status) ? "exited with code " + std::to_string(WEXITSTATUS(k.status))
                                                  : "killed by signal " + std::to_string(WTERMSIG(k.status)) + " (" +
                                                        metrics::signal_name(WTERMSIG(k.status)) + ")") +
                             at;
    // The first process that ended badly (not one we stopped afterwards) explains the run.
    if (end.how == metrics::EndHow::Completed) {
      end.how = WIFSIGNALED(k.status) ? metrics::EndHow::ProcessDied : metrics::EndHow::ProcessFailed;
      end.detail = what;
    }
    why += what + "; last lines of " + k.name + ".log:\n" + tail_of(req.out_dir + "/" + k.name + ".log", 5);
  }
  return rc;
}

int run_live(const RunRequest& req, const setup::ExperimentConfig& cfg, metrics::RunEnd& end) {
  // The view joins the run over DDS as its own participant (best-effort monitoring readers); on a
  // testbed (the nodes' DDS is inside namespaces) and with DDS Security (the view has no identity)
  // it follows the logs the nodes write instead. Started first so its URL is printed before the run.
  const bool testbed = !req.testbed.empty();
  std::unique_ptr<ViewServer> view;
  if (req.view_port >= 0) {
    std::optional<FeedOptions> feed;
    if (!testbed && !cfg.dds.security.enabled()) {
      feed = FeedOptions{setup::effective_domain(cfg), setup::cyclone_xml_for(cfg), cfg.session_id};
    }
    // Its threads, created here, inherit this thread's mask: off the CPUs the loops are pinned to
    // (realtime.cpu), restored before the nodes start.
    std::vector<int> loop_cpus;
    for (const int c : {cfg.master.rt.cpu, cfg.slave.rt.cpu}) {
      if (c >= 0) loop_cpus.push_back(c);
    }
    const core::ScopedCpuAvoidance off_loops(loop_cpus);
    view = std::make_unique<ViewServer>(req.out_dir, req.view_port, feed);
    view->start();
    std::fprintf(stderr, "live view: %s (%s%s)\n", view->url().c_str(),
                 feed ? "DDS" : testbed ? "from the logs: the testbed's DDS is inside its namespaces"
                                        : "from the logs: DDS Security is on and the view has no identity",
                 off_loops.applied() ? (", on CPUs " + off_loops.cpus() + ", off the loops'").c_str() : "");
  }
  if (!req.quiet) {
    std::fprintf(stderr, "session %llu on DDS domain %u (another terminal: teleop view --session %llu)\n",
                 static_cast<unsigned long long>(cfg.session_id), setup::effective_domain(cfg),
                 static_cast<unsigned long long>(cfg.session_id));
  }
  std::vector<Child> kids = start_processes(req, cfg);
  const Supervision sv = supervise(req, cfg, kids);
  std::string why;
  end = {};
  end.t_s = core::ns_to_s(core::mono_ns() - sv.t0_ns);
  int rc = account_ends(req, kids, end, why);
  if (sv.terminated) {
    char line[160];
    if (sv.interrupted) {
      std::snprintf(line, sizeof line, "run interrupted by the user (signal) at %.2f s of %.3g s", sv.t_stop_s,
                    cfg.duration_s);
      end.how = metrics::EndHow::Interrupted;
    } else {
      std::snprintf(line, sizeof line, "run exceeded its time limit of %.3g s (duration + match timeout + 15 s)",
                    sv.limit_s);
      end.how = metrics::EndHow::TimeLimit;
    }
    end.detail = line;
    rc = core::kExitFailed;
    why = std::string(line) + "\n" + why;
  }
  if (rc != core::kExitOk) core::write_file_atomic(req.out_dir + "/FAILED", why);
  if (!why.empty()) spdlog::error("{}", why);
  return rc;
}

}  // namespace

int run_experiment(const RunRequest& req, const setup::ExperimentConfig& cfg, nlohmann::json* metrics_out,
                   const std::atomic<bool>* stop) {
  std::error_code ec;
  fs::remove(req.out_dir + "/metrics.json", ec);
  fs::remove(req.out_dir + "/FAILED", ec);
  write_resolved_config(cfg, req.out_dir);
  int rc = core::kExitOk;
  metrics::RunEnd end;
  if (req.is_virtual) {
    if (!run_virtual(cfg, req.out_dir, stop)) {
      core::write_file_atomic(req.out_dir + "/FAILED", "interrupted\n");
      return core::kExitFailed;
    }
  } else {
    rc = run_live(req, cfg, end);
  }
  // A run that did not complete still explains itself from whatever its logs hold (FAILED stays
  // beside metrics.json with `completed: false`); only logs too broken to read leave none.
  nlohmann::json m;
  try {
    m = metrics::compute_metrics(req.out_dir, cfg, req.is_virtual);
  } catch (const core::ConfigError& e) {
    if (rc == core::kExitOk) throw;
    spdlog::error("no metrics for the failed run: {}", e.what());
    return rc;
  }
  metrics::explain(m, req.out_dir, cfg, end);
  core::write_file_atomic(req.out_dir + "/metrics.json", m.dump(2) + "\n");
  if (!req.quiet) std::fputs(metrics::format_summary(m, req.out_dir).c_str(), stdout);
  if (metrics_out) *metrics_out = m;
  if (!m.value("stable", false) || !m["faults"].empty() || !m.value("completed", true)) rc = core::kExitFailed;
  return rc;
}

namespace {
// A session id no other run on this host is likely to use (62 bits, never 0).
std::string fresh_session() {
  std::random_device rd;
  const std::uint64_t v = ((static_cast<std::uint64_t>(rd()) << 30) ^ rd()) | 1u;
  return std::to_string(v & ((1ull << 62) - 1));
}
}  // namespace

void apply_run_flags(RunRequest& req, const RunFlags& flags) {
  if (flags.duration_s != 0) req.overrides.push_back("experiment.duration_s=" + std::to_string(flags.duration_s));
  for (auto& o : setup::netem_overrides(flags.netem_m2s, flags.netem_s2m)) req.overrides.push_back(std::move(o));
  req.overrides.push_back("experiment.session_id=" + fresh_session());
  if (flags.view) {
    if (req.view_port < 0) req.view_port = 8080;
    if (req.view_port > 65535) throw core::ConfigError("--view " + std::to_string(req.view_port) + ": a port is 0..65535");
    if (req.is_virtual) {
      throw core::ConfigError("--view shows a live run; a virtual run ends in seconds: run it, then `teleop view DIR`");
    }
    req.overrides.push_back("log.flush_ms=20");  // the view reads the logs: 50 updates a second
  }
}

int run_command(RunRequest req, const RunFlags& flags) {
  apply_run_flags(req, flags);
  const auto cfg = load_for_run(req);  // validates everything before anything is written
  prepare_out_dir(req.out_dir, req.force);
  return run_experiment(req, cfg);
}

}  // namespace teleop::runner
