#pragma once
// Scheduling of Cyclone DDS's own threads. Under machine load, Cyclone's receive and delivery
// threads (SCHED_OTHER by default) starve and a node whose loop is SCHED_FIFO still sees 50-100 ms
// gaps in the remote samples. cyclone_config_xml() can give them SCHED_FIFO through the domain's
// <Threads> section (NetConfig::thread_fifo_priority).
//
// Measured with 0.10.2: a domain on the localhost profile runs the threads gc, dq.builtins,
// dq.user, tev, recv and recvUC (no "lease" thread). <Threads> accepts only the names recv, tev,
// gc, lease, dq.builtins, xmit.user, dq.user, debmon, fsm: "recvUC"/"recvMC" are rejected
// ("unknown thread", the domain fails), so the generated XML turns MultipleReceiveThreads off and
// all receiving runs on "recv". If the class cannot be set (no CAP_SYS_NICE, RLIMIT_RTPRIO 0),
// pthread_create fails inside Cyclone and it calls abort(): only ask for it when
// fifo_threads_permitted() says so.
#include <string>
#include <vector>

namespace teleop::dds {

/// The Cyclone threads that carry samples and timing (receive, delivery, discovery delivery,
/// timed events: heartbeats, acks, deadline and lease checks). "gc" is left alone.
const std::vector<std::string>& cyclone_realtime_thread_names();

/// Whether this process may create a SCHED_FIFO thread at `priority` (tried on a scratch thread,
/// with the attributes Cyclone uses: explicit scheduling, SCHED_FIFO). false for a priority
/// outside [1, 99].
bool fifo_threads_permitted(int priority);

/// One thread of this process as the kernel reports it (for logs and tests).
struct ThreadSched {
  int tid = 0;
  std::string name;    ///< /proc/self/task/TID/comm
  int policy = 0;      ///< SCHED_OTHER, SCHED_FIFO, ...
  int priority = 0;    ///< real-time priority (0 for SCHED_OTHER)
};
/// Every thread of this process, from /proc/self/task.
std::vector<ThreadSched> thread_schedules();

}  // namespace teleop::dds
