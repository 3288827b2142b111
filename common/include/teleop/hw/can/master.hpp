#pragma once
// The master side of one CANopen CiA 402 drive (CiA 301 subset + CiA 402 power state machine),
// written for the control loop: nothing blocks, every step is driven by service(now) and by the
// frames the device hands over. Per node:
//   Reset      send NMT reset communication, wait for the boot-up message (≤ boot_wait_ms);
//   Configure  expedited SDOs, one at a time, each with a timeout and retries (setup_sequence():
//              device type 0x1000 must be a CiA 402 drive, heartbeat time 0x1017, mode of
//              operation 0x6060, RPDO1/TPDO1/TPDO2 communication and mapping 0x1400/0x1600,
//              0x1800/0x1A00, 0x1801/0x1A01 — transmission type 1: on every SYNC; RPDO1's event
//              timer 0x1400:05 = the heartbeat timeout: the drive's own watch on this master);
//   Starting   NMT start, wait for an operational heartbeat or a TPDO;
//   Enabling   controlword from the statusword (cia402::controlword_towards_enabled): a drive in
//              Fault — an EMCY, or a drive that came back after a heartbeat loss with its fault
//              latched (RPDO timeout 0x8250) — gets fault reset 0x80 (a rising edge at most every
//              fault_reset_interval_ms), then shutdown 0x06, switch on 0x07, enable 0x0F;
//   Enabled    operation enabled; the adapter sends the loop's targets.
// A fault event (heartbeat older than heartbeat_timeout_ms -> Lost — time during which this
// process itself did not run, a gap between service() calls over half the timeout, is not counted; EMCY with a non-zero code; the
// drive leaving operation enabled; an SDO abort or no SDO answer -> Failed; the NMT state leaving
// operational) sets faulted() and a cause; faulted() clears when the node is back in Enabled.
// Lost waits for a boot-up or heartbeat, Failed retries after retry_ms; both then start at Reset.
#include "teleop/hw/can/canopen.hpp"
#include "teleop/hw/can/cia402.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace teleop::hw::can {

struct SdoStep {
  bool upload = false;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;  ///< download: value written; upload: expected value under `expect_mask`
  int size = 4;
  std::uint32_t expect_mask = 0;  ///< upload: bits that must equal `value` (0 = read only)
  bool optional = false;  ///< an abort skips this step (counted in DriveCounters::sdo_skipped) instead of failing
};
/// The SDO setup the master writes to a drive (see the header comment), in order. With
/// rpdo_timeout_ms > 0 it also writes RPDO1's event timer 0x1400:05 (the drive's deadline monitor:
/// no RPDO for that long -> EMCY 0x8250 and Fault, so a drive whose master died stops by itself);
/// optional: a drive without the sub-index still runs, unmonitored.
std::vector<SdoStep> setup_sequence(int node, DriveMode mode, int heartbeat_ms, int rpdo_timeout_ms = 0);

struct DriveClientParams {
  int node = 1;
  DriveMode mode = DriveMode::Csp;
  int heartbeat_ms = 50;                 ///< producer time written to 0x1017
  double heartbeat_timeout_ms = 100.0;   ///< consumer: no heartbeat for this long -> Lost
  double sdo_timeout_ms = 100.0;
  int sdo_retries = 3;
  double boot_wait_ms = 300.0;           ///< Reset: wait this long for the boot-up message
  double start_timeout_ms = 1000.0;      ///< Starting/Enabling: operational + enabled within
  double retry_ms = 1000.0;              ///< Failed: start again after
  double fault_reset_interval_ms = 100.0;
};

enum class Phase { Reset, WaitBoot, Configure, Starting, Enabling, Enabled, Lost, Failed };
std::string_view to_string(Phase p);

struct DriveCounters {
  std::uint64_t heartbeats = 0, boot_ups = 0, emcy = 0, tpdo1 = 0, tpdo2 = 0;
  std::uint64_t sdo_timeouts = 0, sdo_aborts = 0, heartbeat_lost = 0, fault_resets = 0;
  std::uint64_t pdo_missing = 0;  ///< SYNC windows that ended without a TPDO1 from this node
  std::uint64_t pdo_late = 0;     ///< TPDO1s beyond the first in one SYNC window (an earlier one's late answer)
  std::uint64_t enabled_count = 0; ///< times the node reached operation enabled
  std::uint64_t own_stalls = 0;    ///< service() gaps > half the heartbeat timeout (not blamed on the drive)
  std::uint64_t sdo_skipped = 0;   ///< optional setup steps the drive aborted (e.g. no RPDO event timer)
  std::uint64_t enabled_after_fault_reset = 0;  ///< times it reached operation enabled through a fault reset
};

