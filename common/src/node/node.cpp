#include "teleop/node/node.hpp"

#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::node {

const char* to_string(NodeState s) {
  switch (s) {
    case NodeState::Idle: return "idle";
    case NodeState::Aligning: return "aligning";
    case NodeState::Engaged: return "engaged";
    case NodeState::Fault: return "fault";
    case NodeState::Safe: return "safe";
  }
  return "?";
}

const char* to_string(Reject r) {
  switch (r) {
    case Reject::WrongSession: return "wrong_session";
    case Reject::NotFinite: return "not_finite";
    case Reject::OutOfRange: return "out_of_range";
    case Reject::OldSequence: return "old_sequence";
    case Reject::TooOld: return "too_old";
    case Reject::Count: break;
  }
  return "?";
}

const std::vector<std::string>& Node::columns() {
  static const std::vector<std::string> cols = {
      "t_s", "t_mono_s", "state", "x0", "x1", "x2", "v0", "v1", "v2", "f0", "f1", "f2", "u0", "u1", "u2",
      "rx0", "rx1", "rx2", "rf0", "rf1", "rf2", "r_valid", "r_age_ms", "r_seq", "rtt_ms", "one_way_ms",
      "ref0", "ref1", "ref2", "energy_J", "flags"};
  return cols;
}

Node::Node(NodeParams p, std::unique_ptr<hw::Device> device, std::unique_ptr<control::Controller> controller)
    : p_(p), device_(std::move(device)), controller_(std::move(controller)) {
  core::require_range("rate_hz", p_.rate_hz, 1e-3, 1e5);
  core::require_positive("stale_timeout_s", p_.stale_timeout_s);
  core::require_positive("max_sample_age_s", p_.max_sample_age_s);
  core::require_positive("max_abs_value", p_.max_abs_value);
  if (!device_) throw core::ParamError("device", "is required");
  if (!controller_) throw core::ParamError("scheme", "is required");
  dt_s_ = 1.0 / p_.rate_hz;
  row_.assign(columns().size(), 0.0);
}

void Node::reserve(std::size_t samples) {
  rtt_ms_.reserve(samples);
  one_way_ms_.reserve(samples);
}

void Node::transition(NodeState to, std::int64_t now_ns, const std::string& cause) {
  if (to == state_) return;
  if (to == NodeState::Fault || to == NodeState::Safe) {
    faults_.push_back({rel_s(now_ns), std::string(to_string(state_)) + "->" + to_string(to) + ": " + cause});
  }
  state_ = to;
}

void Node::force_safe(std::int64_t now_ns, const std::string& cause) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  transition(NodeState::Safe, now_ns, cause);
}

bool Node::validate(const core::StateMsg& m, std::int64_t recv_ns) {
  auto bad = [&](Reject r) {
    ++rejected_[static_cast<int>(r)];
    return false;
  };
  if (m.hdr.session_id != p_.session_id) return bad(Reject::WrongSession);
  for (int i = 0; i < 3; ++i) {
    const double v[] = {m.position[i], m.velocity[i], m.force[i], m.wave[i]};
    for (double x : v) {
      if (!std::isfinite(x)) return bad(Reject::NotFinite);
      if (std::abs(x) > p_.max_abs_value) return bad(Reject::OutOfRange);
    }
  }
  if (!std::isfinite(m.energy_J)) return bad(Reject::NotFinite);
  if (have_remote_ && m.hdr.seq <= remote_.hdr.seq) return bad(Reject::OldSequence);
  if (p_.same_host_clock && static_cast<double>(recv_ns - m.hdr.t_mono_ns) * 1e-9 > p_.max_sample_age_s) {
    return bad(Reject::TooOld);
  }
  return true;
}

