#include "teleop/dds/config_xml.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "teleop/core/error.hpp"
#include "teleop/dds/binding.hpp"
#include "teleop/dds/threads.hpp"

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

// A path that goes into a file: URI inside the XML: no markup characters, no control characters.
void require_xml_path(const std::string& key, const std::string& path) {
  const bool bad = std::any_of(path.begin(), path.end(), [](unsigned char c) {
    return c < 0x20 || c == '<' || c == '>' || c == '&' || c == '"' || c == '\'';
  });
  if (path.empty() || path[0] != '/' || bad) {
    throw core::ConfigError::at(key, "'" + path + "' must be an absolute path without XML markup characters");
  }
}

void write_security(std::ostringstream& x, const SecurityConfig& s) {
  for (const auto* p : {&s.identity_ca, &s.identity_certificate, &s.private_key, &s.permissions_ca, &s.governance,
                        &s.permissions}) {
    require_xml_path("dds.security.dir", *p);
  }
  std::string dir = s.plugin_dir.empty() ? find_security_plugin_dir() : s.plugin_dir;
  if (dir.empty()) {
    throw core::ConfigError::at(
        "dds.security.plugin_dir",
        "Cyclone's security plugins (libdds_security_auth.so, _ac, _crypto) were not found "
        "next to libddsc (Debian: package libddsc0debian); name their directory");
  }
  require_xml_path("dds.security.plugin_dir", dir);
  if (dir.back() == '/') dir.pop_back();
  auto lib = [&](const char* name, const char* init, const char* fini) {
    return "<Library path=\"" + dir + "/lib" + name + ".so\" initFunction=\"" + init + "\" finalizeFunction=\"" +
           fini + "\"/>";
  };
  x << "    <Security>\n"
    << "      <Authentication>\n"
    << "        " << lib("dds_security_auth", "init_authentication", "finalize_authentication") << "\n"
    << "        <IdentityCA>file:" << s.identity_ca << "</IdentityCA>\n"
    << "        <IdentityCertificate>file:" << s.identity_certificate << "</IdentityCertificate>\n"
    << "        <PrivateKey>file:" << s.private_key << "</PrivateKey>\n"
    << "      </Authentication>\n"
    << "      <AccessControl>\n"
    << "        " << lib("dds_security_ac", "init_access_control", "finalize_access_control") << "\n"
    << "        <PermissionsCA>file:" << s.permissions_ca << "</PermissionsCA>\n"
    << "        <Governance>file:" << s.governance << "</Governance>\n"
    << "        <Permissions>file:" << s.permissions << "</Permissions>\n"
    << "      </AccessControl>\n"
    << "      <Cryptographic>\n"
    << "        " << lib("dds_security_crypto", "init_crypto", "finalize_crypto") << "\n"
    << "      </Cryptographic>\n"
    << "    </Security>\n";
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
    throw core::ConfigError::at("dds.profile", "unknown network profile '" + std::string(name) +
                            "' (allowed: localhost, lan, lan-multicast, peers, unicast-peers, default)");
  }
  return c;
}

