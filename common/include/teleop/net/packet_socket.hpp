#pragma once
// A raw Ethernet socket on one interface (AF_PACKET, SOCK_RAW, ETH_P_ALL): the I/O of the
// emulator's link mode, which forwards whole frames between two interfaces so that *all* traffic
// (ARP, DDS discovery, user data, IP fragments) sees the emulated network.
//
// Careful syscalls, as can-utils does for CAN: EINTR is retried, a frame larger than the buffer is
// reported with its real length (MSG_TRUNC) so that the caller counts it instead of forwarding a
// torn frame, our own transmissions are not read back (PACKET_IGNORE_OUTGOING, plus a
// PACKET_OUTGOING check for kernels before 4.20), and nothing throws after construction.
//
// Checksums: a frame read from a veth (or any device with checksum offload) usually carries a
// *partial* L4 checksum (CHECKSUM_PARTIAL: the sending stack left it to the "hardware"); written
// out as it is, the receiver drops it as corrupt (only ARP would get through). So both sockets use
// PACKET_VNET_HDR: every frame comes with a 10-byte virtio_net_hdr that says where the checksum is
// to be completed (and how a GSO super-frame is to be segmented), and the same header on send
// makes the kernel finish the job on the way out. Buffers hold [virtio_net_hdr][frame].
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace teleop::net {

enum class IoStatus {
  Ok,          ///< a frame was read / sent
  WouldBlock,  ///< nothing waiting (read) / the device queue is full (send: ENOBUFS, EAGAIN)
  TooBig,      ///< read: the frame was longer than the buffer (dropped); send: EMSGSIZE (above MTU)
  Down,        ///< ENETDOWN / ENXIO: the interface went away or down
  Error,       ///< anything else; errno_value() says what
};

struct RecvResult {
  IoStatus status = IoStatus::WouldBlock;
  std::size_t length = 0;  ///< the frame's length (may exceed the buffer when TooBig)
};

class PacketSocket {
 public:
  /// Opens and binds to `ifname`, non-blocking, promiscuous (frames for the other side's MAC are
  /// what a link forwards). Throws core::ConfigError naming the interface: no such interface,
  /// EPERM (needs CAP_NET_RAW: run as root or `setcap cap_net_raw+ep`), ...
  explicit PacketSocket(const std::string& ifname);
  ~PacketSocket();
  PacketSocket(const PacketSocket&) = delete;
  PacketSocket& operator=(const PacketSocket&) = delete;

  int fd() const noexcept { return fd_; }
  int ifindex() const noexcept { return ifindex_; }
  const std::string& name() const noexcept { return name_; }
  /// The interface MTU at open time (payload bytes; a frame is MTU + 14 header bytes).
  int mtu() const noexcept { return mtu_; }
  /// Bytes of virtio_net_hdr in front of every frame read and expected in front of every frame sent.
  static constexpr std::size_t kHeaderBytes = 10;

  /// Reads one waiting frame into `buf` as [virtio_net_hdr][frame] (never blocks); length counts
  /// both.
  RecvResult recv(std::span<std::uint8_t> buf) noexcept;
  /// Sends one [virtio_net_hdr][frame] as recv() gave it (never blocks).
  IoStatus send(std::span<const std::uint8_t> hdr_and_frame) noexcept;
  /// errno of the last Error / Down result.
  int errno_value() const noexcept { return last_errno_; }

 private:
  int fd_ = -1;
  int ifindex_ = 0;
  int mtu_ = 0;
  int last_errno_ = 0;
  std::string name_;
};

/// Ethernet type of a frame (after an 802.1Q tag, if any); 0 for a frame shorter than a header.
std::uint16_t ethertype_of(std::span<const std::uint8_t> frame) noexcept;

}  // namespace teleop::net
