// spawn_process: output goes to the log, stdin is /dev/null, failures are ConfigErrors, and a
// child started in a network namespace sees that namespace's interfaces.
#include "teleop/runner/process.hpp"

#include <gtest/gtest.h>

#include "capability.hpp"
#include "temp_dir.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "teleop/core/error.hpp"

namespace {

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int wait_exit(pid_t pid) {
  int st = 0;
  if (::waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

struct Tmp : teleop::test_support::TempDir {
  Tmp() : TempDir("proc") {}
  const std::string dir = str();
};

}  // namespace

TEST(SpawnProcess, OutputAndErrorsGoToTheLogAndStdinIsEmpty) {
  Tmp t;
  const std::string log = t.dir + "/x.log";
  const pid_t pid = teleop::runner::spawn_process("/bin/sh", {"-c", "echo out; echo err >&2; cat; echo rc=$?"}, log);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(wait_exit(pid), 0);
  EXPECT_EQ(slurp(log), "out\nerr\nrc=0\n");  // `cat` returned at once: stdin is /dev/null
}

TEST(SpawnProcess, AMissingProgramOrNamespaceIsAConfigError) {
  Tmp t;
  EXPECT_THROW(teleop::runner::spawn_process("/nonexistent/prog", {}, t.dir + "/a.log"), teleop::core::ConfigError);
  try {
    teleop::runner::spawn_process("/bin/true", {}, t.dir + "/b.log", "teleop-no-such-ns");
    FAIL() << "started in a namespace that does not exist";
  } catch (const teleop::core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("teleop-no-such-ns"), std::string::npos) << e.what();
  }
}

TEST(SpawnProcess, AChildInANamespaceSeesOnlyThatNamespace) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  const std::string ns = "tp" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("ip netns add " + ns).c_str()), 0);
  Tmp t;
  const std::string log = t.dir + "/ns.log";
  const pid_t pid = teleop::runner::spawn_process("/bin/sh", {"-c", "tail -n +3 /proc/net/dev | cut -d: -f1 | tr -d ' '"}, log, ns);
  const int rc = pid > 0 ? wait_exit(pid) : -1;
  std::system(("ip netns del " + ns).c_str());
  EXPECT_EQ(rc, 0);
  // /proc/net follows the reader's network namespace (/sys/class/net would follow the mount).
  EXPECT_EQ(slurp(log), "lo\n");  // a fresh namespace has only its loopback
}
