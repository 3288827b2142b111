#pragma once
// One teleoperation node (master or slave): the per-cycle logic shared by live processes and the
// virtual-time runner. Free of DDS and of clocks: the caller hands in the time, the samples that
// arrived and the DDS link counters, and sends the sample this returns.
//
// Cycle: validate arrivals (safety::SampleValidator) -> watchdog (stale / deadline / liveliness)
// -> device.read -> state machine (idle -> aligning -> engaged -> fault/safe) -> command:
//   engaged:   controller.step(local, remote)
//   aligning:  slave: controller.step with the remote position replaced by a rate-limited
//              reference moving from the slave's pose to the master's (no jump); master: zero force
//   otherwise: slave holds position with damping (safety::SafeHold, zero force when its gains are 0);
//              master renders zero force
// -> safety::CommandLimiter (every command, counted) -> device.write -> device.advance(dt)
// -> outgoing sample with the echo fields.
// RTT without clock sync: a sample echoes the newest remote (seq, sender stamp) and how long it was
// held, so RTT = t_receive - echo_t_mono_ns - echo_hold_ns on the originator's own clock.
#include <cmath>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "teleop/control/controller.hpp"
#include "teleop/core/messages.hpp"
#include "teleop/core/time.hpp"
#include "teleop/core/types.hpp"
#include "teleop/hw/device.hpp"
#include "teleop/safety/aligner.hpp"
#include "teleop/safety/limits.hpp"
#include "teleop/safety/safe_command.hpp"
#include "teleop/safety/sample_validator.hpp"
#include "teleop/safety/state_machine.hpp"
#include "teleop/safety/watchdog.hpp"

namespace teleop::node {

enum class Role { Master, Slave };
/// The loop rates a node accepts (Hz): the one range of <role>.rate_hz.
inline constexpr double kMinRate_hz = 1e-3;
inline constexpr double kMaxRate_hz = 1e5;
constexpr const char* to_string(Role r) { return r == Role::Master ? "master" : "slave"; }

using NodeState = safety::NodeState;
using Reject = safety::Reject;
using safety::to_string;  // NodeState, Reject

struct NodeParams {
  Role role = Role::Master;
  std::uint64_t session_id = 0;
  double rate_hz = 1000.0;
  /// Only on one host are the two monotonic clocks the same: then age = now - sender stamp.
  bool same_host_clock = true;
  double slave_per_master = 1.0;     ///< slave position = master position x this (aligning target)
  safety::ValidatorParams validator; ///< session_id and check_age are filled from the fields above
  safety::WatchdogParams watchdog;
  safety::AlignerParams aligner;     ///< in the master's (remote) position units
  safety::LimitsParams limits;
  safety::SafeHoldParams hold;
  /// Effort that holds the device at rest (added to the slave's hold command): 0 for motors, the
  /// mid-range D/A voltage for a biased piezo drive, whose 0 V is one end of its stroke.
  core::Vec3 neutral_effort = core::Vec3::Zero();
};

struct FaultEvent {
  double t_s;
  std::string cause;
};

class Node {
 public:
  Node(NodeParams p, std::unique_ptr<hw::Device> device, std::unique_ptr<control::Controller> controller);

  /// Runs one control cycle at `now_ns` (monotonic) with the samples that arrived since the last
  /// cycle (oldest first), all received at `recv_ns`. Never throws.
  core::StateMsg cycle(std::int64_t now_ns, std::int64_t wall_ns, std::span<const core::StateMsg> arrivals,
                       std::int64_t recv_ns);

  /// Phase-locked master (dds.phase_lock): this cycle's sample, built and sent *before* the
  /// controller steps, so that the slave's reply to it can be used in the same cycle. Reads the
  /// device; the cycle() that follows uses that reading and returns this same sample (its seq is
  /// not advanced twice). The outgoing fields come from the controller's state after the previous
  /// step, as any sample's do. Never throws.
  core::StateMsg publish(std::int64_t now_ns, std::int64_t wall_ns);

  /// DDS status counters of the remote-state reader, polled by the live runner before each cycle.
  void set_link_counters(const safety::LinkCounters& c) { counters_ = c; }
  /// The operator reference (master only), logged for plots; optional.
  void set_reference(std::function<core::Vec3(double)> ref) { reference_ = std::move(ref); }
  /// E-stop (experiment-control message, SIGINT): safe and latched; logged with its cause.
  void estop(std::int64_t now_ns, const char* cause);

  static const std::vector<std::string>& columns();
  /// The row describing the last cycle, matching columns().
  std::span<const double> last_row() const { return row_; }

