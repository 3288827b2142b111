#pragma once
// hw::Device over CANopen CiA 402 servo drives on one CAN bus (SocketCAN), one drive per joint.
// Per control cycle the node calls read() then write():
//   read():  drains the bus (TPDOs, heartbeats, EMCY, SDO answers, error frames), runs each
//            drive's DriveClient (setup, heartbeat consumer, CiA 402 enabling), and reports, per
//            joint j of node n:   position_j = p_counts / counts_per_rad          [rad]
//                                 velocity_j = v_counts_per_s / counts_per_rad    [rad/s]
//                                 effort_j   = τ_permille / 1000 · rated_torque_Nm [N·m]
//   write(): per enabled node one RPDO1 with the target — CSP: round(position_ref_j ·
//            counts_per_rad) (a command without position_mode holds the present target);
//            CST: round(effort_j · effort_to_Nm / rated_torque_Nm · 1000) ‰, clamped to ±32767 — then the SYNC
//            when sync_period_ms has passed since the last one (the drives latch their RPDO and
//            answer with their TPDOs on it). A node that is not enabled gets its actual position
//            (CSP) or zero torque (CST) as target, so enabling never makes a jump.
// Both return, in this order of precedence: CommError (the interface is down / a socket error),
// Fault (a node faulted: heartbeat lost, EMCY, drive fault, SDO failure, NMT state lost; bus-off;
// also once for every fault event since the previous call), NotReady (a node is still being set
// up or enabled), Ok. Neither throws; fault_cause() holds the latest cause, e.g.
// "heartbeat lost node 2 (none for 61 ms, timeout 40 ms)" or "EMCY node 1 code 0x2310 (...)".
#include "teleop/hw/can/master.hpp"
#include "teleop/hw/can/transport.hpp"
#include "teleop/hw/device.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace teleop::hw::can {

struct CanNodeConfig {
  int id = 1;                          ///< CANopen node id, 1..127
  int joint = 0;                       ///< joint (axis) index 0..2 of the device
  double counts_per_rad = 10000.0 / (2.0 * 3.14159265358979323846);  ///< encoder counts per radian
  double rated_torque_Nm = 1.0;        ///< the drive's rated torque (0x6076): 1000 ‰
};

struct CanDeviceParams {
  std::string interface = "vcan0";
  std::vector<CanNodeConfig> nodes;
  DriveMode mode = DriveMode::Csp;
  double sync_period_ms = 1.0;         ///< SYNC producer period
  int heartbeat_ms = 50;               ///< heartbeat producer time written to each drive (0x1017)
  double heartbeat_timeout_factor = 2.0;  ///< consumer timeout = factor × heartbeat_ms
  double sdo_timeout_ms = 100.0;
  double start_timeout_ms = 2000.0;    ///< a node must be operation enabled this long after NMT start
  /// N·m per unit of Command.effort (CST): 1 when the scheme commands torque; a scheme that
  /// commands motor volts (the SCARA's) gives its torque per volt, Kt/Ra. Measurement.effort is
  /// reported in N·m.
  double effort_to_Nm = 1.0;
};

/// Throws core::ParamError with key prefix + "interface", "nodes", "nodes[i].id", "nodes[i].joint",
/// "nodes[i].counts_per_rad", "nodes[i].rated_torque_Nm", "sync_period_ms", "heartbeat_ms", ...
void validate(const CanDeviceParams& p, const std::string& prefix = "");
/// "csp" / "cst" -> DriveMode; throws ParamError(key) naming the allowed values otherwise.
DriveMode parse_drive_mode(const std::string& text, const std::string& key = "mode");