namespace {

// What goes into the XML after the profile's rules: the interface Cyclone uses, the device its
// sockets bind to, the unicast peers and whether multicast is allowed.
struct ResolvedNet {
  std::string iface, bind_device;
  std::vector<std::string> peers;
  bool multicast = false;
};

// Checks the names and the profile's rules (throws core::ConfigError naming the key) and applies
// the localhost profile (lo, the loopback peer, no multicast).
ResolvedNet resolve_net(const NetConfig& cfg) {
  ResolvedNet r{cfg.interface, cfg.bind_device, cfg.peers, cfg.allow_multicast};
  if (!r.bind_device.empty() && !plain_token(r.bind_device)) {
    throw core::ConfigError::at("dds.interface", "'" + r.bind_device + "' is not an interface name or address");
  }
  if (!r.iface.empty() && !plain_token(r.iface)) {
    throw core::ConfigError::at("dds.interface", "'" + r.iface + "' is not an interface name or address");
  }
  for (const auto& p : r.peers) {
    if (!plain_token(p)) throw core::ConfigError::at("dds.peers", "'" + p + "' is not a host, address or host:port");
  }
  if (cfg.localhost_only) {
    if (!r.iface.empty() && r.iface != "lo" && r.iface != "127.0.0.1") {
      throw core::ConfigError::at("dds.interface", "'" + r.iface + "' contradicts the localhost profile (use lo)");
    }
    for (const auto& p : r.peers) {
      if (!is_loopback(p)) throw core::ConfigError::at("dds.peers", "'" + p + "' is not a loopback address (localhost profile)");
    }
    r.iface = "lo";
    r.bind_device = "lo";
    // lo has no MULTICAST flag: Cyclone would disable multicast itself; say so explicitly and
    // discover through the loopback unicast peer instead.
    r.multicast = false;
    if (std::find(r.peers.begin(), r.peers.end(), "127.0.0.1") == r.peers.end()) r.peers.insert(r.peers.begin(), "127.0.0.1");
  }
  if (!r.multicast && r.peers.empty()) {
    throw core::ConfigError::at("dds.peers", "multicast is off, so at least one unicast peer is needed for discovery");
  }
  return r;
}

void write_discovery(std::ostringstream& x, const std::vector<std::string>& peers, int max_auto_participant_index) {
  x << "    <Discovery>\n";
  if (!peers.empty()) {
    // Unicast discovery probes the ports of participant indices 0..Max on each peer: every
    // participant needs an index of its own.
    x << "      <ParticipantIndex>auto</ParticipantIndex>\n"
      << "      <MaxAutoParticipantIndex>" << max_auto_participant_index << "</MaxAutoParticipantIndex>\n"
      << "      <Peers>\n";
    for (const auto& p : peers) x << "        <Peer address=\"" << p << "\"/>\n";
    x << "      </Peers>\n";
  }
  x << "    </Discovery>\n";
}

void write_threads(std::ostringstream& x, int fifo_priority) {
  if (fifo_priority <= 0) return;
  // "recvUC"/"recvMC" cannot be configured in 0.10 (threads.hpp): one receive thread does it all.
  x << "    <Internal>\n"
    << "      <MultipleReceiveThreads>false</MultipleReceiveThreads>\n"
    << "    </Internal>\n"
    << "    <Threads>\n";
  for (const auto& name : cyclone_realtime_thread_names()) {
    x << "      <Thread name=\"" << name << "\"><Scheduling><Class>realtime</Class><Priority>" << fifo_priority
      << "</Priority></Scheduling></Thread>\n";
  }
  x << "    </Threads>\n";
}

}  // namespace

std::string cyclone_config_xml(const NetConfig& cfg) {
  core::require_range("dds.max_auto_participant_index", cfg.max_auto_participant_index, 0, 100);
  core::require_range("dds.thread_priority", cfg.thread_fifo_priority, 0, 99);
  const ResolvedNet net = resolve_net(cfg);

  std::ostringstream x;
  // Read by Participant (binding.hpp); Cyclone ignores comments.
  if (!net.bind_device.empty()) x << kBindDeviceMarker << net.bind_device << " -->\n";
  x << "<CycloneDDS>\n"
    << "  <Domain id=\"any\">\n"
    << "    <General>\n";
  if (!net.iface.empty()) {
    x << "      <Interfaces>\n"
      << "        <NetworkInterface " << (looks_like_address(net.iface) ? "address" : "name") << "=\"" << net.iface
      << "\"/>\n"
      << "      </Interfaces>\n";
  }
  x << "      <AllowMulticast>" << (net.multicast ? "default" : "false") << "</AllowMulticast>\n"
    << "    </General>\n";
  write_discovery(x, net.peers, cfg.max_auto_participant_index);
  write_threads(x, cfg.thread_fifo_priority);
  if (cfg.security.enabled()) write_security(x, cfg.security);
  x << "  </Domain>\n"
    << "</CycloneDDS>\n";
  return x.str();
}

std::string localhost_config_xml() { return cyclone_config_xml(parse_net_profile("localhost")); }

}  // namespace teleop::dds
