#include "teleop/net/packet_socket.hpp"

#include <arpa/inet.h>
#include <linux/if_ether.h>
#include <linux/if_packet.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "teleop/core/error.hpp"

#ifndef PACKET_IGNORE_OUTGOING
#define PACKET_IGNORE_OUTGOING 23
#endif

namespace teleop::net {

namespace {

std::string why(int err) {
  std::string s = std::strerror(err);
  if (err == EPERM || err == EACCES) s += " (raw sockets need CAP_NET_RAW: run as root, or setcap cap_net_raw+ep)";
  return s;
}

}  // namespace

PacketSocket::PacketSocket(const std::string& ifname) : name_(ifname) {
  if (ifname.empty() || ifname.size() >= IFNAMSIZ) {
    throw core::ConfigError("link: interface name '" + ifname + "' must be 1.." + std::to_string(IFNAMSIZ - 1) +
                            " characters");
  }
  ifindex_ = static_cast<int>(if_nametoindex(ifname.c_str()));
  if (ifindex_ == 0) {
    throw core::ConfigError("link: no interface '" + ifname + "' in this network namespace (" + why(errno) + ")");
  }
  fd_ = ::socket(AF_PACKET, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, htons(ETH_P_ALL));
  if (fd_ < 0) throw core::ConfigError("link: cannot open a packet socket for '" + ifname + "': " + why(errno));
  const int one = 1;
  // Best effort: without it the PACKET_OUTGOING check in recv() does the same job, slower.
  (void)::setsockopt(fd_, SOL_PACKET, PACKET_IGNORE_OUTGOING, &one, sizeof one);
  if (::setsockopt(fd_, SOL_PACKET, PACKET_VNET_HDR, &one, sizeof one) != 0) {
    const int e = errno;
    ::close(fd_);
    throw core::ConfigError("link: PACKET_VNET_HDR refused on '" + ifname + "' (needed for checksum offload): " + why(e));
  }
  sockaddr_ll sll{};
  sll.sll_family = AF_PACKET;
  sll.sll_protocol = htons(ETH_P_ALL);
  sll.sll_ifindex = ifindex_;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) {
    const int e = errno;
    ::close(fd_);
    throw core::ConfigError("link: cannot bind a packet socket to '" + ifname + "': " + why(e));
  }
  packet_mreq mr{};
  mr.mr_ifindex = ifindex_;
  mr.mr_type = PACKET_MR_PROMISC;
  if (::setsockopt(fd_, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mr, sizeof mr) != 0) {
    const int e = errno;
    ::close(fd_);
    throw core::ConfigError("link: cannot make '" + ifname + "' promiscuous: " + why(e));
  }
  // Room for bursts (discovery, fragments of a large sample) while the forwarding thread sleeps.
  const int rcvbuf = 4 << 20;
  (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size());
  mtu_ = ::ioctl(fd_, SIOCGIFMTU, &ifr) == 0 ? ifr.ifr_mtu : 1500;
}

PacketSocket::~PacketSocket() {
  if (fd_ >= 0) ::close(fd_);
}

RecvResult PacketSocket::recv(std::span<std::uint8_t> buf) noexcept {
  for (;;) {
    sockaddr_ll from{};
    socklen_t fl = sizeof from;
    // MSG_TRUNC: the return value is the frame's real length even when it did not fit.
    const ssize_t n = ::recvfrom(fd_, buf.data(), buf.size(), MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &fl);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return {IoStatus::WouldBlock, 0};
      last_errno_ = errno;
      return {errno == ENETDOWN || errno == ENXIO ? IoStatus::Down : IoStatus::Error, 0};
    }
    if (from.sll_pkttype == PACKET_OUTGOING) continue;  // our own send, seen on an old kernel
    const auto len = static_cast<std::size_t>(n);
    return {len > buf.size() ? IoStatus::TooBig : IoStatus::Ok, len};
  }
}

IoStatus PacketSocket::send(std::span<const std::uint8_t> frame) noexcept {
  for (;;) {
    const ssize_t n = ::send(fd_, frame.data(), frame.size(), MSG_DONTWAIT);
    if (n >= 0) return IoStatus::Ok;  // a packet socket sends the whole frame or nothing
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS) return IoStatus::WouldBlock;
    last_errno_ = errno;
    if (errno == EMSGSIZE) return IoStatus::TooBig;
    return errno == ENETDOWN || errno == ENXIO ? IoStatus::Down : IoStatus::Error;
  }
}

std::uint16_t ethertype_of(std::span<const std::uint8_t> f) noexcept {
  if (f.size() < 14) return 0;
  std::uint16_t t = static_cast<std::uint16_t>((f[12] << 8) | f[13]);
  if ((t == 0x8100 || t == 0x88A8) && f.size() >= 18) t = static_cast<std::uint16_t>((f[16] << 8) | f[17]);
  return t;
}

}  // namespace teleop::net
