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
#include <vector>

namespace teleop::hw::can {

/// teleop-candrive's drive flags: one drive per --node, the loop and scaling parameters shared by
/// all, and the fault injection, which acts on one drive.
struct DriveBusFlags {
  std::vector<std::string> nodes;  ///< --node NODE_ID[:JOINT]; JOINT defaults to the flag's position
  double counts_per_rad = SimDriveParams{}.counts_per_rad;
  double rated_torque_Nm = 1.0;
  double kp_Nm_per_rad = SimDriveParams{}.kp_Nm_per_rad;
  double kd_Nm_s_per_rad = SimDriveParams{}.kd_Nm_s_per_rad;
  int fault_node = 0;  ///< the drive the fault flags act on; 0 = the first --node
  double emcy_at_s = -1, stop_heartbeat_at_s = -1, silent_at_s = -1;  ///< < 0: never
  std::string emcy_code = "0x2310";  ///< 0x0001..0xFFFF, any base std::stoul accepts
};
/// One SimDriveParams per --node, in order. Throws core::ConfigError naming the flag and value
/// ("--node '1:x': expected NODE_ID[:JOINT] ..."; exit 2 in teleop-candrive).
std::vector<SimDriveParams> drive_params(const DriveBusFlags& flags);
/// The arm behind the drives: the SCARA model with the drives' own power stage (no DAQ delays, no
/// DAC quantisation) and 0.5 ms RK4 sub-steps (the drives' loops run at 2 kHz).
plant::ScaraParams drive_arm_params();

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
