#pragma once
// teleop-netem relay mode: per direction it takes State samples from the `.tx` partition, decides
// each one's fate with net::Channel (the same model virtual-time runs use), holds it in a min-heap
// and republishes it on the `.rx` partition at its release time. A release thread per direction
// sleeps until the earliest release on CLOCK_MONOTONIC (absolute deadline, not sleep granularity),
// so the realised delay is the drawn delay plus the wake-up latency.
//
// Delay anchor: on one host the sender's monotonic stamp is the moment of publication, so the
// delay is counted from it (DDS's own hop latency is absorbed, as netem on the sender's interface
// would); a stamp from another host's clock (in the future, or more than 10 s old) falls back to
// the arrival time at the relay.
//
// Outputs: netem_<dir>.csv (seq, t_recv_s, t_release_s, fate: 0 lost, 1 delivered, 2 duplicate,
// 3 reordered), NetemStats at 10 Hz on the `teleop_netem_stats` topic, netem.json at the end.
#include <atomic>
#include <string>

#include "teleop/node/experiment.hpp"

namespace teleop::node {

struct RelayOptions {
  std::string out_dir;
  bool anchor_sender_stamp = true;
  double stats_hz = 10.0;
};

/// Runs until the master's stop message has been relayed and the queues drained, `stop` is set,
/// or duration + match timeout + 10 s passed. Returns the exit code.
int run_relay(const ExperimentConfig& cfg, const RelayOptions& opt, std::atomic<bool>& stop);

}  // namespace teleop::node
