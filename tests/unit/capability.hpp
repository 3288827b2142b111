#pragma once
// One skip policy for tests that need something of the host: root, network namespaces, a tool on
// PATH (iproute2's `ip`), tc's distribution tables, SCHED_FIFO (probes next to what they probe:
// netns_fixture.hpp, net/test_util.hpp). Each probe returns "" when the
// capability is there, else the reason it is not. TELEOP_REQUIRE_CAPABILITY(probe) then
//   - under CI=true FAILS the test, naming what is missing: CI runs as root with the project's
//     dependencies installed (scripts/install-deps.sh), so a missing capability there is a broken
//     runner, and a suite that skipped would stay green while testing nothing;
//   - elsewhere (a developer machine, not root, a container without netns) SKIPS with the reason.
// Used by the unit tests and, through ../unit/, by the integration tests.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

namespace teleop::test_support {

/// True when the environment says this is the CI run (CI=true, as GitHub/GitLab and .ci/run set it).
inline bool in_ci() {
  const char* v = std::getenv("CI");
  return v != nullptr && std::string(v) == "true";
}

inline std::string need_root(const std::string& what) {
  if (::geteuid() == 0) return "";
  return "not root: " + what + " needs root";
}

/// The full path of `tool` on PATH, or "" when there is none.
inline std::string find_on_path(const std::string& tool) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return "";
  std::string p = path;
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t colon = p.find(':', start);
    const std::string dir = p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    if (!dir.empty()) {
      const std::string cand = dir + "/" + tool;
      if (::access(cand.c_str(), X_OK) == 0) return cand;
    }
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return "";
}

inline std::string need_tool(const std::string& tool, const std::string& package) {
  if (!find_on_path(tool).empty()) return "";
  return "`" + tool + "` not found on PATH (package " + package + ")";
}

/// Runs argv (argv[0] looked up on PATH) with its output discarded; its exit code, or -1.
inline int run_quiet(const std::vector<std::string>& argv) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    ::execvp(a[0], a.data());
    ::_exit(127);
  }
  int st = 0;
  if (::waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/// Named network namespaces (`ip netns add`): root, iproute2 and the kernel's consent, probed once
/// with a namespace made and deleted again.
inline std::string need_named_netns() {
  static const std::string why = [] {
    if (auto r = need_root("`ip netns add`"); !r.empty()) return r;
    if (auto t = need_tool("ip", "iproute2"); !t.empty()) return t;
    const std::string probe = "capprobe" + std::to_string(::getpid() % 1000000);
    if (const int rc = run_quiet({"ip", "netns", "add", probe}); rc != 0) {
      return "`ip netns add " + probe + "` refused (exit " + std::to_string(rc) + "): no network namespace support";
    }
    (void)run_quiet({"ip", "netns", "del", probe});
    return std::string();
  }();
  return why;
}

/// For a test that runs a part only when the capability is there: true when `why` is "" (the probe
/// passed); otherwise a failure under CI=true, else a printed note that the part did not run.
inline bool has_capability(const std::string& why) {
  if (why.empty()) return true;
  if (in_ci()) {
    ADD_FAILURE() << "CI=true, but " << why << ": the CI runner must provide it";
  } else {
    std::cout << "[ part skipped ] " << why << "\n";
  }
  return false;
}

}  // namespace teleop::test_support

/// Skips (developer machine) or fails (CI=true) the current test when `probe` (an expression
/// returning "" or the reason) names a missing capability. Use in a test body or SetUp().
#define TELEOP_REQUIRE_CAPABILITY(probe)                                                               \
  do {                                                                                                 \
    const std::string why_ = (probe);                                                                  \
    if (!why_.empty()) {                                                                               \
      if (::teleop::test_support::in_ci()) {                                                           \
        FAIL() << "CI=true, but " << why_ << ": the CI runner must provide it (root, iproute2; "        \
               << "scripts/install-deps.sh)";                                                          \
      }                                                                                                \
      std::cout << "[ skipped  ] " << why_ << "\n";                                                    \
      GTEST_SKIP() << why_;                                                                            \
    }                                                                                                  \
  } while (0)
