#include "teleop/dds/binding.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

#include "dds_test_util.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/participant.hpp"

namespace teleop::dds {
namespace {

/// Device a socket is bound to ("" if none).
std::string device_of(int fd) {
  char dev[IF_NAMESIZE + 1] = {};
  socklen_t len = sizeof dev;
  if (getsockopt(fd, SOL_SOCKET, SO_BINDTODEVICE, dev, &len) != 0) return {};
  return dev;
}

int wildcard_udp_socket() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

TEST(Binding, MarkerRoundTripsThroughTheGeneratedXml) {
  EXPECT_EQ(bind_device_of(localhost_config_xml()), "lo");
  NetConfig lan = parse_net_profile("lan");
  lan.interface = "veth-m";
  EXPECT_EQ(bind_device_of(cyclone_config_xml(lan)), "") << "lan binds only when asked";
  lan.bind_device = "veth-m";
  EXPECT_EQ(bind_device_of(cyclone_config_xml(lan)), "veth-m");
  EXPECT_EQ(bind_device_of("<CycloneDDS/>"), "");
  EXPECT_EQ(bind_device_of("<!-- teleop:bind-device=lo"), "") << "unterminated marker";
}

TEST(Binding, InterfaceByNameOrAddress) {
  EXPECT_EQ(interface_name_for("lo"), "lo");
  EXPECT_EQ(interface_name_for("127.0.0.1"), "lo");
  EXPECT_EQ(interface_name_for("192.0.2.254"), "") << "TEST-NET-1: no interface here has it";
  EXPECT_EQ(interface_name_for("no-such-if0"), "");
  EXPECT_EQ(interface_name_for(""), "");
}

TEST(Binding, FindsAndBindsWildcardUdpSockets) {
  const int fd = wildcard_udp_socket();
  ASSERT_GE(fd, 0);
  auto fds = wildcard_udp_sockets();
  EXPECT_NE(std::find(fds.begin(), fds.end(), fd), fds.end());
  const BindResult r = bind_sockets_to_device({fd}, "lo");
  EXPECT_EQ(r.bound, 1) << r.error;
  EXPECT_EQ(device_of(fd), "lo");
  fds = wildcard_udp_sockets();
  EXPECT_EQ(std::find(fds.begin(), fds.end(), fd), fds.end()) << "a device-bound socket is not listed again";
  const BindResult bad = bind_sockets_to_device({fd}, "no-such-if0");
  EXPECT_EQ(bad.bound, 0);
  EXPECT_FALSE(bad.error.empty());
  close(fd);
}

// Cyclone 0.10 binds its receive sockets to 0.0.0.0; with the localhost profile Participant
// restricts every one it made to lo.
TEST(Binding, LocalhostParticipantLeavesNoSocketOnOtherInterfaces) {
  const auto before = wildcard_udp_sockets();
  Participant pp(test::private_domain(), localhost_config_xml());
  const auto after = wildcard_udp_sockets();
  EXPECT_EQ(after, before) << "a new receive socket accepts datagrams from any interface";
  int on_lo = 0;
  for (int fd = 0; fd < 1024; ++fd) {
    if (std::find(before.begin(), before.end(), fd) == before.end() && device_of(fd) == "lo") ++on_lo;
  }
  EXPECT_GE(on_lo, 2) << "discovery and data receive sockets bound to lo";
}

}  // namespace
}  // namespace teleop::dds
