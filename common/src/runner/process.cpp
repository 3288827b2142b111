#include "teleop/runner/process.hpp"

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "teleop/core/error.hpp"

extern char** environ;

namespace teleop::runner {
namespace {

// In network namespace `netns` (a name under /run/netns): fork, setns, exec. Not posix_spawn: it
// cannot change namespaces. Everything between fork and exec is async-signal-safe.
pid_t spawn_in_netns_impl(const std::string& netns, const std::string& exe, const std::vector<std::string>& args,
                     const std::string& log_path) {
  const std::string ns_path = "/run/netns/" + netns;
  const int ns_fd = ::open(ns_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (ns_fd < 0) throw core::ConfigError("cannot open network namespace '" + ns_path + "': " + std::strerror(errno));
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    ::close(ns_fd);
    throw core::ConfigError("cannot create '" + log_path + "': " + std::strerror(errno));
  }
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setns(ns_fd, CLONE_NEWNET) != 0) _exit(126);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    ::dup2(null_fd, STDIN_FILENO);
    ::execve(exe.c_str(), argv.data(), environ);
    _exit(127);
  }
  const int e = errno;
  ::close(ns_fd);
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  if (pid < 0) throw core::ConfigError("cannot start '" + exe + "': " + std::strerror(e));
  return pid;
}

pid_t spawn_plain(const std::string& exe, const std::vector<std::string>& args, const std::string& log_path) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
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

}  // namespace

pid_t spawn_process(const std::string& exe, const std::vector<std::string>& args, const std::string& log_path,
                    const std::string& netns) {
  return netns.empty() ? spawn_plain(exe, args, log_path) : spawn_in_netns_impl(netns, exe, args, log_path);
}

}  // namespace teleop::runner
