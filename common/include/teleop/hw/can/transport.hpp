#pragma once
// The frame transport under the CANopen master and the simulated drive: a SocketCAN raw socket
// on a real (or virtual) bus, or an in-process LoopbackBus for unit tests, where a simulated drive
// answers without a kernel. Neither call blocks and neither throws.
#include "teleop/hw/can/frame.hpp"

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

namespace teleop::hw::can {

enum class IoStatus {
  Ok,          ///< one frame read / sent
  WouldBlock,  ///< nothing waiting (receive) / the tx queue is full (send: ENOBUFS, EAGAIN)
  Truncated,   ///< receive: a read returned fewer bytes than a frame (counted, dropped)
  Down,        ///< ENETDOWN / ENXIO: the interface went down or away
  Error,       ///< anything else; describe_error() says what
};
std::string_view to_string(IoStatus s);

class Transport {
 public:
  virtual ~Transport() = default;
  virtual IoStatus send(const Frame& f) noexcept = 0;
  virtual IoStatus receive(Frame& f) noexcept = 0;
  /// A descriptor to poll() on, -1 when there is none (in-process transports).
  virtual int fd() const noexcept { return -1; }
  /// The last Error / Down cause as text ("" if none).
  virtual std::string describe_error() const { return {}; }
  /// Frames the kernel dropped before we read them (receive queue full), cumulative; 0 if unknown.
  virtual std::uint64_t dropped() const noexcept { return 0; }
};

/// An in-process CAN bus: every frame one endpoint sends is queued at every other endpoint (CAN
/// is a broadcast medium; a sender does not read its own frames, like a raw socket without
/// CAN_RAW_RECV_OWN_MSGS). Endpoints share the bus state, so they may outlive the LoopbackBus.
class LoopbackBus {
 public:
  LoopbackBus();
  /// A new endpoint attached to the bus.
  std::unique_ptr<Transport> endpoint();
  /// Puts a frame on the bus as if a foreign node had sent it (all endpoints receive it).
  void inject(const Frame& f);
  /// Every frame ever sent or injected, in bus order (what candump would show).
  const std::vector<Frame>& log() const;
  void clear_log();
  /// While set, frames sent by endpoints are dropped (a broken cable), send() still returns Ok.
  void set_cut(bool cut);

  struct State;

 private:
  std::shared_ptr<State> s_;
};

}  // namespace teleop::hw::can
