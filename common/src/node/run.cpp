#include "teleop/node/run.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "teleop/core/time.hpp"
#include "teleop/node/live.hpp"
#include "teleop/node/metrics.hpp"
#include "teleop/node/summary.hpp"

extern char** environ;

namespace teleop::node {
namespace fs = std::filesystem;

ExperimentConfig load_for_run(const RunRequest& req) { return load_experiment(req.config_path, req.overrides); }

void write_resolved_config(const ExperimentConfig& cfg, const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw core::ConfigError("--out " + out_dir + ": cannot create directory: " + ec.message());
  YAML::Emitter em;
  em << cfg.resolved;
  write_file_atomic(out_dir + "/config.yaml", std::string(em.c_str()) + "\n");
}

namespace {

struct Child {
  std::string name;
  pid_t pid = -1;
  int status = -1;
  bool done = false;
};

pid_t spawn(const std::string& exe, const std::vector<std::string>& args, const std::string& log_path) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addclose(&fa, STDIN_FILENO);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw core::ConfigError("cannot start '" + exe + "': " + std::strerror(rc));
  return pid;
}

std::string tail_of(const std::string& path, std::size_t max_lines) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  std::string out;
  for (std::size_t i = lines.size() > max_lines ? lines.size() - max_lines : 0; i < lines.size(); ++i) out += "    " + lines[i] + "\n";
  return out;
}

int run_live(const RunRequest& req, const ExperimentConfig& cfg) {
  const std::string bin = req.bin_dir.empty() ? fs::read_symlink("/proc/self/exe").parent_path().string() : req.bin_dir;
  std::vector<Child> kids;
  const std::vector<std::string> args = {"--config", req.out_dir + "/config.yaml", "--out", req.out_dir};
  auto start = [&](const std::string& name) {
    Child c;
    c.name = name;
    c.pid = spawn(bin + "/teleop-" + name, args, req.out_dir + "/" + name + ".log");
    kids.push_back(c);
  };
  // Slave first, then the emulator, then the master: the master's clock starts the experiment.
  start("slave");
  if (cfg.network.enabled) start("netem");
  start("master");

  std::atomic<bool>& stop = install_stop_signals();
  const double limit_s = cfg.duration_s + cfg.dds.match_timeout_s + 15.0;
  const std::int64_t t0 = core::mono_ns();
  bool terminated = false, killed = false;
  for (;;) {
    bool all = true;
    for (auto& k : kids) {
      if (k.done) continue;
      int st = 0;
      const pid_t r = waitpid(k.pid, &st, WNOHANG);
      if (r == k.pid) {
        k.done = true;
        k.status = st;
      } else {
        all = false;
      }
    }
    if (all) break;
    const double el = core::ns_to_s(core::mono_ns() - t0);
    if ((stop.load() || el > limit_s) && !terminated) {
      for (auto& k : kids) if (!k.done) kill(k.pid, SIGTERM);
      terminated = true;
    }
    if (terminated && el > limit_s + 5.0 && !killed) {
      for (auto& k : kids) if (!k.done) kill(k.pid, SIGKILL);
      killed = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  int rc = kExitOk;
  std::string why;
  for (const auto& k : kids) {
    const bool ok = WIFEXITED(k.status) && WEXITSTATUS(k.status) == 0;
    if (!ok) {
      rc = kExitFailed;
      why += "teleop-" + k.name + " " +
             (WIFEXITED(k.status) ? "exited with code " + std::to_string(WEXITSTATUS(k.status))
                                  : "killed by signal " + std::to_string(WTERMSIG(k.status))) +
             "; last lines of " + k.name + ".log:\n" + tail_of(req.out_dir + "/" + k.name + ".log", 5);
    }
  }
  if (terminated) why = "run exceeded its time limit or was interrupted\n" + why;
  if (rc != kExitOk) write_file_atomic(req.out_dir + "/FAILED", why);
  if (!why.empty()) spdlog::error("{}", why);
  return rc;
}

std::string fmt(const nlohmann::json& v, int prec = 4) {
  if (v.is_null()) return "n/a";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) {
    std::ostringstream os;
    os.precision(prec);
    os << v.get<double>();
    return os.str();
  }
  return v.dump();
}

}  // namespace

