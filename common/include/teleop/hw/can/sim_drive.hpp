#pragma once
// A simulated CANopen CiA 402 servo drive (what teleop-candrive runs), answering like a real one:
//  - NMT (CiA 301 §7.3.2): initialisation -> boot-up message -> pre-operational; start, stop,
//    enter pre-operational, reset node (application + communication objects back to defaults),
//    reset communication (0x1000-0x1FFF back to defaults); both resets send a new boot-up;
//  - an object dictionary with expedited SDO upload/download and CiA 301 abort codes (no object,
//    read-only, value range, mapping rules: entries only while the count is 0 and the PDO is
//    disabled, at most 64 mapped bits, only mappable objects);
//  - heartbeat producer at 0x1017 ms (0 = off, the power-on default), in every NMT state;
//  - PDOs packed from and unpacked into the dictionary by their mapping (0x1600/0x1A00/0x1A01):
//    a received RPDO is latched and applied on the next SYNC (transmission type 0..240), every
//    SYNC is answered with TPDO1 and TPDO2 (type 1) — only in NMT operational;
//  - the CiA 402 power state machine (cia402::transition) driven by the controlword; the motor
//    is powered only in operation enabled. The torque demand τ* is, in mode 8 (CSP), the drive's
//    position loop τ* = kp (θ_target − θ) − kd ω, in mode 10 (CST) the target torque; a current
//    loop turns it into the motor voltage: I* = τ*/Kt, V = Ra I* + Ke ω + Kc (I* − I) (feed-
//    forward of the armature equation plus a proportional correction, bandwidth (Ra + Kc)/La),
//    updated every plant sub-step (teleop-candrive: 0.5 ms) and clamped by the plant's supply. Quick stop: τ* = −kq ω until
//    |ω| < 0.01 rad/s (or 1 s), then switch on disabled (quick stop option code 2).
//  - RPDO deadline monitoring (CiA 301 RPDO event timer 0x1400:05, ms, 0 = off): once an RPDO
//    has arrived in NMT operational, none for longer than the timer -> EMCY 0x8250 (RPDO timeout)
//    and CiA 402 Fault (abort connection option 0x6007 = 1, "fault signal"): a drive whose master
//    went away stops on its own and must be fault-reset before it runs again. Time during which
//    this process itself did not run (a poll() gap over half the timer) is not counted: a real
//    drive never stalls, its simulation on a shared CPU does;
//  - fault injection at a time after start: EMCY + fault state, heartbeats stop (the drive keeps
//    working), or the whole node goes silent (no frame at all, it ignores the bus);
//  - a restart of the process that simulates it (power_on with a SimDriveSnapshot, see there):
//    the drive comes back with what a drive cut off the bus keeps — its latched fault, and the
//    fault its deadline monitor raised while it was away.
// SimDriveBus puts one or more SimDrive on the joints of one ScaraPlant (plant/scara.hpp: the
// identified gearmotor of each joint) and advances it in real (or test-given) time.
// Pure logic: frames in, frames out, time passed in; no sockets.
#include "teleop/hw/can/canopen.hpp"
#include "teleop/hw/can/cia402.hpp"
#include "teleop/plant/scara.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace teleop::hw::can {

struct SimFaults {
  double emcy_at_s = -1.0;              ///< EMCY + fault state at this time after start (< 0: never)
  std::uint16_t emcy_code = 0x2310;     ///< continuous over-current
  double stop_heartbeat_at_s = -1.0;    ///< stop producing heartbeats (PDOs continue)
  double silent_at_s = -1.0;            ///< stop sending anything and ignore all frames
};

struct SimDriveParams {
  int node = 1;                     ///< 1..127
  int joint = 0;                    ///< plant joint 0 or 1
  double counts_per_rad = 10000.0 / (2.0 * 3.14159265358979323846);
  double rated_torque_Nm = 1.0;     ///< 1000 ‰ (object 0x6076, in mN·m)
  double kp_Nm_per_rad = 2.0;       ///< CSP position loop stiffness
  double kd_Nm_s_per_rad = 0.1;     ///< CSP position loop damping
  double current_gain_V_per_A = 20.0;  ///< Kc of the current loop
  double quick_stop_kd_Nm_s_per_rad = 0.3;  ///< quick stop brake τ* = −kq ω (the drive's 0x6085 ramp, simplified)
  SimFaults faults;
};

/// Throws core::ParamError ("node", "joint", "counts_per_rad", ...).
void validate(const SimDriveParams& p);

/// What a drive keeps across a restart of the process that simulates it: the process stands for
/// the drive's CAN side; its power stage, its latched fault and the arm are physical and stay.
struct SimDriveSnapshot {
  int node = 0;
  cia402::State state = cia402::State::NotReadyToSwitchOn;
  std::uint16_t error_code = 0;       ///< 0x603F
  std::uint16_t rpdo_timeout_ms = 0;  ///< 0x1400:05 at the time of the snapshot
  bool monitor_armed = false;         ///< an RPDO had arrived in operational: the deadline counts
};

struct SimDriveCounters {
  std::uint64_t rx = 0, tx = 0, sdo = 0, sdo_aborts = 0, rpdo = 0, rpdo_length_errors = 0, syncs = 0, nmt = 0,
                ignored = 0, rpdo_timeouts = 0, own_stalls = 0;
};

class SimDrive {
 public:
  explicit SimDrive(const SimDriveParams& p);