core::StateMsg Node::cycle(std::int64_t now_ns, std::int64_t wall_ns, std::span<const core::StateMsg> arrivals,
                           std::int64_t recv_ns) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  ++cycles_;
  double rtt = NAN, one_way = NAN;
  for (const auto& m : arrivals) {
    if (!validate(m, recv_ns)) continue;
    ++accepted_;
    if (!have_remote_) first_seq_ = m.hdr.seq;
    remote_ = m;
    remote_recv_ns_ = recv_ns;
    have_remote_ = true;
    if (m.hdr.echo_seq > 0 && m.hdr.echo_t_mono_ns > 0) {
      rtt = static_cast<double>(recv_ns - m.hdr.echo_t_mono_ns - m.hdr.echo_hold_ns) * 1e-6;
      rtt_ms_.push_back(rtt);
    }
    if (p_.same_host_clock) {
      one_way = static_cast<double>(recv_ns - m.hdr.t_mono_ns) * 1e-6;
      one_way_ms_.push_back(one_way);
    }
  }

  core::RemoteView view;
  const bool fresh = have_remote_ && static_cast<double>(now_ns - remote_recv_ns_) * 1e-9 < p_.stale_timeout_s;
  if (have_remote_) {
    view.valid = fresh;
    view.age_s = p_.same_host_clock ? static_cast<double>(now_ns - remote_.hdr.t_mono_ns) * 1e-9
                                    : static_cast<double>(now_ns - remote_recv_ns_) * 1e-9;
    for (int i = 0; i < 3; ++i) {
      view.position[i] = remote_.position[i];
      view.velocity[i] = remote_.velocity[i];
      view.force[i] = remote_.force[i];
      view.wave[i] = remote_.wave[i];
    }
    view.energy_J = remote_.energy_J;
    view.seq = remote_.hdr.seq;
  }

  const hw::Status rs = device_->read(meas_);
  if (rs != hw::Status::Ok) {
    ++device_errors_;
    transition(NodeState::Fault, now_ns, std::string("device read: ") + std::string(hw::to_string(rs)));
  }

  // State machine. Engage on the first valid remote sample; a stale link drives to safe; a fresh
  // link after safe re-engages (the controller is reset so integrators do not kick).
  switch (state_) {
    case NodeState::Idle:
    case NodeState::Aligning:
      if (fresh) {
        controller_->reset();
        transition(NodeState::Engaged, now_ns, "remote sample valid");
      }
      break;
    case NodeState::Engaged:
      if (!fresh) transition(NodeState::Safe, now_ns, "no valid remote sample within stale_timeout_s");
      break;
    case NodeState::Safe:
      if (fresh && rs == hw::Status::Ok) {
        controller_->reset();
        transition(NodeState::Engaged, now_ns, "link recovered");
      }
      break;
    case NodeState::Fault:
      if (rs == hw::Status::Ok) transition(NodeState::Safe, now_ns, "device recovered");
      break;
  }

  core::Command cmd;
  if (state_ == NodeState::Engaged) {
    cmd = controller_->step(meas_, view, dt_s_);
  } else {
    // Safe command: zero effort (master renders no force; slave actuators off). Holding with
    // damping is the safety module's job (issue 6).
    cmd = core::Command{};
  }
  last_cmd_ = cmd;
  device_->write(cmd);
  device_->advance(dt_s_);

  const control::Outgoing o = controller_->outgoing(meas_);
  core::StateMsg out;
  out.hdr.seq = ++seq_;
  out.hdr.session_id = p_.session_id;
  out.hdr.t_mono_ns = now_ns;
  out.hdr.t_wall_ns = wall_ns;
  if (have_remote_) {
    out.hdr.echo_seq = remote_.hdr.seq;
    out.hdr.echo_t_mono_ns = remote_.hdr.t_mono_ns;
    out.hdr.echo_hold_ns = now_ns - remote_recv_ns_;
  }
  for (int i = 0; i < 3; ++i) {
    out.position[i] = o.position[i];
    out.velocity[i] = o.velocity[i];
    out.force[i] = o.force[i];
    out.wave[i] = o.wave[i];
  }
  out.energy_J = o.energy_J;
  out.node_state = static_cast<std::uint32_t>(state_);
  out.flags = state_ == NodeState::Engaged ? core::kFlagEngaged : 0u;

  const core::Vec3 ref = reference_ ? reference_(rel_s(now_ns)) : core::Vec3::Constant(NAN);
  double* r = row_.data();
  std::size_t k = 0;
  r[k++] = rel_s(now_ns);
  r[k++] = static_cast<double>(now_ns) * 1e-9;
  r[k++] = static_cast<double>(state_);
  for (int i = 0; i < 3; ++i) r[k++] = meas_.position[i];
  for (int i = 0; i < 3; ++i) r[k++] = meas_.velocity[i];
  for (int i = 0; i < 3; ++i) r[k++] = meas_.force[i];
  for (int i = 0; i < 3; ++i) r[k++] = cmd.effort[i];
  for (int i = 0; i < 3; ++i) r[k++] = view.position[i];
  for (int i = 0; i < 3; ++i) r[k++] = view.force[i];
  r[k++] = view.valid ? 1.0 : 0.0;
  r[k++] = have_remote_ ? view.age_s * 1e3 : NAN;
  r[k++] = static_cast<double>(view.seq);
  r[k++] = rtt;
  r[k++] = one_way;
  for (int i = 0; i < 3; ++i) r[k++] = ref[i];
  r[k++] = o.energy_J;
  r[k++] = static_cast<double>(out.flags);
  return out;
}

}  // namespace teleop::node