  NodeState state() const { return sm_.state(); }
  const NodeParams& params() const { return p_; }
  std::uint64_t cycles() const { return cycles_; }
  std::uint64_t rejected(Reject r) const { return validator_.rejected(r); }
  std::uint64_t accepted() const { return validator_.accepted(); }
  std::uint64_t first_seq() const { return first_seq_; }
  std::uint64_t last_seq() const { return have_remote_ ? remote_.hdr.seq : 0; }
  std::uint64_t device_errors() const { return device_errors_; }
  const hw::Device& device() const { return *device_; }
  /// Times the remote's sequence restarted (a new incarnation of the peer, accepted while the
  /// link was down: see cycle()).
  std::uint64_t remote_restarts() const { return remote_restarts_; }
  std::uint64_t clamped() const { return limiter_.clamped(); }
  std::uint64_t clamped(safety::LimitRule r) const { return limiter_.count(r); }
  std::uint64_t link_trips(safety::LinkLoss l) const { return watchdog_.trips(l); }
  const std::vector<double>& rtt_ms() const { return rtt_ms_; }
  const std::vector<double>& one_way_ms() const { return one_way_ms_; }
  /// One-way delay of every arrival of this session, accepted or rejected (same-host clock only):
  /// with reordering, the accepted samples are the early ones, so this is what the network did.
  const std::vector<double>& one_way_all_ms() const { return one_way_all_ms_; }
  const std::vector<FaultEvent>& faults() const { return faults_; }
  const safety::TransitionLog& transitions() const { return sm_.log(); }
  /// Largest change of the commanded effort between consecutive cycles (per axis max), for tests.
  double max_command_step() const { return max_cmd_step_; }
  /// Preallocates the per-sample statistics so the loop does not allocate.
  void reserve(std::size_t samples);

 private:
  double rel_s(std::int64_t ns) const { return static_cast<double>(ns - start_ns_) * 1e-9; }
  void collect_faults();
  // The steps of cycle(), in the order it runs them (the header's comment above describes each).
  struct ArrivalStats {
    double rtt_ms = NAN;      // of the last accepted arrival that echoes one of ours
    double one_way_ms = NAN;  // of the last accepted arrival (same-host clock only)
  };
  ArrivalStats accept_arrivals(std::span<const core::StateMsg> arrivals, std::int64_t recv_ns);
  core::RemoteView remote_view(std::int64_t now_ns, bool link_ok) const;
  hw::Status read_device();
  bool align(bool link_ok, const core::RemoteView& view);
  NodeState step_safety(double t, hw::Status rs, bool link_ok, bool aligned);
  void record_device_fault(double t, hw::Status rs);
  core::Command command(double t, NodeState st, const core::RemoteView& view);
  core::Command write_command(const core::Command& wanted);
  void log_row(std::int64_t now_ns, double t, NodeState st, const core::Command& cmd, const core::RemoteView& view,
               const ArrivalStats& a, const control::Outgoing& o, const core::StateMsg& out);
  core::StateMsg make_out(std::int64_t now_ns, std::int64_t wall_ns, NodeState st, const control::Outgoing& o);

  NodeParams p_;
  std::unique_ptr<hw::Device> device_;
  std::unique_ptr<control::Controller> controller_;
  std::function<core::Vec3(double)> reference_;
  double dt_s_;

  safety::SampleValidator validator_;
  safety::Watchdog watchdog_;
  safety::StateMachine sm_;
  safety::Aligner aligner_;
  safety::CommandLimiter limiter_;
  safety::SafeHold hold_;
  safety::LinkCounters counters_{};
  std::uint64_t log_seen_ = 0;

  std::int64_t start_ns_ = -1;
  std::uint64_t cycles_ = 0;
  std::uint64_t seq_ = 0;
  bool have_remote_ = false;
  core::StateMsg remote_{};
  std::int64_t remote_recv_ns_ = 0;
  std::uint64_t first_seq_ = 0;
  core::Measurement meas_{};
  bool pre_read_ = false;           // publish() read the device for the coming cycle()
  hw::Status pre_read_status_ = hw::Status::Ok;
  bool published_ = false;          // publish() built the coming cycle()'s sample
  core::StateMsg published_out_{};
  core::Command last_cmd_{};
  bool have_cmd_ = false;
  double max_cmd_step_ = 0.0;
  NodeState prev_state_ = NodeState::Idle;
  std::uint64_t device_errors_ = 0;
  hw::Status write_status_ = hw::Status::Ok;  // the previous cycle's write(): acts on this cycle
  bool device_was_ok_ = true;
  bool in_startup_wait_ = false;               // idle -> fault (not_ready) seen, its fault -> safe not yet
  std::string device_cause_;                   // the device's last cause put in faults_
  std::uint64_t remote_restarts_ = 0;
  std::vector<double> rtt_ms_;
  std::vector<double> one_way_ms_;
  std::vector<double> one_way_all_ms_;
  std::vector<FaultEvent> faults_;
  std::vector<double> row_;
};

}  // namespace teleop::node
