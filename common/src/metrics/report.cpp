#include "teleop/metrics/report.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/core/file.hpp"
#include "teleop/metrics/explain.hpp"
#include "teleop/metrics/format.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/setup/experiment.hpp"

extern char** environ;

namespace teleop::metrics {
namespace fs = std::filesystem;

namespace {

int run_script(const std::vector<std::string>& script_args, const std::string& bin_dir) {
  const fs::path bin = bin_dir.empty() ? fs::read_symlink("/proc/self/exe").parent_path() : fs::path(bin_dir);
  const std::string script = (bin / "teleop_report.py").string();
  if (!fs::exists(script)) throw core::ConfigError("report: plotting script '" + script + "' not found (rebuild the project)");
  std::vector<std::string> args = {"python3", script};
  args.insert(args.end(), script_args.begin(), script_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawnp(&pid, "python3", nullptr, nullptr, argv.data(), environ) != 0) {
    throw core::ConfigError("report: cannot start python3 (install python3-matplotlib: scripts/install-deps.sh)");
  }
  int st = 0;
  while (waitpid(pid, &st, 0) < 0) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : 1;
}

bool has(const std::string& dir, const char* f) { return fs::exists(fs::path(dir) / f); }


// How a by-hand run ended, from what each node wrote: a node without a summary did not finish.
RunEnd end_from_summaries(const std::string& dir) {
  RunEnd e;
  for (const char* role : {"master", "slave"}) {
    const nlohmann::json j = read_json_file(dir + "/" + role + ".json");
    if (!j.is_object()) {
      e.how = EndHow::ProcessDied;
      e.detail = std::string("teleop-") + role + " left no " + role + ".json (it did not finish)";
      return e;
    }
    if (j.value("interrupted", false) && e.how == EndHow::Completed) {
      e.how = EndHow::Interrupted;
      e.detail = std::string("teleop-") + role + " was interrupted (signal)";
    }
  }
  return e;
}

}  // namespace

int make_report(const std::string& dir, const std::string& bin_dir) {
  if (!fs::is_directory(dir)) throw core::ConfigError("report: '" + dir + "' is not a directory (expected a run or sweep directory)");
  return run_script({dir}, bin_dir);
}

bool is_node_pair(const std::string& a, const std::string& b) {
  auto only = [](const std::string& d, const char* mine, const char* other) { return has(d, mine) && !has(d, other); };
  return (only(a, "master.csv", "slave.csv") && only(b, "slave.csv", "master.csv")) ||
         (only(b, "master.csv", "slave.csv") && only(a, "slave.csv", "master.csv"));
}

std::string merge_node_pair(const std::string& a, const std::string& b, const std::string& out_in, bool quiet) {
  const bool a_master = has(a, "master.csv");
  const std::string mdir = a_master ? a : b, sdir = a_master ? b : a;
  std::string out = out_in;
  if (out.empty()) {
    const fs::path mp = fs::absolute(mdir).lexically_normal();
    const fs::path sp = fs::absolute(sdir).lexically_normal();
    out = (mp.parent_path() / (mp.filename().string() + "-with-" + sp.filename().string())).string();
  }
  std::string cfg_path = has(mdir, "config.yaml") ? mdir + "/config.yaml" : sdir + "/config.yaml";
  if (!fs::exists(cfg_path)) {
    throw core::ConfigError("report: neither " + mdir + " nor " + sdir +
                            " holds config.yaml (each node writes the config it ran into its --out)");
  }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw core::ConfigError("report --out " + out + ": cannot create directory: " + ec.message());
  auto copy = [&](const std::string& from_dir, const char* f) {
    if (!has(from_dir, f)) return;
    fs::copy_file(fs::path(from_dir) / f, fs::path(out) / f, fs::copy_options::overwrite_existing, ec);
    if (ec) throw core::ConfigError("report: cannot copy " + from_dir + "/" + f + " to " + out + ": " + ec.message());
  };
  copy(mdir, "master.csv");
  copy(mdir, "master.json");
  copy(mdir, "master.log");
  copy(sdir, "slave.csv");
  copy(sdir, "slave.json");
  copy(sdir, "slave.log");
  // The emulator's account, when its files were copied beside either node's (it ran on a third
  // host, or on one of the two): metrics.json's `netem` and the traces.
  for (const char* f : {"netem.json", "netem_m2s.csv", "netem_s2m.csv", "link_m2s.csv", "link_s2m.csv"}) {
    copy(has(mdir, f) ? mdir : sdir, f);
  }
  fs::copy_file(cfg_path, fs::path(out) / "config.yaml", fs::copy_options::overwrite_existing, ec);
  if (ec) throw core::ConfigError("report: cannot copy " + cfg_path + ": " + ec.message());
  const setup::ExperimentConfig cfg = setup::load_experiment(out + "/config.yaml", {});
  nlohmann::json m = compute_metrics(out, cfg, /*is_virtual=*/false);
  explain(m, out, cfg, end_from_summaries(out));
  m["merged_from"] = {{"master", fs::absolute(mdir).string()}, {"slave", fs::absolute(sdir).string()}};
  core::write_file_atomic(out + "/metrics.json", m.dump(2) + "\n");
  if (!quiet) std::fputs(format_summary(m, out).c_str(), stdout);
  std::fflush(stdout);  // before the plotting script writes to the same stream
  return out;
}

int make_report(const std::vector<std::string>& dirs, const std::string& out, const std::string& bin_dir) {
  for (const auto& d : dirs) {
    if (!fs::is_directory(d)) throw core::ConfigError("report: '" + d + "' is not a directory (expected a run or sweep directory)");
  }
  if (dirs.size() == 2 && is_node_pair(dirs[0], dirs[1])) {
    const std::string run = merge_node_pair(dirs[0], dirs[1], out);
    return run_script({run}, bin_dir);
  }
  std::vector<std::string> args = dirs;
  if (!out.empty()) {
    args.push_back("--out");
    args.push_back(out);
  }
  return run_script(args, bin_dir);
}

}  // namespace teleop::metrics
