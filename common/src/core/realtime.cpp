#include "teleop/core/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <utility>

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

CpuLatencyRequest::CpuLatencyRequest(int latency_us, const std::string& path) : latency_us_(latency_us) {
  require_range("cpu_latency_us", latency_us, -1, kMaxCpuLatency_us);
  if (latency_us < 0) return;
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  int err = fd < 0 ? errno : 0;
  if (fd >= 0) {
    // The device takes the value as a binary s32; a short write would be a different request.
    const std::int32_t v = latency_us;
    ssize_t n = -1;
    do {
      n = ::write(fd, &v, sizeof(v));
    } while (n < 0 && errno == EINTR);
    if (n != static_cast<ssize_t>(sizeof(v))) {
      err = n < 0 ? errno : EIO;
      ::close(fd);
      fd = -1;
    }
  }
  if (fd >= 0) {
    fd_ = fd;
    return;
  }
  warning_ = "CPU latency request of " + std::to_string(latency_us) + " us on " + path + " refused (" +
             errno_name(err) + "): idle CPUs may sleep deeply and wake-ups be hundreds of us late — run as root, or set "
             "realtime.cpu_latency_us: -1 to make no request";
}

CpuLatencyRequest::~CpuLatencyRequest() {
  if (fd_ >= 0) ::close(fd_);  // the kernel drops the request with the descriptor
}

CpuLatencyRequest::CpuLatencyRequest(CpuLatencyRequest&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)), latency_us_(std::exchange(o.latency_us_, -1)), warning_(std::move(o.warning_)) {}

CpuLatencyRequest& CpuLatencyRequest::operator=(CpuLatencyRequest&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(o.fd_, -1);
    latency_us_ = std::exchange(o.latency_us_, -1);
    warning_ = std::move(o.warning_);
  }
  return *this;
}

std::string CpuLatencyRequest::describe() const {
  if (held()) return "cpu latency " + std::to_string(latency_us_) + " us";
  if (latency_us_ < 0) return "cpu latency not requested";
  return "cpu latency refused";
}

namespace {
std::string cpu_list(const cpu_set_t& set) {
  std::string out;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    int e = c;
    while (e + 1 < CPU_SETSIZE && CPU_ISSET(e + 1, &set)) ++e;
    if (!out.empty()) out += ",";
    out += e == c ? std::to_string(c) : std::to_string(c) + "-" + std::to_string(e);
    c = e;
  }
  return out;
}
}  // namespace

ScopedCpuAvoidance::ScopedCpuAvoidance(const std::vector<int>& avoid_cpus) {
  cpu_set_t old;
  CPU_ZERO(&old);
  if (pthread_getaffinity_np(pthread_self(), sizeof old, &old) != 0) return;
  cpus_ = cpu_list(old);
  cpu_set_t now = old;
  for (const int c : avoid_cpus) {
    if (c >= 0 && c < CPU_SETSIZE) CPU_CLR(c, &now);
  }
  if (CPU_COUNT(&now) == 0 || CPU_EQUAL(&now, &old)) return;
  if (pthread_setaffinity_np(pthread_self(), sizeof now, &now) != 0) return;
  old_.assign(reinterpret_cast<const unsigned char*>(&old), reinterpret_cast<const unsigned char*>(&old) + sizeof old);
  applied_ = true;
  cpus_ = cpu_list(now);
}

ScopedCpuAvoidance::~ScopedCpuAvoidance() {
  if (!applied_) return;
  cpu_set_t old;
  std::memcpy(&old, old_.data(), sizeof old);
  (void)pthread_setaffinity_np(pthread_self(), sizeof old, &old);  // best effort, as the pin was
}

}  // namespace teleop::core
