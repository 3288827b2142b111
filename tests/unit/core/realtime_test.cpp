#include "teleop/core/realtime.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <thread>

#include "teleop/core/error.hpp"

namespace core = teleop::core;

namespace {
// Real-time settings stick to a thread, so each case runs on a fresh thread that then exits.
core::RealtimeReport apply_on_fresh_thread(const core::RealtimeOptions& o, int* cpu_after = nullptr) {
  core::RealtimeReport r;
  std::thread t([&] {
    r = core::apply_realtime(o);
    if (cpu_after) *cpu_after = sched_getcpu();
  });
  t.join();
  return r;
}
core::RealtimeOptions nothing() {
  core::RealtimeOptions o;
  o.fifo = false;
  o.lock_memory = false;
  o.cpu = -1;
  o.timer_slack_ns = 0;
  return o;
}
}  // namespace

TEST(Realtime, ImpossibleOptionsAreRejectedByKey) {
  for (int p : {0, 100, -3}) {
    auto o = nothing();
    o.fifo = true;
    o.priority = p;
    try {
      core::apply_realtime(o);
      FAIL() << "accepted priority " << p;
    } catch (const core::ParamError& e) {
      EXPECT_EQ(e.key(), "priority");
    }
  }
  auto o = nothing();
  o.cpu = -2;
  try {
    core::apply_realtime(o);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "cpu");
  }
}

TEST(Realtime, FifoIsAppliedOrClearlyRefused) {
  auto o = nothing();
  o.fifo = true;
  o.priority = 10;
  const auto r = apply_on_fresh_thread(o);
  if (r.fifo_applied) {
    EXPECT_EQ(r.policy, SCHED_FIFO);
    EXPECT_EQ(r.priority, 10);
    EXPECT_EQ(r.policy_string(), "SCHED_FIFO/10");
    EXPECT_TRUE(r.ok()) << r.warning;
  } else {
    // Unprivileged run: one readable line saying what happened and how to fix it.
    EXPECT_NE(r.warning.find("SCHED_FIFO refused (E"), std::string::npos) << r.warning;
    EXPECT_NE(r.warning.find("CAP_SYS_NICE"), std::string::npos);
    EXPECT_EQ(r.policy, SCHED_OTHER);
  }
}

TEST(Realtime, TimerSlackIsReadBack) {
  auto o = nothing();
  o.timer_slack_ns = 1;
  const auto r = apply_on_fresh_thread(o);
  EXPECT_TRUE(r.timer_slack_applied);
  EXPECT_EQ(r.timer_slack_ns, 1);
  EXPECT_TRUE(r.ok()) << r.warning;
  EXPECT_EQ(r.policy_string(), "SCHED_OTHER");
}

TEST(Realtime, NothingRequestedIsNotAWarning) {
  const auto r = apply_on_fresh_thread(nothing());
  EXPECT_TRUE(r.ok());
  EXPECT_FALSE(r.fifo_applied);
  EXPECT_FALSE(r.memory_locked);
  EXPECT_FALSE(r.affinity_applied);
  EXPECT_EQ(r.cpu, -1);
}

TEST(Realtime, PinsToAnAllowedCpu) {
  cpu_set_t allowed;
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  int first = 0;
  while (!CPU_ISSET(first, &allowed)) ++first;
  auto o = nothing();
  o.cpu = first;
  int cpu_after = -1;
  const auto r = apply_on_fresh_thread(o, &cpu_after);
  ASSERT_TRUE(r.affinity_applied) << r.warning;
  EXPECT_EQ(r.cpu, first);
  EXPECT_EQ(cpu_after, first);
}

TEST(Realtime, ImpossibleCpuIsAWarningNotACrash) {
  auto o = nothing();
  o.cpu = 100000;
  const auto r = apply_on_fresh_thread(o);
  EXPECT_FALSE(r.affinity_applied);
  EXPECT_NE(r.warning.find("CPU 100000 refused (EINVAL)"), std::string::npos) << r.warning;
}

TEST(Realtime, MemoryLockIsAppliedOrClearlyRefused) {
  // mlockall affects the whole process: do it in a child so the test binary is unaffected.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto o = nothing();
    o.lock_memory = true;
    const auto r = core::apply_realtime(o);
    if (r.memory_locked && r.ok()) _exit(0);
    if (!r.memory_locked && r.warning.find("mlockall refused (E") != std::string::npos) _exit(1);
    _exit(2);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 2) << "report inconsistent with mlockall's outcome";
}

TEST(Realtime, ErrnoNames) {
  EXPECT_EQ(core::errno_name(EPERM), "EPERM");
  EXPECT_EQ(core::errno_name(ENOMEM), "ENOMEM");
}
