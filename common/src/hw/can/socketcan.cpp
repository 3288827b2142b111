#include "teleop/hw/can/socketcan.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/can/canopen.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if_arp.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

namespace teleop::hw::can {

std::vector<Filter> filters_for_nodes(const std::vector<int>& nodes, bool with_broadcast) {
  std::vector<Filter> out;
  for (int n : nodes) out.push_back({static_cast<std::uint32_t>(n & 0x7F), 0x07F});
  if (with_broadcast) {
    out.push_back({kNmtId, 0x7FF});
    out.push_back({kSyncId, 0x7FF});
  }
  return out;
}

// One branch per CAN_ERR_* class bit (linux/can/error.h): long, but a flat list.
BusErrors decode_error_frame(const Frame& f) {
  BusErrors e;
  if (!f.error) {
    e.text = "not an error frame";
    return e;
  }
  std::string& t = e.text;
  auto add = [&t](const std::string& s) {
    if (!t.empty()) t += "; ";
    t += s;
  };
  const std::uint32_t cls = f.id & CAN_ERR_MASK;
  const auto byte = [&f](int i) -> std::uint8_t { return i < f.len && i < 8 ? f.data[static_cast<std::size_t>(i)] : 0; };
  if (cls & CAN_ERR_TX_TIMEOUT) {
    e.tx_timeout = true;
    add("tx timeout");
  }
  if (cls & CAN_ERR_LOSTARB) {
    e.lost_arbitration = true;
    add("lost arbitration at bit " + std::to_string(byte(0)));
  }
  if (cls & CAN_ERR_CRTL) {
    const std::uint8_t c = byte(1);
    std::string s = "controller:";
    if (c & CAN_ERR_CRTL_RX_OVERFLOW) { e.rx_overflow = true; s += " rx overflow"; }
    if (c & CAN_ERR_CRTL_TX_OVERFLOW) { e.tx_overflow = true; s += " tx overflow"; }
    if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) { e.error_warning = true; s += " error-warning"; }
    if (c & CAN_ERR_CRTL_RX_PASSIVE) { e.error_passive = true; s += " rx error-passive"; }
    if (c & CAN_ERR_CRTL_TX_PASSIVE) { e.error_passive = true; s += " tx error-passive"; }
    if (c & CAN_ERR_CRTL_ACTIVE) { e.back_to_active = true; s += " back to error-active"; }
    if (c == 0) s += " unspecified";
    add(s);
  }
  if (cls & CAN_ERR_PROT) {
    e.protocol = true;
    add("protocol violation (type 0x" + std::to_string(byte(2)) + ", location " + std::to_string(byte(3)) + ")");
  }
  if (cls & CAN_ERR_TRX) {
    e.transceiver = true;
    add("transceiver status " + std::to_string(byte(4)));
  }
  if (cls & CAN_ERR_ACK) {
    e.no_ack = true;
    add("no ACK on transmission (no other node on the bus?)");
  }
  if (cls & CAN_ERR_BUSOFF) {
    e.bus_off = true;
    add("bus-off");
  }
  if (cls & CAN_ERR_BUSERROR) {
    e.bus_error = true;
    add("bus error");
  }
  if (cls & CAN_ERR_RESTARTED) {
    e.restarted = true;
    add("controller restarted");
  }
#ifdef CAN_ERR_CNT
  if (cls & CAN_ERR_CNT) {
    e.tx_errors = byte(6);
    e.rx_errors = byte(7);
    add("error counters tx " + std::to_string(e.tx_errors) + " rx " + std::to_string(e.rx_errors));
  }
#endif
  if (t.empty()) add("error class 0x" + std::to_string(cls));
  return e;
}

namespace {

[[noreturn]] void fail_on(const std::string& ifname, const std::string& what) {
  throw core::ConfigError("CAN interface '" + ifname + "': " + what);
}

int open_can_socket(const std::string& ifname) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) {
      throw core::ConfigError("CAN interface '" + ifname +
                              "': this kernel has no SocketCAN raw sockets (socket(PF_CAN): " + std::strerror(e) +
                              "; load the can and can-raw modules)");
    }
    fail_on(ifname, std::string("socket(PF_CAN): ") + std::strerror(e));
  }
  return fd;
}

// The interface's index, after checking that it exists and is a CAN interface.
int can_ifindex(int fd, const std::string& ifname) {
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    if (e == ENODEV) {
      throw core::ConfigError("CAN interface '" + ifname + "' does not exist (ip link shows the interfaces; a virtual "
                              "bus: ip link add dev " + ifname + " type vcan && ip link set " + ifname + " up)");
    }
    fail_on(ifname, std::string("SIOCGIFINDEX: ") + std::strerror(e));
  }
  ifreq hw{};
  std::memcpy(hw.ifr_name, ifname.c_str(), ifname.size() + 1);
  if (::ioctl(fd, SIOCGIFHWADDR, &hw) < 0) fail_on(ifname, std::string("SIOCGIFHWADDR: ") + std::strerror(errno));
  if (hw.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    throw core::ConfigError("'" + ifname + "' is not a CAN interface (hardware type " +
                            std::to_string(hw.ifr_hwaddr.sa_family) + ", CAN is " + std::to_string(ARPHRD_CAN) + ")");
  }
  return ifr.ifr_ifindex;
}

