#include "teleop/core/realtime.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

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

namespace {
std::string temp_path(const char* tag) {
  char t[] = "/tmp/teleop-cpulat-XXXXXX";
  const int fd = mkstemp(t);
  if (fd >= 0) close(fd);
  return std::string(t) + tag;
}
// The PM QoS device reads back the machine's effective CPU latency target (a binary s32).
bool read_s32(const std::string& path, std::int32_t& v) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const ssize_t n = read(fd, &v, sizeof(v));
  close(fd);
  return n == static_cast<ssize_t>(sizeof(v));
}
}  // namespace

TEST(CpuLatencyRequest, WritesTheValueAsOneBinaryS32AndHoldsTheFile) {
  const std::string p = temp_path("");
  {
    const core::CpuLatencyRequest r(17, p);
    ASSERT_TRUE(r.held()) << r.warning();
    EXPECT_TRUE(r.warning().empty());
    EXPECT_EQ(r.latency_us(), 17);
    EXPECT_EQ(r.describe(), "cpu latency 17 us");
    std::int32_t v = -1;
    ASSERT_TRUE(read_s32(p, v));
    EXPECT_EQ(v, 17);
  }
  struct stat st{};
  ASSERT_EQ(stat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_size, 4);  // exactly the request, nothing else (the device would reject more)
  std::remove(p.c_str());
}

TEST(CpuLatencyRequest, MinusOneAsksForNothing) {
  const core::CpuLatencyRequest r(-1, "/nonexistent/teleop-cpu-latency");
  EXPECT_FALSE(r.held());
  EXPECT_TRUE(r.warning().empty());
  EXPECT_EQ(r.describe(), "cpu latency not requested");
  const core::CpuLatencyRequest none;
  EXPECT_FALSE(none.held());
  EXPECT_EQ(none.latency_us(), -1);
}

TEST(CpuLatencyRequest, ARefusalIsOneWarningNamingErrnoAndTheKey) {
  const core::CpuLatencyRequest r(0, "/nonexistent/teleop-cpu-latency");
  EXPECT_FALSE(r.held());
  EXPECT_NE(r.warning().find("refused (ENOENT)"), std::string::npos) << r.warning();
  EXPECT_NE(r.warning().find("realtime.cpu_latency_us: -1"), std::string::npos) << r.warning();
  EXPECT_EQ(r.describe(), "cpu latency refused");
}

TEST(CpuLatencyRequest, OutOfRangeIsRejectedByKey) {
  for (int us : {-2, core::kMaxCpuLatency_us + 1}) {
    try {
      const core::CpuLatencyRequest r(us, "/nonexistent/teleop-cpu-latency");
      FAIL() << "accepted " << us;
    } catch (const core::ParamError& e) {
      EXPECT_EQ(e.key(), "cpu_latency_us");
    }
  }
}

TEST(CpuLatencyRequest, MovingHandsOverTheRequest) {
  const std::string p = temp_path("");
  core::CpuLatencyRequest a(5, p);
  ASSERT_TRUE(a.held());
  core::CpuLatencyRequest b(std::move(a));
  EXPECT_TRUE(b.held());
  EXPECT_FALSE(a.held());  // NOLINT(bugprone-use-after-move): the moved-from state is the contract
  core::CpuLatencyRequest c;
  c = std::move(b);
  EXPECT_TRUE(c.held());
  EXPECT_EQ(c.latency_us(), 5);
  std::remove(p.c_str());
}

// The real device: while a request is held the machine's effective target is at most its value
// (the minimum of all holders; another test's node may hold 0 at the same time).
TEST(CpuLatencyRequest, TheKernelAppliesTheRequestWhileItIsHeld) {
  const std::string dev = "/dev/cpu_dma_latency";
  if (access(dev.c_str(), F_OK) != 0) GTEST_SKIP() << dev << " absent: this kernel has no PM QoS CPU latency device";
  if (access(dev.c_str(), W_OK) != 0) GTEST_SKIP() << dev << " not writable: needs root";
  const core::CpuLatencyRequest r(3, dev);
  ASSERT_TRUE(r.held()) << r.warning();
  std::int32_t v = -1;
  ASSERT_TRUE(read_s32(dev, v));
  EXPECT_LE(v, 3);
  EXPECT_GE(v, 0);
}

// A thread created inside the scope inherits the mask without the avoided CPU; the creator's
// mask comes back afterwards.
TEST(ScopedCpuAvoidance, ThreadsStartedMeanwhileStayOffTheAvoidedCpu) {
  cpu_set_t before;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof before, &before), 0);
  if (CPU_COUNT(&before) < 2) GTEST_SKIP() << "fewer than two CPUs allowed: nothing to avoid";
  int first = 0;
  while (!CPU_ISSET(first, &before)) ++first;
  cpu_set_t inside;
  CPU_ZERO(&inside);
  std::string listed;
  {
    const core::ScopedCpuAvoidance avoid({first});
    ASSERT_TRUE(avoid.applied());
    listed = avoid.cpus();
    std::thread([&] { pthread_getaffinity_np(pthread_self(), sizeof inside, &inside); }).join();
  }
  EXPECT_FALSE(CPU_ISSET(first, &inside));
  EXPECT_EQ(CPU_COUNT(&inside), CPU_COUNT(&before) - 1);
  EXPECT_NE(listed.substr(0, std::to_string(first).size() + 1), std::to_string(first) + ",") << listed;
  cpu_set_t after;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof after, &after), 0);
  EXPECT_TRUE(CPU_EQUAL(&after, &before));
}

TEST(ScopedCpuAvoidance, NothingOrEverythingAvoidedChangesNothing) {
  cpu_set_t before;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof before, &before), 0);
  {
    const core::ScopedCpuAvoidance none({});
    EXPECT_FALSE(none.applied());
  }
  std::vector<int> all;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &before)) all.push_back(c);
  }
  const core::ScopedCpuAvoidance every(all);
  EXPECT_FALSE(every.applied()) << "no CPU would be left";
  cpu_set_t now;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof now, &now), 0);
  EXPECT_TRUE(CPU_EQUAL(&now, &before));
}
