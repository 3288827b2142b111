#pragma once
// A SocketCAN raw socket (PF_CAN, SOCK_RAW, CAN_RAW) on one interface, written the way can-utils'
// candump/cansend do it: non-blocking; EINTR retried; a read shorter than a struct can_frame is
// reported (Truncated) instead of being decoded; error frames enabled (CAN_RAW_ERR_FILTER = all
// classes) and decoded by decode_error_frame(); receive filters (CAN_RAW_FILTER) so the process
// only wakes for its nodes; SO_TIMESTAMP gives each frame its kernel receive time; a 1 MiB receive
// buffer (best effort) and SO_RXQ_OVFL, which counts what the kernel still had to drop.
// Construction errors throw core::ConfigError with the interface name and the cause; after that
// nothing throws.
#include "teleop/hw/can/transport.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace teleop::hw::can {

struct Filter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0x7FF;  ///< standard-frame mask (extended and remote frames never match)
};
/// Filters that let through every CANopen object of the given nodes (id & 0x7F == node), plus NMT
/// (0x000) and SYNC (0x080) when `with_broadcast`.
std::vector<Filter> filters_for_nodes(const std::vector<int>& nodes, bool with_broadcast);

/// Error frame contents (<linux/can/error.h>), decoded.
struct BusErrors {
  bool bus_off = false;
  bool error_passive = false;   ///< rx or tx error counter >= 128
  bool error_warning = false;   ///< >= 96
  bool back_to_active = false;  ///< controller back to error active
  bool restarted = false;       ///< controller restarted after bus-off
  bool rx_overflow = false, tx_overflow = false;
  bool tx_timeout = false, lost_arbitration = false, protocol = false, transceiver = false, no_ack = false,
       bus_error = false;
  std::uint8_t tx_errors = 0, rx_errors = 0;  ///< error counters (data[6], data[7]) when reported
  std::string text;  ///< "bus-off", "controller: rx error-passive", ... joined by "; "
};
/// Decodes an error frame (Frame.error set; id = error class bits). Never fails: unknown bits are
/// named by value. A frame that is not an error frame gives text "not an error frame".
BusErrors decode_error_frame(const Frame& f);

class SocketCan : public Transport {
 public:
  /// Opens `ifname`, checks it is a CAN interface (ARPHRD_CAN), installs `filters` (empty = all
  /// frames) and the error filter. Throws core::ConfigError: "CAN interface 'x' does not exist",
  /// "'lo' is not a CAN interface (hardware type 772)", no SocketCAN in the kernel, EPERM.
  explicit SocketCan(const std::string& ifname, const std::vector<Filter>& filters = {});
  ~SocketCan() override;
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;

  IoStatus send(const Frame& f) noexcept override;
  IoStatus receive(Frame& f) noexcept override;
  int fd() const noexcept override { return fd_; }
  std::string describe_error() const override;
  /// SO_RXQ_OVFL: frames dropped by the kernel because our receive queue was full.
  std::uint64_t dropped() const noexcept override { return dropped_; }
  const std::string& name() const noexcept { return name_; }
  /// Waits until a frame can be read or `timeout_ns` passed (poll(2), EINTR retried);
  /// returns true if readable.
  bool wait_readable(std::int64_t timeout_ns) const noexcept;

 private:
  int fd_ = -1;
  int last_errno_ = 0;
  std::uint64_t dropped_ = 0;
  std::string name_;
};

}  // namespace teleop::hw::can
