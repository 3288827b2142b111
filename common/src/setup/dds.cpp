#include "teleop/setup/dds.hpp"

#include <spdlog/spdlog.h>

#include <fstream>
#include <iterator>

#include "teleop/core/error.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/security.hpp"
#include "teleop/dds/threads.hpp"

namespace teleop::setup {

Partitions partitions_for(const ExperimentConfig& cfg) {
  const std::string base = "teleop/" + std::to_string(cfg.session_id) + "/";
  Partitions p;
  // A relay bridges .tx to .rx; a link-mode emulator is a wire the nodes do not see.
  const bool relay = cfg.network.enabled && cfg.network.mode == NetworkMode::Relay;
  p.m2s_tx = base + (relay ? "m2s.tx" : "m2s");
  p.m2s_rx = base + (relay ? "m2s.rx" : "m2s");
  p.s2m_tx = base + (relay ? "s2m.tx" : "s2m");
  p.s2m_rx = base + (relay ? "s2m.rx" : "s2m");
  p.control = base + "control";
  return p;
}

std::string cyclone_xml_for(const ExperimentConfig& cfg, Participant who) {
  const std::string_view role = who == Participant::Tool ? std::string_view{} : to_string(who);
  if (cfg.dds.profile == DdsProfile::File) {
    std::ifstream in(cfg.dds.config_file);
    if (!in) throw core::ConfigError::at("dds.config_file", "cannot open '" + cfg.dds.config_file + "'");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  dds::NetConfig n;
  n.localhost_only = cfg.dds.profile == DdsProfile::Localhost;
  n.interface = cfg.dds.interface;
  n.allow_multicast = cfg.dds.profile == DdsProfile::Lan;
  n.peers = cfg.dds.peers;
  if (cfg.dds.bind_interface) n.bind_device = cfg.dds.interface;
  // Only for the nodes: the relay sets its own policy before creating its participant and
  // Cyclone's threads inherit it (relay.cpp); other callers (benchmarks) keep Cyclone's default.
  if (cfg.dds.realtime_threads && (who == Participant::Master || who == Participant::Slave)) {
    if (dds::fifo_threads_permitted(cfg.dds.thread_priority)) {
      n.thread_fifo_priority = cfg.dds.thread_priority;
    } else {
      // Asking anyway would make Cyclone abort the process (threads.hpp).
      spdlog::info("{}: Cyclone's threads stay SCHED_OTHER: this process may not use SCHED_FIFO {} "
                   "(root, CAP_SYS_NICE or RLIMIT_RTPRIO needed; dds.realtime_threads: false silences this)",
                   role, cfg.dds.thread_priority);
    }
  }
  if (cfg.dds.security.enabled()) {
    std::string id = cfg.dds.security.identity;
    if (id == "auto") {
      if (role.empty()) throw core::ConfigError::at("dds.security.identity", "auto needs the node's role; name an identity");
      id = std::string(role);
    }
    n.security = dds::security_from_dir(cfg.dds.security.dir, id);
    n.security.plugin_dir = cfg.dds.security.plugin_dir;
  }
  return dds::cyclone_config_xml(n);
}

}  // namespace teleop::setup
