#pragma once
// One teleoperation node (master or slave): the per-cycle logic shared by live processes and the
// virtual-time runner. Free of DDS and of clocks: the caller hands in the time and the samples that
// arrived, and sends the sample this returns.
//
// Cycle: validate arrivals -> remote view -> device.read -> state machine -> controller.step (or the
// safe command) -> device.write -> device.advance(dt) -> outgoing sample with the echo fields.
// RTT without clock sync: a sample echoes the newest remote (seq, sender stamp) and how long it was
// held, so RTT = t_receive - echo_t_mono_ns - echo_hold_ns on the originator's own clock.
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

namespace teleop::node {

enum class Role { Master, Slave };
constexpr const char* to_string(Role r) { return r == Role::Master ? "master" : "slave"; }

/// Safety state (DESIGN.md): idle -> aligning -> engaged -> fault/safe.
enum class NodeState : std::uint32_t { Idle = 0, Aligning = 1, Engaged = 2, Fault = 3, Safe = 4 };
const char* to_string(NodeState s);

/// Why a received sample was not used; counted per cause.
enum class Reject : std::uint8_t { WrongSession = 0, NotFinite, OutOfRange, OldSequence, TooOld, Count };
const char* to_string(Reject r);

struct NodeParams {
  Role role = Role::Master;
  std::uint64_t session_id = 0;
  double rate_hz = 1000.0;
  double stale_timeout_s = 0.05;   ///< no valid sample for this long -> safe
  double max_sample_age_s = 5.0;   ///< a sample older than this on arrival is rejected (one host)
  double max_abs_value = 1e3;      ///< |position|, |velocity|, |force| above this is out of range
  /// Only on one host are the two monotonic clocks the same: then age = now - sender stamp.
  bool same_host_clock = true;
};

struct FaultEvent {
  double t_s;
  std::string cause;
};

/// One CSV row per cycle, fixed columns (see columns()).
class Node {
 public:
  Node(NodeParams p, std::unique_ptr<hw::Device> device, std::unique_ptr<control::Controller> controller);

  /// Runs one control cycle at `now_ns` (monotonic) with the samples that arrived since the last
  /// cycle (oldest first), all received at `recv_ns`. Never throws.
  core::StateMsg cycle(std::int64_t now_ns, std::int64_t wall_ns, std::span<const core::StateMsg> arrivals,
                       std::int64_t recv_ns);

  /// The operator reference (master only), logged for plots; optional.
  void set_reference(std::function<core::Vec3(double)> ref) { reference_ = std::move(ref); }
  /// Forces the safe state (e-stop, link loss reported by DDS status); logged with its cause.
  void force_safe(std::int64_t now_ns, const std::string& cause);

  static const std::vector<std::string>& columns();
  /// The row describing the last cycle, matching columns().
  std::span<const double> last_row() const { return row_; }

  NodeState state() const { return state_; }
  const NodeParams& params() const { return p_; }
  std::uint64_t cycles() const { return cycles_; }
  std::uint64_t rejected(Reject r) const { return rejected_[static_cast<int>(r)]; }
  std::uint64_t device_errors() const { return device_errors_; }
  const std::vector<double>& rtt_ms() const { return rtt_ms_; }
  const std::vector<double>& one_way_ms() const { return one_way_ms_; }
  const std::vector<FaultEvent>& faults() const { return faults_; }
  std::uint64_t accepted() const { return accepted_; }
  std::uint64_t first_seq() const { return first_seq_; }
  std::uint64_t last_seq() const { return have_remote_ ? remote_.hdr.seq : 0; }
  /// Preallocates the per-sample statistics so the loop does not allocate.
  void reserve(std::size_t samples);

 private:
  bool validate(const core::StateMsg& m, std::int64_t recv_ns);
  void transition(NodeState to, std::int64_t now_ns, const std::string& cause);
  double rel_s(std::int64_t ns) const { return static_cast<double>(ns - start_ns_) * 1e-9; }

  NodeParams p_;
  std::unique_ptr<hw::Device> device_;
  std::unique_ptr<control::Controller> controller_;
  std::function<core::Vec3(double)> reference_;
  double dt_s_;

  NodeState state_ = NodeState::Idle;
  std::int64_t start_ns_ = -1;
  std::uint64_t cycles_ = 0;
  std::uint64_t seq_ = 0;
  bool have_remote_ = false;
  core::StateMsg remote_{};
  std::int64_t remote_recv_ns_ = 0;
  core::Measurement meas_{};
  core::Command last_cmd_{};
  std::uint64_t rejected_[static_cast<int>(Reject::Count)] = {};
  std::uint64_t device_errors_ = 0;
  std::uint64_t accepted_ = 0;
  std::uint64_t first_seq_ = 0;
  std::vector<double> rtt_ms_;
  std::vector<double> one_way_ms_;
  std::vector<FaultEvent> faults_;
  std::vector<double> row_;
};

}  // namespace teleop::node
