#include "teleop/dds/threads.hpp"

#include <pthread.h>
#include <sched.h>

#include <filesystem>
#include <fstream>
#include <system_error>

namespace teleop::dds {

const std::vector<std::string>& cyclone_realtime_thread_names() {
  static const std::vector<std::string> names{"recv", "dq.user", "dq.builtins", "tev", "lease"};
  return names;
}

namespace {
void* scratch(void*) { return nullptr; }
}  // namespace

bool fifo_threads_permitted(int priority) {
  if (priority < sched_get_priority_min(SCHED_FIFO) || priority > sched_get_priority_max(SCHED_FIFO)) return false;
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return false;
  sched_param sp{};
  sp.sched_priority = priority;
  bool ok = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED) == 0 &&
            pthread_attr_setschedpolicy(&attr, SCHED_FIFO) == 0 && pthread_attr_setschedparam(&attr, &sp) == 0;
  if (ok) {
    pthread_t t;
    // EPERM here is exactly what would make Cyclone abort.
    ok = pthread_create(&t, &attr, &scratch, nullptr) == 0;
    if (ok) pthread_join(t, nullptr);
  }
  pthread_attr_destroy(&attr);
  return ok;
}

std::vector<ThreadSched> thread_schedules() {
  std::vector<ThreadSched> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    ThreadSched t;
    try {
      t.tid = std::stoi(e.path().filename().string());
    } catch (const std::exception&) {
      continue;  // not a task id
    }
    std::ifstream comm(e.path() / "comm");
    std::getline(comm, t.name);
    sched_param sp{};
    t.policy = sched_getscheduler(t.tid);
    if (t.policy < 0) continue;  // the thread has just exited
    t.policy &= ~SCHED_RESET_ON_FORK;
    if (sched_getparam(t.tid, &sp) == 0) t.priority = sp.sched_priority;
    out.push_back(t);
  }
  return out;
}

}  // namespace teleop::dds