// Receive filters, error frames, kernel timestamps and a large receive buffer.
void set_socket_options(int fd, const std::string& ifname, const std::vector<Filter>& filters) {
  if (!filters.empty()) {
    std::vector<can_filter> kf;
    for (const Filter& f : filters) {
      // CAN_EFF_FLAG and CAN_RTR_FLAG in the mask: only standard data frames match.
      kf.push_back({f.id & CAN_SFF_MASK, (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG});
    }
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(), static_cast<socklen_t>(kf.size() * sizeof(can_filter))) < 0)
      fail_on(ifname, std::string("CAN_RAW_FILTER: ") + std::strerror(errno));
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0)
    fail_on(ifname, std::string("CAN_RAW_ERR_FILTER: ") + std::strerror(errno));
  const int one = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one) < 0)
    fail_on(ifname, std::string("SO_TIMESTAMP: ") + std::strerror(errno));
  // Best effort: a stalled loop should find its frames queued, not dropped (FORCE needs CAP_NET_ADMIN).
  const int rcvbuf = 1 << 20;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf) < 0)
    (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  (void)::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
}

}  // namespace

SocketCan::SocketCan(const std::string& ifname, const std::vector<Filter>& filters) : name_(ifname) {
  if (ifname.empty() || ifname.size() >= IFNAMSIZ) {
    throw core::ConfigError("CAN interface name '" + ifname + "' is empty or longer than " +
                            std::to_string(IFNAMSIZ - 1) + " characters");
  }
  fd_ = open_can_socket(ifname);
  try {
    const int ifindex = can_ifindex(fd_, ifname);
    set_socket_options(fd_, ifname, filters);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
      fail_on(ifname, std::string("bind: ") + std::strerror(errno));
    }
  } catch (const core::ConfigError&) {
    ::close(fd_);  // the destructor does not run for a constructor that throws
    fd_ = -1;
    throw;
  }
}

SocketCan::~SocketCan() {
  if (fd_ >= 0) ::close(fd_);
}

IoStatus SocketCan::send(const Frame& f) noexcept {
  can_frame kf{};
  if (f.error) return IoStatus::Error;  // error frames are made by controllers, not sent
  kf.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
  if (f.rtr) kf.can_id |= CAN_RTR_FLAG;
  kf.len = f.len > 8 ? 8 : f.len;
  std::memcpy(kf.data, f.data.data(), 8);
  for (;;) {
    const ssize_t n = ::write(fd_, &kf, sizeof kf);
    if (n == static_cast<ssize_t>(sizeof kf)) return IoStatus::Ok;
    if (n >= 0) {  // a raw CAN socket writes whole frames or nothing; a short write is an error
      last_errno_ = EIO;
      return IoStatus::Error;
    }
    const int e = errno;
    if (e == EINTR) continue;
    last_errno_ = e;
    if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) return IoStatus::WouldBlock;
    if (e == ENETDOWN || e == ENXIO || e == ENODEV) return IoStatus::Down;
    return IoStatus::Error;
  }
}

IoStatus SocketCan::receive(Frame& f) noexcept {
  can_frame kf{};
  iovec iov{&kf, sizeof kf};
  alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(std::uint32_t))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = ctrl;
  msg.msg_controllen = sizeof ctrl;
  ssize_t n;
  for (;;) {
    n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n >= 0) break;
    const int e = errno;
    if (e == EINTR) continue;
    last_errno_ = e;
    if (e == EAGAIN || e == EWOULDBLOCK) return IoStatus::WouldBlock;
    if (e == ENETDOWN || e == ENXIO || e == ENODEV) return IoStatus::Down;
    return IoStatus::Error;
  }
  if (n != static_cast<ssize_t>(sizeof kf) || (msg.msg_flags & MSG_TRUNC)) return IoStatus::Truncated;
  Frame out;
  out.error = (kf.can_id & CAN_ERR_FLAG) != 0;
  out.extended = (kf.can_id & CAN_EFF_FLAG) != 0;
  out.rtr = (kf.can_id & CAN_RTR_FLAG) != 0;
  out.id = out.error ? (kf.can_id & CAN_ERR_MASK) : out.extended ? (kf.can_id & CAN_EFF_MASK) : (kf.can_id & CAN_SFF_MASK);
  out.len = kf.len;  // kept as received: a decoder rejects len > 8
  std::memcpy(out.data.data(), kf.data, 8);
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP && c->cmsg_len >= CMSG_LEN(sizeof(timeval))) {
      timeval tv{};
      std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
      out.t_ns = static_cast<std::int64_t>(tv.tv_sec) * 1'000'000'000 + static_cast<std::int64_t>(tv.tv_usec) * 1000;
    } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      dropped_ = drops;  // cumulative count kept by the kernel
    }
  }
  f = out;
  return IoStatus::Ok;
}

std::string SocketCan::describe_error() const {
  if (last_errno_ == 0) return {};
  return name_ + ": " + std::strerror(last_errno_);
}

bool SocketCan::wait_readable(std::int64_t timeout_ns) const noexcept {
  pollfd p{fd_, POLLIN, 0};
  const int ms = timeout_ns <= 0 ? 0 : static_cast<int>((timeout_ns + 999'999) / 1'000'000);
  for (;;) {
    const int r = ::poll(&p, 1, ms);
    if (r >= 0) return r > 0 && (p.revents & POLLIN);
    if (errno != EINTR) return false;
  }
}

}  // namespace teleop::hw::can