struct CanCounters {
  std::uint64_t rx = 0;              ///< frames received (all kinds)
  std::uint64_t tx = 0;              ///< frames sent
  std::uint64_t tx_failed = 0;       ///< sends refused (queue full, interface down)
  std::uint64_t rx_accepted = 0;     ///< decoded and acted on (rx = accepted + rejected + error_frames)
  std::uint64_t rx_rejected = 0;     ///< malformed, truncated or unexpected frames (not acted on)
  std::uint64_t rx_unknown_node = 0; ///< frames for node ids the device does not drive (also rejected)
  std::uint64_t rx_truncated = 0;    ///< short reads from the socket (also rejected)
  std::uint64_t rx_kernel_dropped = 0; ///< frames the kernel dropped, receive queue full (SO_RXQ_OVFL)
  std::uint64_t rx_nmt = 0;          ///< NMT commands seen on the bus (another master, cansend)
  std::uint64_t rx_sync = 0;         ///< SYNCs from another producer
  std::uint64_t error_frames = 0, bus_off = 0, error_passive = 0;
  std::uint64_t syncs = 0;           ///< SYNCs sent
  std::uint64_t pdo_missing = 0, pdo_late = 0;  ///< summed over nodes (DriveCounters)
  std::uint64_t heartbeat_lost = 0, emcy = 0, sdo_timeouts = 0, sdo_aborts = 0;
  std::uint64_t faults = 0;          ///< fault events
};

struct FaultEvent {
  double t_s = 0.0;  ///< device clock
  std::string cause;
};

class CanDevice : public Device {
 public:
  using Clock = std::function<std::int64_t()>;
  /// Validates `p` (ParamError) and opens the transport: `transport` if given (tests: a
  /// LoopbackBus endpoint), else a SocketCan on p.interface with receive filters for the nodes
  /// (core::ConfigError for a missing or non-CAN interface). `clock` defaults to CLOCK_MONOTONIC.
  explicit CanDevice(const CanDeviceParams& p, std::unique_ptr<Transport> transport = nullptr, Clock clock = {});

  Status read(core::Measurement& out) override;
  Status write(const core::Command& cmd) override;
  int dof() const override { return dof_; }

  /// Runs the bus once without a cycle (drains frames, timeouts, SDO steps). read() calls it.
  void service();
  /// Handles one received frame as read() does (exposed for the fuzz test and for tools).
  void handle_frame(const Frame& f);

  /// Quick stop on every node (CiA 402 transition 11: the drives brake and disable) while `on`;
  /// status NotReady, no fault. Released: the nodes are enabled again (holding their position).
  void set_quick_stop(bool on);
  bool all_enabled() const;
  const CanCounters& counters() const;
  std::string fault_cause() const override { return cause_; }
  /// counters() plus the per-node sums that say how the run went: tpdo1, pdo_lost (= pdo_missing −
  /// pdo_late), fault_resets, enabled_after_fault_reset, own_stalls, sdo_skipped.
  std::vector<std::pair<std::string, std::uint64_t>> summary_counters() const override;
  /// The fault events so far (at most the newest 256).
  const std::vector<FaultEvent>& faults() const { return events_; }
  const DriveClient& node(std::size_t i) const { return clients_[i]; }
  std::size_t node_count() const { return clients_.size(); }
  const CanDeviceParams& params() const { return p_; }
  /// The bus as text: "node 1 enabled (operation enabled), node 2 lost (...)".
  std::string describe() const;

 private:
  Status status();
  void flush();
  void record(const std::string& cause);

  CanDeviceParams p_;
  std::unique_ptr<Transport> t_;
  Clock clock_;
  std::vector<DriveClient> clients_;
  std::vector<int> index_of_node_;  // node id -> index in clients_, -1 if not ours
  std::vector<Frame> out_;
  std::vector<std::int32_t> target_counts_;
  int dof_ = 0;
  std::int64_t t0_ns_ = 0;
  std::int64_t next_sync_ns_ = 0;
  bool bus_off_ = false;
  bool comm_error_ = false;
  bool pending_fault_ = false;
  std::string cause_;
  std::vector<FaultEvent> events_;
  mutable CanCounters c_;
};

}  // namespace teleop::hw::can
