#pragma once
// The loop of teleop-candrive: simulated drives (SimDriveBus) served on a SocketCAN interface.
// Wakes on a frame, on the next heartbeat/plant step (≤ 1 ms) or on the stop descriptor
// (a signalfd), whichever comes first (ppoll, EINTR-safe); frames go to the drives with the
// kernel receive time's monotonic counterpart (now), answers are sent at once.
#include "teleop/hw/can/sim_drive.hpp"
#include "teleop/hw/can/socketcan.hpp"

#include <cstdint>

namespace teleop::hw::can {

struct ServeOptions {
  double duration_s = 0.0;  ///< stop after this long (0 = until stop_fd is readable)
  int stop_fd = -1;         ///< readable = stop (e.g. a signalfd for SIGINT/SIGTERM); -1 = none
};

struct ServeStats {
  std::uint64_t rx = 0, tx = 0, tx_failed = 0, rx_truncated = 0, error_frames = 0;
  double seconds = 0.0;
};

/// Powers the drives on (boot-up messages) and serves until the duration passes or stop_fd is
/// readable. Never throws. Returns the counters; `io_error` is set on a socket error or a down
/// interface (the loop stops then).
ServeStats serve_drives(SocketCan& socket, SimDriveBus& drives, const ServeOptions& opt, bool& io_error);

}  // namespace teleop::hw::can
