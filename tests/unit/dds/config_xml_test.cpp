#include "teleop/dds/config_xml.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "dds_test_util.hpp"
#include "teleop/core/error.hpp"
#include "teleop/dds/endpoint.hpp"

namespace teleop::dds {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

// Minimal well-formedness check: balanced, properly nested elements, quoted attributes, no
// stray '<' or '&'. Enough to catch a generator slip; Cyclone's own parser is the real judge.
bool well_formed(const std::string& x, std::string* root = nullptr) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  bool seen_root = false;
  while (i < x.size()) {
    if (x[i] == '&') return false;
    if (x[i] != '<') { ++i; continue; }
    const std::size_t end = x.find('>', i);
    if (end == std::string::npos) return false;
    std::string tag = x.substr(i + 1, end - i - 1);
    if (tag.find('<') != std::string::npos) return false;
    i = end + 1;
    if (tag.rfind("?", 0) == 0 || tag.rfind("!--", 0) == 0) continue;
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0) return false;
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1)) return false;
      stack.pop_back();
      continue;
    }
    const bool self_close = tag.back() == '/';
    const std::string name = tag.substr(0, tag.find_first_of(" /"));
    if (stack.empty()) {
      if (seen_root) return false;  // one root element
      seen_root = true;
      if (root) *root = name;
    }
    if (!self_close) stack.push_back(name);
  }
  return seen_root && stack.empty();
}

TEST(ConfigXml, LocalhostPinsLoopbackWithUnicastDiscovery) {
  const std::string x = localhost_config_xml();
  std::string root;
  ASSERT_TRUE(well_formed(x, &root)) << x;
  EXPECT_EQ(root, "CycloneDDS");
  EXPECT_THAT(x, HasSubstr("<Interfaces>"));
  EXPECT_THAT(x, HasSubstr("<NetworkInterface name=\"lo\"/>"));
  EXPECT_THAT(x, HasSubstr("<AllowMulticast>false</AllowMulticast>"));
  EXPECT_THAT(x, HasSubstr("<Peer address=\"127.0.0.1\"/>"));
  EXPECT_THAT(x, HasSubstr("<ParticipantIndex>auto</ParticipantIndex>"));
}

TEST(ConfigXml, InterfaceByNameOrAddressAndPeers) {
  NetConfig c = parse_net_profile("lan");
  c.interface = "veth-m";
  std::string x = cyclone_config_xml(c);
  EXPECT_TRUE(well_formed(x)) << x;
  EXPECT_THAT(x, HasSubstr("<NetworkInterface name=\"veth-m\"/>"));
  EXPECT_THAT(x, HasSubstr("<AllowMulticast>default</AllowMulticast>"));
  EXPECT_THAT(x, ::testing::Not(HasSubstr("<Peers>")));

  c = parse_net_profile("unicast-peers");
  c.interface = "10.0.0.2";
  c.peers = {"10.0.0.1", "10.0.0.3:7410"};
  x = cyclone_config_xml(c);
  EXPECT_TRUE(well_formed(x)) << x;
  EXPECT_THAT(x, HasSubstr("<NetworkInterface address=\"10.0.0.2\"/>"));
  EXPECT_THAT(x, HasSubstr("<AllowMulticast>false</AllowMulticast>"));
  EXPECT_THAT(x, HasSubstr("<Peer address=\"10.0.0.1\"/>"));
  EXPECT_THAT(x, HasSubstr("<Peer address=\"10.0.0.3:7410\"/>"));

  x = cyclone_config_xml(parse_net_profile("default"));
  EXPECT_TRUE(well_formed(x)) << x;
  EXPECT_THAT(x, ::testing::Not(HasSubstr("<Interfaces>")));
}

