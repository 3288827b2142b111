#include "teleop/dds/threads.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "capability.hpp"
#include "dds_test_util.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/participant.hpp"

namespace teleop::dds {
namespace {

TEST(Threads, PriorityOutsideTheFifoRangeIsNeverPermitted) {
  EXPECT_FALSE(fifo_threads_permitted(0));
  EXPECT_FALSE(fifo_threads_permitted(100));
  EXPECT_FALSE(fifo_threads_permitted(-5));
}

TEST(Threads, SchedulesListThisThread) {
  const auto all = thread_schedules();
  const int me = static_cast<int>(gettid());
  const auto it = std::find_if(all.begin(), all.end(), [&](const ThreadSched& t) { return t.tid == me; });
  ASSERT_NE(it, all.end());
  EXPECT_FALSE(it->name.empty());
}

// Without the privilege the probe must say no: asking Cyclone anyway would abort the process.
TEST(Threads, UnprivilegedProcessIsRefused) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_root("dropping to an unprivileged user to check the refusal"));
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // nobody/nogroup: no CAP_SYS_NICE; RLIMIT_RTPRIO 0 so the unprivileged allowance is none too.
    const rlimit zero{0, 0};
    (void)setrlimit(RLIMIT_RTPRIO, &zero);
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
    _exit(fifo_threads_permitted(70) ? 1 : 0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "an unprivileged process was told it may create SCHED_FIFO threads";
}

// Cyclone's threads name themselves once running: wait (bounded) until `names` all show up.
std::vector<ThreadSched> schedules_once_named(const std::vector<std::string>& names) {
  std::vector<ThreadSched> all;
  for (int i = 0; i < 200; ++i) {  // <= ~1 s
    all = thread_schedules();
    const bool complete = std::all_of(names.begin(), names.end(), [&](const std::string& n) {
      return std::any_of(all.begin(), all.end(), [&](const ThreadSched& t) { return t.name == n; });
    });
    if (complete) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return all;
}

// What the <Threads> section does to a real domain, checked in the kernel's view of the threads.
TEST(Threads, CycloneThreadsRunFifoAtTheConfiguredPriority) {
  TELEOP_REQUIRE_CAPABILITY(fifo_threads_permitted(70) ? std::string()
                                                     : std::string("this process may not create SCHED_FIFO threads "
                                                                   "(root, CAP_SYS_NICE or RLIMIT_RTPRIO needed)"));
  NetConfig n = parse_net_profile("localhost");
  n.thread_fifo_priority = 70;
  Participant pp(test::private_domain(), cyclone_config_xml(n));
  int fifo = 0;
  for (const auto& t : schedules_once_named({"recv", "dq.user", "dq.builtins", "tev"})) {
    if (t.name == "recvUC" || t.name == "recvMC") ADD_FAILURE() << t.name << " exists: it cannot be prioritized";
    const auto& names = cyclone_realtime_thread_names();
    if (std::find(names.begin(), names.end(), t.name) == names.end()) continue;
    EXPECT_EQ(t.policy, SCHED_FIFO) << t.name;
    EXPECT_EQ(t.priority, 70) << t.name;
    ++fifo;
  }
  // recv, dq.user, dq.builtins, tev (0.10.2 has no "lease" thread).
  EXPECT_GE(fifo, 4);
}

TEST(Threads, WithoutTheSectionCycloneThreadsInheritThePolicy) {
  Participant pp(test::private_domain(), localhost_config_xml());
  bool saw_recv = false;
  for (const auto& t : schedules_once_named({"recv"})) {
    if (t.name != "recv") continue;
    saw_recv = true;
    EXPECT_EQ(t.policy, sched_getscheduler(0) & ~SCHED_RESET_ON_FORK);
  }
  EXPECT_TRUE(saw_recv);
}

}  // namespace
}  // namespace teleop::dds
