#pragma once
// A live node process: real DDS, real clock (PeriodicLoop on CLOCK_MONOTONIC), CSV log with a
// writer thread, and a summary JSON at the end. teleop-master / teleop-slave are thin wrappers.
#include <atomic>
#include <string>
#include <string_view>

#include "teleop/node/experiment.hpp"

namespace teleop::node {

/// Partition names of one run. Without an emulator tx and rx of a direction are the same name.
struct Partitions {
  std::string m2s_tx, m2s_rx, s2m_tx, s2m_rx, control;
};
Partitions partitions_for(const ExperimentConfig& cfg);

/// The Cyclone XML for the configured profile (localhost, lan, peers, or a user file), with
/// Cyclone's threads SCHED_FIFO for the roles master and slave (dds.realtime_threads, when this
/// process may) and, with dds.security.dir, the security block for identity `role` (master,
/// slave, netem) or the named dds.security.identity. Throws core::ConfigError naming the key or
/// the missing file.
std::string cyclone_xml_for(const ExperimentConfig& cfg, std::string_view role = {});

/// Installs SIGINT/SIGTERM handlers: the first sets the returned flag (clean stop: safe state,
/// logs closed), a second one exits at once with code 130 (logs stay line-complete).
std::atomic<bool>& install_stop_signals();

/// Runs one node until duration_s has elapsed, a stop message arrives, or `stop` is set.
/// Writes DIR/<role>.csv and DIR/<role>.json. Returns the process exit code (0 ok, 1 failed).
int run_live_node(Role role, const ExperimentConfig& cfg, const std::string& out_dir, std::atomic<bool>& stop);

}  // namespace teleop::node
