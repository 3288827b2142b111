#pragma once
// What the experiment config means for DDS: the partitions of a run and the Cyclone XML of a
// process. Shared by the nodes (runner) and the relay (emulator).
#include <string>
#include <string_view>

#include "teleop/setup/experiment.hpp"

namespace teleop::setup {

/// Partition names of one run. Without an emulator tx and rx of a direction are the same name.
struct Partitions {
  std::string m2s_tx, m2s_rx, s2m_tx, s2m_rx, control;
};
Partitions partitions_for(const ExperimentConfig& cfg);

/// The Cyclone XML for the configured profile (localhost, lan, peers, or a user file), with
/// Cyclone's threads SCHED_FIFO for the roles master and slave (dds.realtime_threads, when this
/// process may) and, with dds.security.dir, the security block for identity `who` (master,
/// slave, netem; a tool needs a named dds.security.identity) or the named dds.security.identity. Throws core::ConfigError naming the key or
/// the missing file.
std::string cyclone_xml_for(const ExperimentConfig& cfg, Participant who = Participant::Tool);

}  // namespace teleop::setup
