#pragma once
// Runs the project's executables as a user would and reads what they wrote.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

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

}  // namespace harness
