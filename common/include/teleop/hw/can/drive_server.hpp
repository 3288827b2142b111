#pragma once
// The loop of teleop-candrive: simulated drives (SimDriveBus) served on a SocketCAN interface.
// Wakes on a frame, on the next heartbeat/plant step (≤ 1 ms) or on the stop descriptor
// (a signalfd), whichever comes first (ppoll, EINTR-safe); frames go to the drives with the
// kernel receive time's monotonic counterpart (now), answers are sent at once.
#include "teleop/hw/can/sim_drive.hpp"
#include "teleop/hw/can/socketcan.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace teleop::hw::can {

/// The drives' physical side (the arm's joint positions, each drive's CiA 402 state, latched error
/// and RPDO deadline) in a file that outlives teleop-candrive — a SIGKILL too: the file is a shared
/// mapping, so every store is in the page cache at once, with no system call. A restarted process
/// resumes from it (SimDriveBus::power_on with the snapshot): killing and restarting teleop-candrive
/// is then a drive cut off the bus and reconnected, not a new arm.
class DriveStateFile {
 public:
  /// Opens or creates `path` (throws core::ConfigError naming the path and the error).
  explicit DriveStateFile(const std::string& path);
  ~DriveStateFile();
  DriveStateFile(const DriveStateFile&) = delete;
  DriveStateFile& operator=(const DriveStateFile&) = delete;
  /// What the previous process left; nothing for a new, foreign or half-written file.
  std::optional<SimBusSnapshot> load() const;
  /// Copies `s` into the mapping (a sequence count around it marks a write cut short).
  void store(const SimBusSnapshot& s);

 private:
  void* map_ = nullptr;
  std::size_t size_ = 0;
};

struct ServeOptions {
  double duration_s = 0.0;  ///< stop after this long (0 = until stop_fd is readable)
  int stop_fd = -1;         ///< readable = stop (e.g. a signalfd for SIGINT/SIGTERM); -1 = none
  DriveStateFile* state = nullptr;  ///< resume from it at start, keep it current while serving
};

struct ServeStats {
  std::uint64_t rx = 0, tx = 0, tx_failed = 0, rx_truncated = 0, error_frames = 0;
  double seconds = 0.0;
};

/// Powers the drives on (boot-up messages; from opt.state's snapshot if it holds one) and serves until the duration passes or stop_fd is
/// readable. Never throws. Returns the counters; `io_error` is set on a socket error or a down
/// interface (the loop stops then).
ServeStats serve_drives(SocketCan& socket, SimDriveBus& drives, const ServeOptions& opt, bool& io_error);

}  // namespace teleop::hw::can
