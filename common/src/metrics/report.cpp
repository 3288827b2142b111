#include "teleop/metrics/report.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <filesystem>
#include <vector>

#include "teleop/core/error.hpp"

extern char** environ;

namespace teleop::metrics {
namespace fs = std::filesystem;

int make_report(const std::string& dir, const std::string& bin_dir) {
  if (!fs::is_directory(dir)) throw core::ConfigError("report: '" + dir + "' is not a directory (expected a run or sweep directory)");
  const fs::path bin = bin_dir.empty() ? fs::read_symlink("/proc/self/exe").parent_path() : fs::path(bin_dir);
  const std::string script = (bin / "teleop_report.py").string();
  if (!fs::exists(script)) throw core::ConfigError("report: plotting script '" + script + "' not found (rebuild the project)");
  std::vector<std::string> args = {"python3", script, dir};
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

}  // namespace teleop::metrics