class DriveClient {
 public:
  /// Throws core::ParamError on a node id outside 1..127 or non-positive timeouts.
  explicit DriveClient(const DriveClientParams& p);

  /// A frame whose COB-ID names this node (or a heartbeat/boot-up). Returns why it was rejected.
  FrameError on_frame(const Frame& f, Function fn, std::int64_t now_ns);
  /// Timeouts, the next SDO, NMT commands; frames to send are appended to `out`.
  void service(std::int64_t now_ns, std::vector<Frame>& out);
  /// The adapter sent a SYNC at `now_ns` (PDO accounting).
  void on_sync(std::int64_t now_ns);

  /// Whether RPDOs should go to this node now (NMT operational was requested and not lost).
  bool rpdo_due() const;
  /// The controlword for the next RPDO (advances the fault-reset edge logic).
  std::uint16_t next_controlword(std::int64_t now_ns);
  /// While set: quick stop (controlword 0x02: the drive brakes, then switch on disabled) and stay
  /// disabled; no fault event. Cleared: enable again through the normal sequence.
  void set_quick_stop(bool on) { quick_stop_ = on; }
  bool quick_stop() const { return quick_stop_; }

  Phase phase() const { return phase_; }
  bool enabled() const { return phase_ == Phase::Enabled; }
  bool faulted() const { return faulted_; }
  /// A fault event since the last call, with its cause.
  std::optional<std::string> take_fault_event();
  const std::string& fault_cause() const { return cause_; }
  cia402::State drive_state() const { return drive_state_; }
  std::optional<NmtState> nmt_state() const { return nmt_; }
  const Tpdo1& tpdo1() const { return tpdo1_; }
  const Tpdo2& tpdo2() const { return tpdo2_; }
  bool has_actual() const { return has_actual_; }
  const DriveCounters& counters() const { return c_; }
  const DriveClientParams& params() const { return p_; }
  const std::optional<Emcy>& last_emcy() const { return last_emcy_; }

 private:
  void enter(Phase ph, std::int64_t now_ns);
  void fault(const std::string& cause);
  void send_sdo(std::int64_t now_ns, std::vector<Frame>& out);
  FrameError on_sdo(const Frame& f, std::int64_t now_ns);
  FrameError on_heartbeat(const Frame& f, std::int64_t now_ns);
  FrameError on_tpdo1(const Frame& f, std::int64_t now_ns);
  /// A missing heartbeat (not counting this process's own stalls) -> Lost.
  void check_heartbeat(std::int64_t now_ns);
  /// Configure: the SDO sequence (with retries), then NMT start.
  void service_configure(std::int64_t now_ns, std::vector<Frame>& out);

  DriveClientParams p_;
  std::vector<SdoStep> steps_;
  Phase phase_ = Phase::Reset;
  std::int64_t phase_since_ns_ = 0;
  bool started_ = false;
  std::size_t step_ = 0;
  bool sdo_in_flight_ = false;
  std::int64_t sdo_sent_ns_ = 0;
  int sdo_tries_ = 0;
  bool nmt_start_pending_ = false;
  std::int64_t last_hb_ns_ = 0;
  std::int64_t last_service_ns_ = 0;
  bool hb_armed_ = false;
  bool seen_operational_ = false;
  std::optional<NmtState> nmt_;
  cia402::State drive_state_ = cia402::State::NotReadyToSwitchOn;
  std::uint16_t last_cw_ = 0;
  bool reset_since_enabled_ = false;  ///< a fault reset was sent on the way to operation enabled
  std::int64_t last_reset_ns_ = 0;
  Tpdo1 tpdo1_;
  Tpdo2 tpdo2_;
  bool has_actual_ = false;
  int tpdo1_in_window_ = 0;
  bool sync_seen_ = false;
  bool faulted_ = false;
  bool quick_stop_ = false;
  bool event_ = false;
  std::string cause_;
  std::optional<Emcy> last_emcy_;
  DriveCounters c_;
};

}  // namespace teleop::hw::can
