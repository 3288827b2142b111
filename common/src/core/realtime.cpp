#include "teleop/core/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <cerrno>
#include <cstring>

#include "teleop/core/error.hpp"

namespace teleop::core {

namespace {

// Touch this much stack once the memory is locked, so the loop's first deep call does not take a
// page fault. Kept small because the loop may run on a thread with a modest stack.
constexpr std::size_t kPrefaultStackBytes = 32 * 1024;

[[gnu::noinline]] void prefault_stack() {
  volatile unsigned char buf[kPrefaultStackBytes];
  for (std::size_t i = 0; i < sizeof(buf); i += 4096) buf[i] = 0;
  buf[sizeof(buf) - 1] = 0;
}

void append(std::string& warning, const std::string& msg) {
  if (!warning.empty()) warning += "; ";
  warning += msg;
}

const char* policy_name(int policy) {
  switch (policy) {
    case SCHED_OTHER: return "SCHED_OTHER";
    case SCHED_FIFO: return "SCHED_FIFO";
    case SCHED_RR: return "SCHED_RR";
    case SCHED_BATCH: return "SCHED_BATCH";
    case SCHED_IDLE: return "SCHED_IDLE";
    default: return "SCHED_?";
  }
}

}  // namespace

std::string errno_name(int err) {
  // strerrorname_np exists since glibc 2.32 (Debian 12 has 2.36).
  if (const char* n = strerrorname_np(err)) return n;
  return "errno " + std::to_string(err);
}

std::string RealtimeReport::policy_string() const {
  std::string s = policy_name(policy);
  if (policy == SCHED_FIFO || policy == SCHED_RR) s += "/" + std::to_string(priority);
  return s;
}

namespace {

// Each step records what it got in `rep`; a refusal is a warning, never an error.
void pin_cpu(int cpu, RealtimeReport& rep) {
  int err = EINVAL;
  if (cpu < CPU_SETSIZE) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }
  if (err == 0) {
    rep.affinity_applied = true;
    rep.cpu = cpu;
  } else {
    append(rep.warning, "pinning to CPU " + std::to_string(cpu) + " refused (" + errno_name(err) +
                            "): thread not pinned — choose an online CPU allowed by the cpuset (see nproc/taskset -p)");
  }
}

void set_fifo(int priority, RealtimeReport& rep) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (err == 0) {
    rep.fifo_applied = true;
  } else {
    append(rep.warning, "SCHED_FIFO refused (" + errno_name(err) +
                            "): running SCHED_OTHER; wake-up lateness will be worse — run as root or "
                            "grant CAP_SYS_NICE / rtprio in limits.conf");
  }
}

void lock_memory(RealtimeReport& rep) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    rep.memory_locked = true;
    prefault_stack();
  } else {
    const int err = errno;
    append(rep.warning, "mlockall refused (" + errno_name(err) +
                            "): memory not locked, page faults may add latency — run as root or grant "
                            "CAP_IPC_LOCK / raise memlock in limits.conf");
  }
}

void set_timer_slack(long slack_ns, RealtimeReport& rep) {
  if (prctl(PR_SET_TIMERSLACK, static_cast<unsigned long>(slack_ns), 0UL, 0UL, 0UL) == 0) {
    rep.timer_slack_applied = true;
  } else {
    const int err = errno;
    append(rep.warning, "PR_SET_TIMERSLACK " + std::to_string(slack_ns) + " ns refused (" + errno_name(err) +
                            "): default slack (50 us) adds to SCHED_OTHER wake-up lateness");
  }
}

}  // namespace

RealtimeReport apply_realtime(const RealtimeOptions& opt) {
  if (opt.fifo) {
    require_range("priority", opt.priority, sched_get_priority_min(SCHED_FIFO),
                  sched_get_priority_max(SCHED_FIFO));
  }
  if (opt.cpu < -1) throw ParamError("cpu", "value " + std::to_string(opt.cpu) + " must be -1 (no pinning) or a CPU index >= 0");

  RealtimeReport rep;
  // Affinity first: migrating after becoming SCHED_FIFO would briefly compete on the old CPU.
  if (opt.cpu >= 0) pin_cpu(opt.cpu, rep);
  if (opt.fifo) set_fifo(opt.priority, rep);
  if (opt.lock_memory) lock_memory(rep);
  if (opt.timer_slack_ns > 0) set_timer_slack(opt.timer_slack_ns, rep);
  const int slack = prctl(PR_GET_TIMERSLACK, 0UL, 0UL, 0UL, 0UL);
  rep.timer_slack_ns = slack < 0 ? 0 : slack;

  // Read back what the kernel actually granted.
  int policy = 0;
  sched_param sp{};
  if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0) {
    rep.policy = policy;
    rep.priority = sp.sched_priority;
  }
  return rep;
}

}  // namespace teleop::core
