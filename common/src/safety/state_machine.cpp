#include "teleop/safety/state_machine.hpp"

#include "teleop/core/error.hpp"

namespace teleop::safety {

TransitionLog::TransitionLog(std::size_t capacity) {
  if (capacity == 0) throw core::ParamError("log_capacity", "the transition log needs capacity >= 1");
  buf_.resize(capacity);
}

const Transition& TransitionLog::operator[](std::size_t i) const noexcept {
  const std::uint64_t first = total_ - size();
  return buf_[static_cast<std::size_t>((first + i) % buf_.size())];
}

const Transition* TransitionLog::at(std::uint64_t n) const noexcept {
  if (n >= total_ || n < total_ - size()) return nullptr;
  return &buf_[static_cast<std::size_t>(n % buf_.size())];
}

void TransitionLog::push(const Transition& t) noexcept {
  buf_[static_cast<std::size_t>(total_ % buf_.size())] = t;
  ++total_;
}

StateMachine::StateMachine(const StateMachineParams& p) : log_(p.log_capacity) {}

void StateMachine::go(NodeState to, double t_s, Cause c, const char* detail) noexcept {
  log_.push({t_s, state_, to, c, detail ? detail : to_string(c)});
  state_ = to;
  since_s_ = t_s;
  ++transitions_;
}

void StateMachine::note(double t_s, Cause c, const char* detail) noexcept {
  log_.push({t_s, state_, state_, c, detail ? detail : to_string(c)});
}

bool StateMachine::remote_valid(double t_s) noexcept {
  if (latched_) return false;  // e-stop holds safe until reset
  if (state_ == NodeState::Idle || state_ == NodeState::Safe) {
    go(NodeState::Aligning, t_s, Cause::RemoteValid, nullptr);
    return true;
  }
  return false;
}

bool StateMachine::remote_stale(double t_s) noexcept {
  if (state_ == NodeState::Aligning || state_ == NodeState::Engaged) {
    go(NodeState::Safe, t_s, Cause::RemoteStale, nullptr);
    return true;
  }
  return false;
}

bool StateMachine::link_lost(double t_s, LinkLoss reason) noexcept {
  if (reason == LinkLoss::None) return false;
  if (state_ == NodeState::Aligning || state_ == NodeState::Engaged) {
    go(NodeState::Safe, t_s, cause_of(reason), nullptr);
    return true;
  }
  return false;
}

bool StateMachine::aligned(double t_s) noexcept {
  if (state_ != NodeState::Aligning) return false;
  go(NodeState::Engaged, t_s, Cause::Aligned, nullptr);
  return true;
}

bool StateMachine::device_fault(double t_s, const char* detail) noexcept {
  if (state_ == NodeState::Fault) return false;
  go(NodeState::Fault, t_s, Cause::DeviceFault, detail);
  return true;
}

bool StateMachine::device_ok(double t_s) noexcept {
  if (state_ != NodeState::Fault) return false;
  go(NodeState::Safe, t_s, Cause::DeviceOk, nullptr);
  return true;
}

bool StateMachine::estop(double t_s, const char* detail) noexcept {
  const bool was = latched_;
  latched_ = true;
  // A faulted device stays in Fault (its own problem first); the latch then keeps it in Safe.
  if (state_ != NodeState::Fault && state_ != NodeState::Safe) {
    go(NodeState::Safe, t_s, Cause::Estop, detail);
    return true;
  }
  if (!was) {
    note(t_s, Cause::Estop, detail);
    return true;
  }
  return false;
}

bool StateMachine::reset(double t_s) noexcept {
  if (!latched_) return false;
  latched_ = false;
  note(t_s, Cause::Reset, nullptr);
  return true;
}

NodeState StateMachine::step(const CycleInputs& in) noexcept {
  const bool was_aligning = state_ == NodeState::Aligning;
  if (in.reset) reset(in.t_s);
  if (in.estop) estop(in.t_s);
  if (!in.device_ok) {
    device_fault(in.t_s, in.device_detail);
  } else {
    device_ok(in.t_s);
  }
  if (in.link != LinkLoss::None) {
    link_lost(in.t_s, in.link);
  } else if (in.remote_valid) {
    remote_valid(in.t_s);
  } else {
    remote_stale(in.t_s);
  }
  if (in.aligned && was_aligning) aligned(in.t_s);
  return state_;
}

}  // namespace teleop::safety