  /// Powers up at `now_ns`: sends the boot-up message (into `out`), enters pre-operational.
  void power_on(std::int64_t now_ns, std::vector<Frame>& out);
  /// Powers up after a restart of the simulating process, `away_ns` after `before` was taken
  /// (< 0: unknown, e.g. another boot): the drive boots in Fault — boot-up message, then the EMCY
  /// of the active error — if it was in Fault, or if its RPDO deadline monitor was armed and
  /// `away_ns` exceeds the timer (EMCY 0x8250: its master's RPDOs stopped while it was away);
  /// otherwise as power_on().
  void power_on(std::int64_t now_ns, const SimDriveSnapshot& before, std::int64_t away_ns, std::vector<Frame>& out);
  SimDriveSnapshot snapshot() const;
  /// A frame from the bus. Frames for other nodes are ignored.
  void on_frame(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out);
  /// Time-driven work: heartbeats, fault injection, quick stop completion.
  void poll(std::int64_t now_ns, std::vector<Frame>& out);

  /// Motor voltage the drive applies now, given the joint state (0 V when not enabled).
  double voltage(double position_rad, double velocity_rad_s, double current_A, const plant::DcMotorParams& motor) const;
  /// Updates the actual values (0x6064, 0x606C, 0x6077) from the plant joint.
  void set_actual(double position_rad, double velocity_rad_s, double torque_Nm);

  NmtState nmt_state() const { return nmt_; }
  cia402::State state() const { return state_; }
  const SimDriveParams& params() const { return p_; }
  const SimDriveCounters& counters() const { return c_; }
  bool silent() const { return silent_; }
  /// Object dictionary value (0 if absent).
  std::uint32_t od(std::uint16_t index, std::uint8_t sub) const;
  /// Injects the configured EMCY fault now (also used by the time trigger).
  void inject_fault(std::vector<Frame>& out);
  /// EMCY `code` + CiA 402 Fault (0x603F = code, 0x1001 from the code's class).
  void fault(std::uint16_t code, std::vector<Frame>& out);

 private:
  struct Entry {
    std::uint32_t value = 0;
    std::uint8_t bits = 32;
    bool writable = true;
    bool mappable = false;
  };
  static std::uint32_t key(std::uint16_t index, std::uint8_t sub) { return (static_cast<std::uint32_t>(index) << 8) | sub; }
  void defaults_comm();
  void defaults_app();
  void boot(std::int64_t now_ns, std::vector<Frame>& out);
  void send(const Frame& f, std::vector<Frame>& out);
  void on_nmt(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out);
  void on_sdo(const Frame& f, std::vector<Frame>& out);
  std::uint32_t sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size);
  void on_sync(std::int64_t now_ns, std::vector<Frame>& out);
  void on_rpdo(const Frame& f, std::int64_t now_ns);
  void monitor_rpdo(std::int64_t now_ns, std::vector<Frame>& out);
  void apply_rpdo();
  bool tpdo(std::uint16_t comm, std::uint16_t map, Frame& f) const;
  void apply_controlword(std::uint16_t cw);
  void update_statusword();

  SimDriveParams p_;
  std::map<std::uint32_t, Entry> od_;
  NmtState nmt_ = NmtState::BootUp;
  cia402::State state_ = cia402::State::NotReadyToSwitchOn;
  std::uint16_t prev_cw_ = 0;
  bool rpdo_latched_ = false;
  Frame rpdo_;
  std::int64_t start_ns_ = -1;
  std::int64_t next_hb_ns_ = 0;
  std::int64_t quick_stop_since_ns_ = 0;
  double velocity_rad_s_ = 0.0;
  std::int64_t last_rpdo_ns_ = -1;  ///< RPDO deadline monitor: last RPDO in operational (-1: not armed)
  std::int64_t last_poll_ns_ = -1;
  bool emcy_done_ = false, hb_stopped_ = false, silent_ = false;
  SimDriveCounters c_;
};

/// The arm and every drive, as kept across a restart of teleop-candrive (drive_server.hpp's
/// DriveStateFile holds it in a file that survives the process, even a SIGKILL).
struct SimBusSnapshot {
  std::int64_t t_ns = 0;  ///< CLOCK_MONOTONIC when taken
  std::array<double, 2> position_rad = {0.0, 0.0};
  std::vector<SimDriveSnapshot> drives;
};

class SimDriveBus {
 public:
  /// Throws core::ParamError on a bad drive ("drives[i].node" ...), duplicate nodes or joints.
  SimDriveBus(std::vector<SimDriveParams> drives, const plant::ScaraParams& plant = {});
  void power_on(std::int64_t now_ns, std::vector<Frame>& out);
  /// After a restart: the arm at rest where `before` left it, each drive powered on with its own
  /// snapshot (matched by node id; a node not in `before` powers on fresh).
  void power_on(std::int64_t now_ns, const SimBusSnapshot& before, std::vector<Frame>& out);
  SimBusSnapshot snapshot() const;
  /// Advances the plant to `now_ns`, then hands the frame to the drives (SYNC answers see the
  /// plant state at the SYNC).
  void on_frame(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out);
  /// Advances the plant to `now_ns` (in steps of at most the plant's sub-step; a gap over 100 ms is skipped,
  /// the motor held) and runs each drive's poll().
  void poll(std::int64_t now_ns, std::vector<Frame>& out);
  SimDrive& drive(std::size_t i) { return *drives_[i]; }
  std::size_t size() const { return drives_.size(); }
  const plant::ScaraPlant& plant() const { return plant_; }
  /// Node ids, for receive filters.
  std::vector<int> nodes() const;

 private:
  void advance(std::int64_t now_ns);
  std::vector<std::unique_ptr<SimDrive>> drives_;
  plant::ScaraPlant plant_;
  std::int64_t t_ns_ = -1;
};

}  // namespace teleop::hw::can
