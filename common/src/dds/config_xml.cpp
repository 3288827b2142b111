#include "teleop/dds/config_xml.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "teleop/core/error.hpp"

namespace teleop::dds {

namespace {

// Interface names and addresses ("eth0", "veth-m", "192.168.1.2", "fe80::1%eth0", "[::1]:7410",
// "host.example"): anything else (spaces, quotes, angle brackets) is a typo, and would also
// break the XML.
bool plain_token(const std::string& s) {
  if (s.empty() || s.size() > 255) return false;
  return std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '-' || c == '_' || c == ':' || c == '%' || c == '[' || c == ']' ||
           c == '@';
  });
}

bool looks_like_address(const std::string& s) {
  if (s.find(':') != std::string::npos) return true;  // IPv6
  return !s.empty() && std::isdigit(static_cast<unsigned char>(s[0])) && s.find('.') != std::string::npos;
}

bool is_loopback(const std::string& host_port) {
  std::string h = host_port;
  if (h.rfind("127.", 0) == 0 || h == "localhost" || h.rfind("localhost:", 0) == 0) return true;
  return h == "::1" || h.rfind("[::1]", 0) == 0;
}

}  // namespace

NetConfig parse_net_profile(std::string_view name) {
  NetConfig c;
  if (name == "localhost") {
    c.localhost_only = true;
    c.allow_multicast = false;
  } else if (name == "lan" || name == "lan-multicast") {
    c.allow_multicast = true;
  } else if (name == "peers" || name == "unicast-peers") {
    c.allow_multicast = false;
  } else if (name == "default") {
    // nothing pinned
  } else {
    throw core::ConfigError("dds.profile: unknown network profile '" + std::string(name) +
                            "' (allowed: localhost, lan, lan-multicast, peers, unicast-peers, default)");
  }
  return c;
}

std::string cyclone_config_xml(const NetConfig& cfg) {
  core::require_range("dds.max_auto_participant_index", cfg.max_auto_participant_index, 0, 100);
  std::string iface = cfg.interface;
  std::vector<std::string> peers = cfg.peers;
  bool multicast = cfg.allow_multicast;

  if (!iface.empty() && !plain_token(iface)) {
    throw core::ConfigError("dds.interface: '" + iface + "' is not an interface name or address");
  }
  for (const auto& p : peers) {
    if (!plain_token(p)) throw core::ConfigError("dds.peers: '" + p + "' is not a host, address or host:port");
  }
  if (cfg.localhost_only) {
    if (!iface.empty() && iface != "lo" && iface != "127.0.0.1") {
      throw core::ConfigError("dds.interface: '" + iface + "' contradicts the localhost profile (use lo)");
    }
    for (const auto& p : peers) {
      if (!is_loopback(p)) throw core::ConfigError("dds.peers: '" + p + "' is not a loopback address (localhost profile)");
    }
    iface = "lo";
    // lo has no MULTICAST flag: Cyclone would disable multicast itself; say so explicitly and
    // discover through the loopback unicast peer instead.
    multicast = false;
    if (std::find(peers.begin(), peers.end(), "127.0.0.1") == peers.end()) peers.insert(peers.begin(), "127.0.0.1");
  }
  if (!multicast && peers.empty()) {
    throw core::ConfigError("dds.peers: multicast is off, so at least one unicast peer is needed for discovery");
  }

  std::ostringstream x;
  x << "<CycloneDDS>\n"
    << "  <Domain id=\"any\">\n"
    << "    <General>\n";
  if (!iface.empty()) {
    x << "      <Interfaces>\n"
      << "        <NetworkInterface " << (looks_like_address(iface) ? "address" : "name") << "=\"" << iface << "\"/>\n"
      << "      </Interfaces>\n";
  }
  x << "      <AllowMulticast>" << (multicast ? "default" : "false") << "</AllowMulticast>\n"
    << "    </General>\n"
    << "    <Discovery>\n";
  if (!peers.empty()) {
    // Unicast discovery probes the ports of participant indices 0..Max on each peer: every
    // participant needs an index of its own.
    x << "      <ParticipantIndex>auto</ParticipantIndex>\n"
      << "      <MaxAutoParticipantIndex>" << cfg.max_auto_participant_index << "</MaxAutoParticipantIndex>\n"
      << "      <Peers>\n";
    for (const auto& p : peers) x << "        <Peer address=\"" << p << "\"/>\n";
    x << "      </Peers>\n";
  }
  x << "    </Discovery>\n"
    << "  </Domain>\n"
    << "</CycloneDDS>\n";
  return x.str();
}

std::string localhost_config_xml() { return cyclone_config_xml(parse_net_profile("localhost")); }

}  // namespace teleop::dds
