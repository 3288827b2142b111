#pragma once
// Cyclone DDS 0.10 XML configuration for a run, handed to Participant (dds_create_domain) or
// written to a file for CYCLONEDDS_URI. Example profiles: deploy/cyclone/*.xml.
//
// Measured here (Cyclone 0.10.2, Linux, lo without the MULTICAST flag):
//  - localhost: <NetworkInterface name="lo"/> + AllowMulticast false + Peer 127.0.0.1 +
//    ParticipantIndex auto works between processes. Leaving multicast on with lo pinned makes
//    Cyclone log "not multicast-capable: disabling multicast" and still fall back to unicast, so
//    the profile says it explicitly and keeps every packet on 127.0.0.1.
//  - unicast peers need ParticipantIndex auto (a fixed port per participant) for discovery to
//    find the other side; MaxAutoParticipantIndex bounds participants per domain per host.
#include <string>
#include <string_view>
#include <vector>

#include "teleop/dds/security.hpp"

namespace teleop::dds {

struct NetConfig {
  std::string interface;           ///< name ("eth0") or address; empty = Cyclone's own choice
  bool allow_multicast = true;     ///< SPDP + data over multicast (LAN)
  std::vector<std::string> peers;  ///< unicast discovery peers: "host" or "host:port"
  bool localhost_only = false;     ///< pin lo, no multicast, peer 127.0.0.1 (overrides the above)
  int max_auto_participant_index = 20;  ///< participants per domain per host with unicast discovery
  /// > 0: Cyclone's receive, delivery and timed-event threads (cyclone_realtime_thread_names())
  /// run SCHED_FIFO at this priority, with one receive thread (threads.hpp). The caller checks
  /// fifo_threads_permitted() first: Cyclone aborts the process if it cannot set the class.
  int thread_fifo_priority = 0;
  /// Non-empty: Participant binds the domain's wildcard receive sockets to this interface (name
  /// or address; binding.hpp). localhost_only sets "lo".
  std::string bind_device;
  SecurityConfig security;  ///< enabled(): the <Security> block (authentication, access, crypto)
};

/// Named network profiles, as in deploy/cyclone/: "localhost", "lan" (alias "lan-multicast"),
/// "peers" (alias "unicast-peers": multicast off; fill NetConfig::peers), "default" (nothing
/// pinned: Cyclone's defaults). Throws core::ConfigError naming `dds.profile` otherwise.
NetConfig parse_net_profile(std::string_view name);

/// A complete <CycloneDDS> document for any domain id. Throws core::ConfigError naming the key
/// (dds.interface, dds.peers) for a contradictory or unusable config: localhost_only with a
/// non-loopback interface or peer; multicast off and no peer; characters that are not allowed in
/// an interface name or address; (dds.thread_priority) a priority outside [0, 99];
/// (dds.security.dir, dds.security.plugin_dir) a security file path that cannot go into the XML,
/// or no security plugins found.
std::string cyclone_config_xml(const NetConfig& cfg);

/// The localhost profile's XML (what tests and benchmarks use so no packet leaves 127.0.0.1).
std::string localhost_config_xml();

}  // namespace teleop::dds
