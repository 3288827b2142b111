#pragma once
// teleop-netem relay mode: per direction it takes State samples from the `.tx` partition, decides
// each one's fate with net::Channel (the same model virtual-time runs use), holds it in a min-heap
// and republishes it on the `.rx` partition at its release time.
//
// Delay anchor: on one host the sender's monotonic stamp is the moment of publication, so the
// delay is counted from it (DDS's own hop into the relay is absorbed, as netem on the sender's
// interface would); a stamp from another host's clock (in the future, or more than 10 s old) falls
// back to the arrival time at the relay. With that anchor the hop OUT of the relay (one DDS
// delivery, tens of µs on localhost) is compensated too (hop_compensation): each release is
// brought forward by the 10th percentile of the recent hops in (same kind of delivery), never
// before the send, never out of the channel's order — so the receiver sees the set delay itself.
// Off, or with the arrival anchor, the receiver sees delay + one DDS hop, as a link under kernel
// netem gives.
//
// Timing path (docs/delay.md has the measurements):
//   - arrivals are taken in a DATA_AVAILABLE listener, i.e. on Cyclone's receive thread: no thread
//     hand-off between the socket and the Channel decision; a copy that is already due (delay 0, or
//     a hop longer than the delay) is written from there at once;
//   - the others wait in a DelayLine; one release thread per direction sleeps on a condition
//     variable (woken when an earlier copy arrives) until `spin_us` before the earliest release,
//     then busy-waits to it (bounded by spin_us) and writes;
//   - SCHED_FIFO (priority 85, when permitted) is applied before the DDS participant exists, so
//     Cyclone's receive threads inherit it, as do the release threads.
//
// Outputs: netem_<dir>.csv (seq, t_recv_s, t_release_s, fate: 0 lost, 1 delivered, 2 duplicate,
// 3 reordered), NetemStats at stats_hz on the `teleop_netem_stats` topic, netem.json at the end:
// per direction received/dropped/duplicated/reordered/released/held_at_exit, the drawn delay
// (release - anchor) percentiles, the hop into the relay (arrival - sender stamp) and the release
// lateness (write - release time), both in µs.
#include <atomic>
#include <string>
#include <vector>

#include "teleop/setup/experiment.hpp"

namespace teleop::emulator {

struct RelayOptions {
  std::string out_dir;
  bool anchor_sender_stamp = true;
  /// Bring releases forward by the estimated hop out (only with anchor_sender_stamp).
  bool hop_compensation = true;
  double stats_hz = 10.0;
  /// Busy-wait this long before each release instead of sleeping to it (0..1000 µs): a sleep's
  /// wake-up latency is what the spin removes. 0 = sleep (futex, then clock_nanosleep) to the end.
  double spin_us = 100.0;
  int priority = 85;  ///< SCHED_FIFO priority when permitted: above the nodes (80)
  int cpu_latency_us = 0;  ///< CPU wake-up latency request held while relaying (core::CpuLatencyRequest); -1 = none
};

/// What `teleop-netem` was given in relay mode: the experiment file, its --set overrides and the
/// --netem-m2s / --netem-s2m words (they override network.m2s / network.s2m).
struct RelayRequest {
  std::string config;
  std::vector<std::string> sets;
  std::string m2s_words, s2m_words;
};

/// The experiment to relay for. Throws core::ConfigError for no config, a bad one, network.mode
/// link (teleop-netem --link's job) or nothing to emulate (no network section and no words).
setup::ExperimentConfig load_relay_config(const RelayRequest& req);

/// Runs until the master's stop message has been relayed and the queues drained, `stop` is set,
/// or duration + match timeout + 10 s passed. Returns the exit code. Throws core::ConfigError for a
/// network spec the Channel cannot emulate, core::ParamError for bad options.
int run_relay(const setup::ExperimentConfig& cfg, const RelayOptions& opt, std::atomic<bool>& stop);

}  // namespace teleop::emulator
