#pragma once
// The vocabulary shared by the safety module: node states, why the link was declared lost, and the
// cause recorded with every state transition. enum class throughout (docs/architecture.md: never strings);
// to_string() returns short static strings for logs and CSV, so logging a cause never allocates.
#include <cstdint>

namespace teleop::safety {

/// Safety state of one node (docs/architecture.md "Safety"). Numbering is part of the wire format
/// (StateMsg::node_state) and matches the former teleop::node::NodeState.
enum class NodeState : std::uint32_t { Idle = 0, Aligning = 1, Engaged = 2, Fault = 3, Safe = 4 };
inline constexpr std::uint32_t kNodeStateCount = 5;

/// Why the watchdog declared the link lost. None = link healthy.
enum class LinkLoss : std::uint8_t { None = 0, DeadlineMissed = 1, LivelinessLost = 2, Stale = 3, Count };

/// What caused a transition (or a change of the e-stop latch) in the StateMachine log.
enum class Cause : std::uint8_t {
  RemoteValid = 0,  ///< a valid, fresh remote sample: idle/safe -> aligning
  Aligned,          ///< the aligner reached the remote pose: aligning -> engaged
  RemoteStale,      ///< the caller's own staleness check: aligning/engaged -> safe
  DeadlineMissed,   ///< link_lost(LinkLoss::DeadlineMissed)
  LivelinessLost,   ///< link_lost(LinkLoss::LivelinessLost)
  StaleTimeout,     ///< link_lost(LinkLoss::Stale): no valid sample within the watchdog timeout
  DeviceFault,      ///< device read/write failed: any -> fault
  DeviceOk,         ///< device healthy again: fault -> safe
  Estop,            ///< e-stop: -> safe, latched
  Reset,            ///< operator reset: clears the e-stop latch
  Count
};

constexpr const char* to_string(NodeState s) noexcept {
  switch (s) {
    case NodeState::Idle: return "idle";
    case NodeState::Aligning: return "aligning";
    case NodeState::Engaged: return "engaged";
    case NodeState::Fault: return "fault";
    case NodeState::Safe: return "safe";
  }
  return "?";
}

constexpr const char* to_string(LinkLoss l) noexcept {
  switch (l) {
    case LinkLoss::None: return "none";
    case LinkLoss::DeadlineMissed: return "deadline_missed";
    case LinkLoss::LivelinessLost: return "liveliness_lost";
    case LinkLoss::Stale: return "stale";
    case LinkLoss::Count: break;
  }
  return "?";
}

constexpr const char* to_string(Cause c) noexcept {
  switch (c) {
    case Cause::RemoteValid: return "remote_valid";
    case Cause::Aligned: return "aligned";
    case Cause::RemoteStale: return "remote_stale";
    case Cause::DeadlineMissed: return "deadline_missed";
    case Cause::LivelinessLost: return "liveliness_lost";
    case Cause::StaleTimeout: return "stale_timeout";
    case Cause::DeviceFault: return "device_fault";
    case Cause::DeviceOk: return "device_ok";
    case Cause::Estop: return "estop";
    case Cause::Reset: return "reset";
    case Cause::Count: break;
  }
  return "?";
}

/// The transition cause that a link loss maps to.
constexpr Cause cause_of(LinkLoss l) noexcept {
  switch (l) {
    case LinkLoss::DeadlineMissed: return Cause::DeadlineMissed;
    case LinkLoss::LivelinessLost: return Cause::LivelinessLost;
    case LinkLoss::None:
    case LinkLoss::Stale:
    case LinkLoss::Count: break;
  }
  return Cause::StaleTimeout;
}

/// True in the states where the node must send the safe command (SafeHold / zero_force) rather
/// than the controller's: everything except Aligning (aligner reference) and Engaged (controller).
constexpr bool commands_safe(NodeState s) noexcept {
  return s == NodeState::Idle || s == NodeState::Fault || s == NodeState::Safe;
}

}  // namespace teleop::safety