std::string format_summary(const nlohmann::json& m, const std::string& out_dir) {
  std::ostringstream os;
  os << "scheme " << m.value("scheme", "?") << (m.value("virtual", false) ? " (virtual time)" : " (live)") << ", "
     << fmt(m["duration_s"]) << " s, " << fmt(m["cycles"]["master"]) << "/" << fmt(m["cycles"]["slave"])
     << " cycles (master/slave)\n";
  os << "  tracking  rms " << fmt(m["tracking"]["rms"]) << " " << m["tracking"].value("unit", "")
     << ", max " << fmt(m["tracking"]["max"]) << "  (slave vs master, same instant)\n";
  if (m.contains("tracking_delay_compensated")) {
    const auto& c = m["tracking_delay_compensated"];
    os << "            rms " << fmt(c["rms"]) << " " << c.value("unit", "") << " against the master delayed by "
       << fmt(c["delay_ms"]) << " ms (m2s p50)\n";
  }
  if (m.contains("force")) {
    os << "  force     rms " << fmt(m["force"]["rms"]) << " " << m["force"].value("unit", "") << ", max "
       << fmt(m["force"]["max"]) << "\n";
  }
  if (m["rtt_ms"].is_object()) {
    os << "  rtt       p50 " << fmt(m["rtt_ms"]["p50"]) << " ms, p99 " << fmt(m["rtt_ms"]["p99"]) << " ms, max "
       << fmt(m["rtt_ms"]["max"]) << " ms\n";
  }
  const auto& ow = m["one_way_ms"];
  if (ow["m2s"].is_object()) {
    os << "  one-way   m2s p50 " << fmt(ow["m2s"]["p50"]) << " ms, s2m p50 " << fmt(ow["s2m"]["p50"]) << " ms\n";
  }
  os << "  loss      m2s " << fmt(m["loss"]["m2s"]) << ", s2m " << fmt(m["loss"]["s2m"]) << "\n";
  os << "  overruns  master " << fmt(m["overruns"]["master"]) << ", slave " << fmt(m["overruns"]["slave"]) << "\n";
  os << "  faults    " << m["faults"].size() << "\n";
  os << "  stable    " << (m.value("stable", false) ? "yes" : "NO") << " (" << m.value("stability_reason", "") << ")\n";
  os << "  results   " << out_dir << "/metrics.json\n";
  return os.str();
}

int run_experiment(const RunRequest& req, const ExperimentConfig& cfg, nlohmann::json* metrics_out,
                   const std::atomic<bool>* stop) {
  std::error_code ec;
  fs::remove(req.out_dir + "/metrics.json", ec);
  fs::remove(req.out_dir + "/FAILED", ec);
  write_resolved_config(cfg, req.out_dir);
  int rc = kExitOk;
  if (req.is_virtual) {
    if (!run_virtual(cfg, req.out_dir, stop)) {
      write_file_atomic(req.out_dir + "/FAILED", "interrupted\n");
      return kExitFailed;
    }
  } else {
    rc = run_live(req, cfg);
    if (rc != kExitOk) return rc;
  }
  nlohmann::json m = compute_metrics(req.out_dir, cfg, req.is_virtual);
  write_file_atomic(req.out_dir + "/metrics.json", m.dump(2) + "\n");
  if (!req.quiet) std::fputs(format_summary(m, req.out_dir).c_str(), stdout);
  if (metrics_out) *metrics_out = m;
  if (!m.value("stable", false) || !m["faults"].empty()) rc = kExitFailed;
  return rc;
}

}  // namespace teleop::node