TEST(ConfigXml, RejectsContradictionsNamingTheKey) {
  NetConfig c = parse_net_profile("localhost");
  c.interface = "eth0";
  EXPECT_THAT([&] { (void)cyclone_config_xml(c); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.interface")));
  c = parse_net_profile("localhost");
  c.peers = {"192.0.2.1"};
  EXPECT_THAT([&] { (void)cyclone_config_xml(c); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.peers")));
  c = parse_net_profile("peers");  // multicast off, no peer: nobody would ever be found
  EXPECT_THAT([&] { (void)cyclone_config_xml(c); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.peers")));
  c = parse_net_profile("lan");
  c.interface = "eth0\"/><Bad";
  EXPECT_THROW((void)cyclone_config_xml(c), core::ConfigError);
  EXPECT_THAT([] { (void)parse_net_profile("wan"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.profile")));
}

TEST(ConfigXml, RealtimeThreadsSectionOnlyWhenAsked) {
  NetConfig c = parse_net_profile("localhost");
  std::string x = cyclone_config_xml(c);
  EXPECT_THAT(x, ::testing::Not(HasSubstr("<Threads>")));
  EXPECT_THAT(x, ::testing::Not(HasSubstr("MultipleReceiveThreads")));
  c.thread_fifo_priority = 70;
  x = cyclone_config_xml(c);
  EXPECT_TRUE(well_formed(x)) << x;
  for (const char* t : {"recv", "dq.user", "dq.builtins", "tev"}) {
    EXPECT_THAT(x, HasSubstr(std::string("<Thread name=\"") + t +
                             "\"><Scheduling><Class>realtime</Class><Priority>70</Priority></Scheduling></Thread>"))
        << t;
  }
  // recvUC/recvMC cannot be named in 0.10.2: one receive thread ("recv") does everything.
  EXPECT_THAT(x, HasSubstr("<MultipleReceiveThreads>false</MultipleReceiveThreads>"));
  EXPECT_THAT(x, ::testing::Not(HasSubstr("recvUC")));
  c.thread_fifo_priority = 120;
  EXPECT_THAT([&] { (void)cyclone_config_xml(c); },
              ::testing::ThrowsMessage<core::ParamError>(HasSubstr("dds.thread_priority")));
}

TEST(ConfigXml, SecurityBlockNamesEveryFileAndThePlugins) {
  NetConfig c = parse_net_profile("localhost");
  c.security.identity_ca = "/cred/ca.pem";
  c.security.permissions_ca = "/cred/ca.pem";
  c.security.governance = "/cred/governance.p7s";
  c.security.identity_certificate = "/cred/master/cert.pem";
  c.security.private_key = "/cred/master/key.pem";
  c.security.permissions = "/cred/master/permissions.p7s";
  c.security.plugin_dir = "/plugins/";
  const std::string x = cyclone_config_xml(c);
  EXPECT_TRUE(well_formed(x)) << x;
  EXPECT_THAT(x, HasSubstr("<IdentityCA>file:/cred/ca.pem</IdentityCA>"));
  EXPECT_THAT(x, HasSubstr("<IdentityCertificate>file:/cred/master/cert.pem</IdentityCertificate>"));
  EXPECT_THAT(x, HasSubstr("<PrivateKey>file:/cred/master/key.pem</PrivateKey>"));
  EXPECT_THAT(x, HasSubstr("<PermissionsCA>file:/cred/ca.pem</PermissionsCA>"));
  EXPECT_THAT(x, HasSubstr("<Governance>file:/cred/governance.p7s</Governance>"));
  EXPECT_THAT(x, HasSubstr("<Permissions>file:/cred/master/permissions.p7s</Permissions>"));
  EXPECT_THAT(x, HasSubstr("<Library path=\"/plugins/libdds_security_auth.so\" initFunction=\"init_authentication\""));
  EXPECT_THAT(x, HasSubstr("<Library path=\"/plugins/libdds_security_ac.so\""));
  EXPECT_THAT(x, HasSubstr("<Library path=\"/plugins/libdds_security_crypto.so\" initFunction=\"init_crypto\""));
  EXPECT_THAT(cyclone_config_xml(parse_net_profile("localhost")), ::testing::Not(HasSubstr("<Security>")));

  NetConfig bad = c;
  bad.security.private_key = "/cred/<key>.pem";
  EXPECT_THAT([&] { (void)cyclone_config_xml(bad); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.security.dir")));
  bad = c;
  bad.security.governance = "relative/governance.p7s";
  EXPECT_THROW((void)cyclone_config_xml(bad), core::ConfigError);
  bad = c;
  bad.security.plugin_dir = "/plugins\"/>";
  EXPECT_THAT([&] { (void)cyclone_config_xml(bad); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.security.plugin_dir")));
}

TEST(ConfigXml, CycloneAcceptsEveryGeneratedProfile) {
  // Multicast LAN profiles pinned to lo so that creating them sends nothing beyond loopback.
  NetConfig lan = parse_net_profile("lan");
  lan.interface = "lo";
  NetConfig peers = parse_net_profile("peers");
  peers.interface = "127.0.0.1";
  peers.peers = {"127.0.0.1"};
  for (const auto& xml : {localhost_config_xml(), cyclone_config_xml(lan), cyclone_config_xml(peers)}) {
    Participant pp(test::private_domain(), xml);
    EXPECT_GT(pp.handle(), 0) << xml;
  }
}

TEST(ConfigXml, DeployProfilesAreAccepted) {
  for (const char* f : {"localhost.xml", "lan-multicast.xml", "unicast-peers.xml"}) {
    std::ifstream in(std::string(TELEOP_SOURCE_DIR) + "/deploy/cyclone/" + f);
    ASSERT_TRUE(in) << f;
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_TRUE(well_formed(ss.str())) << f;
  }
  // The localhost one is used as is (the other two name hosts of a real LAN).
  std::ifstream in(std::string(TELEOP_SOURCE_DIR) + "/deploy/cyclone/localhost.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  Participant pp(test::private_domain(), ss.str());
  EXPECT_GT(pp.handle(), 0);
}

// --- Two processes over the localhost profile -------------------------------------------------
// The peer (test::spawn_peer) is this same test binary re-executed with TELEOP_DDS_PEER set: a
// fresh process (no fork of a running Cyclone), caught here before gtest's main runs. It writes
// State with test::kPeerQos on the given domain and partition for at most ~10 s.
[[noreturn]] void run_peer(const char* spec) {
  const std::string s(spec);
  const auto colon = s.find(':');
  const auto domain = static_cast<std::uint32_t>(std::stoul(s.substr(0, colon)));
  const std::string part = s.substr(colon + 1);
  Participant pp(domain, localhost_config_xml());
  Topic<teleop_msg_State> topic(pp);
  Writer<teleop_msg_State> w(pp, topic, test::peer_qos(), part);
  teleop_msg_State st{};
  st.hdr.session_id = test::kPeerSession;
  for (int i = 0; i < 1000; ++i) {  // at most ~10 s, then give up on our own
    st.hdr.seq = static_cast<std::uint64_t>(i + 1);
    (void)w.write(st);
    std::this_thread::sleep_for(10ms);
  }
  std::_Exit(0);
}

const bool kPeerHook = [] {
  if (const char* spec = std::getenv(test::kPeerEnv)) run_peer(spec);
  return true;
}();

TEST(ConfigXml, LocalhostProfileConnectsTwoProcesses) {
  ASSERT_TRUE(kPeerHook);
  const std::uint32_t domain = test::private_domain();
  const std::string part = test::private_partition("xproc");
  test::Peer peer(domain, part);
  ASSERT_GT(peer.pid, 0);
  bool got = false;
  Participant pp(domain, localhost_config_xml());
  Topic<teleop_msg_State> topic(pp);
  Reader<teleop_msg_State> r(pp, topic, test::peer_qos(), part);
  const auto end = std::chrono::steady_clock::now() + 8s;
  teleop_msg_State st{};
  while (!got && std::chrono::steady_clock::now() < end) {
    if (r.wait(100ms) && r.take_latest(st)) got = st.hdr.session_id == test::kPeerSession;
  }
  EXPECT_TRUE(got) << "no sample from the peer process over the localhost profile";
}

}  // namespace
}  // namespace teleop::dds
