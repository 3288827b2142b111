#pragma once
// Starting the node and emulator processes: one place for `teleop run`, the benchmarks and the
// tests. stdout and stderr go to a log file, stdin reads /dev/null (a child never waits on a
// terminal). With a network namespace name (one under /run/netns, as `ip netns add` makes) the
// child joins it before exec: fork + setns + execve, async-signal-safe calls only after fork.
#include <sys/types.h>

#include <string>
#include <vector>

namespace teleop::runner {

/// Starts `exe args...`; returns its PID. Throws core::ConfigError when it cannot start (no such
/// file, namespace missing). A child that could not join the namespace exits 126, one whose exec
/// failed 127.
pid_t spawn_process(const std::string& exe, const std::vector<std::string>& args, const std::string& log_path,
                    const std::string& netns = "");

}  // namespace teleop::runner
