// PacketSocket: the frame codec helper without a socket; the socket itself on a veth pair inside
// a network namespace of the test's own.
#include "teleop/net/packet_socket.hpp"

#include <gtest/gtest.h>
#include <poll.h>

#include <array>
#include <cstring>
#include <vector>

#include "netns_fixture.hpp"
#include "teleop/core/error.hpp"

using teleop::net::IoStatus;
using teleop::net::PacketSocket;

namespace {

constexpr std::uint16_t kTestEtherType = 0x88B5;  // IEEE "local experimental"

// [virtio_net_hdr: all zero = no offload][Ethernet: broadcast dst, local src, type][payload]
std::vector<std::uint8_t> frame_with(std::size_t payload_bytes, std::uint8_t fill) {
  std::vector<std::uint8_t> f(PacketSocket::kHeaderBytes + 14 + payload_bytes, fill);
  std::fill_n(f.begin(), PacketSocket::kHeaderBytes, 0);
  std::uint8_t* e = f.data() + PacketSocket::kHeaderBytes;
  std::fill_n(e, 6, 0xFF);
  const std::array<std::uint8_t, 6> src{0x02, 0, 0, 0, 0, 0x01};
  std::memcpy(e + 6, src.data(), 6);
  e[12] = kTestEtherType >> 8;
  e[13] = kTestEtherType & 0xFF;
  return f;
}

bool wait_readable(const PacketSocket& s, int ms) {
  pollfd p{s.fd(), POLLIN, 0};
  return ::poll(&p, 1, ms) == 1;
}

// Reads everything waiting; returns how many frames of the test's ethertype came, the last in out.
int drain_test_frames(PacketSocket& s, std::vector<std::uint8_t>& out) {
  int n = 0;
  std::vector<std::uint8_t> buf(70000);
  for (;;) {
    const auto r = s.recv(buf);
    if (r.status == IoStatus::WouldBlock) return n;
    if (r.status != IoStatus::Ok) return -1;
    const std::span<const std::uint8_t> f(buf.data(), r.length);
    if (teleop::net::ethertype_of(f.subspan(PacketSocket::kHeaderBytes)) == kTestEtherType) {
      ++n;
      out.assign(f.begin(), f.end());
    }
  }
}

}  // namespace

TEST(EtherType, PlainTaggedAndShortFrames) {
  std::vector<std::uint8_t> f(60, 0);
  f[12] = 0x08;
  f[13] = 0x00;
  EXPECT_EQ(teleop::net::ethertype_of(f), 0x0800);
  f[12] = 0x81;  // 802.1Q: the real type follows the tag
  f[13] = 0x00;
  f[16] = 0x08;
  f[17] = 0x06;
  EXPECT_EQ(teleop::net::ethertype_of(f), 0x0806);
  EXPECT_EQ(teleop::net::ethertype_of(std::span<const std::uint8_t>(f.data(), 13)), 0);
}

TEST(PacketSocket, MissingInterfaceIsAConfigErrorNamingIt) {
  try {
    PacketSocket s("nosuch-if0");
    FAIL() << "opened a missing interface";
  } catch (const teleop::core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("nosuch-if0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PacketSocket(""), teleop::core::ConfigError);
  EXPECT_THROW(PacketSocket("a-name-longer-than-ifnamsiz"), teleop::core::ConfigError);
}

TEST(PacketSocket, AFrameSentOnOneEndArrivesWholeOnTheOtherAndNotBackOnItself) {
  TELEOP_REQUIRE_PRIVATE_NETNS();
  ASSERT_TRUE(teleop::test_support::make_veth("pa0", "pb0"));
  PacketSocket a("pa0"), b("pb0");
  EXPECT_GT(a.ifindex(), 0);
  EXPECT_EQ(a.mtu(), 1500);
  const auto f = frame_with(200, 0x5A);
  ASSERT_EQ(a.send(f), IoStatus::Ok);
  ASSERT_TRUE(wait_readable(b, 1000));
  std::vector<std::uint8_t> got;
  EXPECT_EQ(drain_test_frames(b, got), 1);
  // The Ethernet frame is byte-identical (the virtio header may differ: the kernel fills it in).
  ASSERT_EQ(got.size(), f.size());
  EXPECT_TRUE(std::equal(got.begin() + PacketSocket::kHeaderBytes, got.end(), f.begin() + PacketSocket::kHeaderBytes));
  std::vector<std::uint8_t> self;
  EXPECT_EQ(drain_test_frames(a, self), 0) << "a socket read back its own transmission";
}

TEST(PacketSocket, AFrameLongerThanTheBufferIsReportedWithItsLengthNotTorn) {
  TELEOP_REQUIRE_PRIVATE_NETNS();
  ASSERT_TRUE(teleop::test_support::make_veth("pa0", "pb0"));
  PacketSocket a("pa0"), b("pb0");
  const auto f = frame_with(500, 0x11);
  ASSERT_EQ(a.send(f), IoStatus::Ok);
  ASSERT_TRUE(wait_readable(b, 1000));
  std::vector<std::uint8_t> small(64);
  teleop::net::RecvResult r;
  for (int i = 0; i < 100; ++i) {  // skip anything else the interface carries
    r = b.recv(small);
    if (r.status != IoStatus::Ok || r.length == f.size()) break;
  }
  EXPECT_EQ(r.status, IoStatus::TooBig);
  EXPECT_EQ(r.length, f.size());
}

TEST(PacketSocket, AFrameAboveTheMtuIsRefusedAsTooBig) {
  TELEOP_REQUIRE_PRIVATE_NETNS();
  ASSERT_TRUE(teleop::test_support::make_veth("pa0", "pb0"));
  PacketSocket a("pa0");
  EXPECT_EQ(a.send(frame_with(3000, 0x22)), IoStatus::TooBig);
  EXPECT_EQ(a.send(frame_with(1500, 0x22)), IoStatus::Ok);  // exactly the MTU of payload
}
