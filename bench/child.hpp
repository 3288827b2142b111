#pragma once
// A child process a bench started, always ended by its PID (never by name): SIGTERM, then SIGKILL
// after a grace period, and reaped. One copy for bench-rtt, bench-netem and bench-view.
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>

#include <chrono>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "teleop/runner/process.hpp"

namespace teleop::bench {

struct Child {
  pid_t pid = -1;
  Child() = default;
  explicit Child(pid_t p) : pid(p) {}
  Child(Child&& o) noexcept : pid(std::exchange(o.pid, -1)) {}
  Child& operator=(Child&& o) noexcept {
    stop();
    pid = std::exchange(o.pid, -1);
    return *this;
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// SIGTERM, then SIGKILL if it has not gone within `grace`; reaps it. Returns the waitpid
  /// status, or -1 when there was no child.
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000)) {
    if (pid <= 0) return -1;
    kill(pid, SIGTERM);
    int st = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      if (waitpid(pid, &st, WNOHANG) == pid) break;
      if (std::chrono::steady_clock::now() - t0 > grace) {
        kill(pid, SIGKILL);
        waitpid(pid, &st, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    pid = -1;
    return st;
  }
  /// Waits up to `bound` for it to end; true when it exited normally (any code), false when it
  /// was killed by a signal or had to be stopped after `bound`.
  bool wait_exit(std::chrono::milliseconds bound) {
    const auto end = std::chrono::steady_clock::now() + bound;
    int status = 0;
    while (pid > 0) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status);
      }
      if (std::chrono::steady_clock::now() > end) {
        stop();
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  /// True while it has not ended; an ended child is reaped (and pid becomes -1).
  bool running() {
    if (pid <= 0) return false;
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) != pid) return true;
    pid = -1;
    return false;
  }
  ~Child() { stop(); }
};

/// runner::spawn_process (output to `log_path`, optionally inside network namespace `netns`).
inline Child spawn(const std::vector<std::string>& args, const std::string& log_path, const std::string& netns = "") {
  return Child(teleop::runner::spawn_process(args.at(0), {args.begin() + 1, args.end()}, log_path, netns));
}

}  // namespace teleop::bench
