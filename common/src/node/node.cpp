#include "teleop/node/node.hpp"

#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::node {

const std::vector<std::string>& Node::columns() {
  static const std::vector<std::string> cols = {
      "t_s", "t_mono_s", "state", "x0", "x1", "x2", "v0", "v1", "v2", "f0", "f1", "f2", "u0", "u1", "u2",
      "rx0", "rx1", "rx2", "rf0", "rf1", "rf2", "r_valid", "r_age_ms", "r_seq", "rtt_ms", "one_way_ms",
      "ref0", "ref1", "ref2", "energy_J", "flags",
      // Appended (readers find columns by name): what the scheme sent as force (the slave's fused,
      // fault-handled force for the MMS schemes), the secondary force sensor's raw reading, and the
      // energy the network delivered to this port (E_out, tdpa).
      "tx_f0", "tx_f1", "tx_f2", "f_aux0", "f_aux1", "f_aux2", "energy_out_J"};
  return cols;
}

namespace {
safety::ValidatorParams validator_params(const NodeParams& p) {
  safety::ValidatorParams v = p.validator;
  v.session_id = p.session_id;
  v.check_age = p.same_host_clock;
  return v;
}

// The remote-state fields a sample carries, axis by axis (a message into a view, a controller's
// outgoing state into a message).
template <class To, class From>
void copy_state(To& to, const From& from) {
  for (int i = 0; i < 3; ++i) {
    to.position[i] = from.position[i];
    to.velocity[i] = from.velocity[i];
    to.force[i] = from.force[i];
    to.wave[i] = from.wave[i];
  }
  to.energy_J = from.energy_J;
}
}  // namespace

Node::Node(NodeParams p, std::unique_ptr<hw::Device> device, std::unique_ptr<control::Controller> controller)
    : p_(p),
      device_(std::move(device)),
      controller_(std::move(controller)),
      dt_s_(1.0 / p.rate_hz),
      validator_(validator_params(p)),
      watchdog_(p.watchdog),
      sm_(),
      aligner_(p.aligner),
      limiter_(p.limits),
      hold_(p.hold) {
  core::require_range("rate_hz", p_.rate_hz, kMinRate_hz, kMaxRate_hz);
  core::require_positive("slave_per_master", p_.slave_per_master);
  if (!device_) throw core::ParamError("device", "is required");
  if (!controller_) throw core::ParamError("scheme", "is required");
  row_.assign(columns().size(), 0.0);
  faults_.reserve(64);
}

void Node::reserve(std::size_t samples) {
  rtt_ms_.reserve(samples);
  one_way_ms_.reserve(samples);
  one_way_all_ms_.reserve(samples);
}

void Node::estop(std::int64_t now_ns, const char* cause) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  sm_.estop(rel_s(now_ns), cause);
  collect_faults();
}

void Node::collect_faults() {
  const safety::TransitionLog& log = sm_.log();
  for (; log_seen_ < log.total(); ++log_seen_) {
    const safety::Transition* t = log.at(log_seen_);
    if (!t) continue;
    // A device still starting up (CAN drives being configured: not_ready) before the node ever
    // left idle is a wait, not a fault: neither that transition nor its end counts in faults.
    const bool startup_wait = t->from == NodeState::Idle && t->cause == safety::Cause::DeviceFault && t->detail &&
                              std::string_view(t->detail) == hw::to_string(hw::Status::NotReady);
    if (startup_wait) {
      in_startup_wait_ = true;
      continue;
    }
    if (in_startup_wait_ && t->from == NodeState::Fault && t->cause == safety::Cause::DeviceOk) {
      in_startup_wait_ = false;
      continue;
    }
    in_startup_wait_ = false;
    if (t->to == NodeState::Fault || t->to == NodeState::Safe || t->cause == safety::Cause::Estop) {
      faults_.push_back({t->t_s, std::string(safety::to_string(t->from)) + "->" + safety::to_string(t->to) + ": " +
                                     safety::to_string(t->cause) + (t->detail && *t->detail ? std::string(" (") + t->detail + ")" : "")});
    }
  }
}

core::StateMsg Node::cycle(std::int64_t now_ns, std::int64_t wall_ns, std::span<const core::StateMsg> arrivals,
                           std::int64_t recv_ns) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  ++cycles_;
  const double t = rel_s(now_ns);
  const ArrivalStats a = accept_arrivals(arrivals, recv_ns);

  // Link health: staleness of valid samples, DDS deadline and liveliness.
  watchdog_.step(now_ns, have_remote_ ? remote_recv_ns_ : safety::Watchdog::kNoSample, counters_);
  const bool link_ok = have_remote_ && watchdog_.link_ok();
  const core::RemoteView view = remote_view(now_ns, link_ok);

  const hw::Status rs = read_device();
  const bool aligned = align(link_ok, view);
  const NodeState st = step_safety(t, rs, link_ok, aligned);
  record_device_fault(t, rs);

  const core::Command cmd = write_command(command(t, st, view));

  const control::Outgoing o = controller_->outgoing(meas_);
  const core::StateMsg out = published_ ? published_out_ : make_out(now_ns, wall_ns, st, o);
  published_ = false;
  log_row(now_ns, t, st, cmd, view, a, o, out);
  return out;
}

Node::ArrivalStats Node::accept_arrivals(std::span<const core::StateMsg> arrivals, std::int64_t recv_ns) {
  ArrivalStats a;
  for (const auto& m : arrivals) {
    // A restarted peer numbers its samples from 1 again. While the link is down, a sample that is
    // behind in sequence but ahead on the sender's own clock of the last accepted one comes from a
    // new incarnation of the peer, not a replay (which carries its old stamp): restart the sequence.
    if (have_remote_ && !watchdog_.link_ok() && m.hdr.seq > 0 && m.hdr.t_mono_ns > remote_.hdr.t_mono_ns &&
        validator_.classify(m, recv_ns) == Reject::OldSequence) {
      validator_.reset_sequence();
      ++remote_restarts_;
    }
    if (p_.same_host_clock && m.hdr.session_id == p_.session_id &&
        (one_way_all_ms_.size() < one_way_all_ms_.capacity() || one_way_all_ms_.capacity() == 0)) {
      one_way_all_ms_.push_back(static_cast<double>(recv_ns - m.hdr.t_mono_ns) * 1e-6);
    }
    if (!validator_.accept(m, recv_ns)) continue;
    if (!have_remote_) first_seq_ = m.hdr.seq;
    remote_ = m;
    remote_recv_ns_ = recv_ns;
    have_remote_ = true;
    if (m.hdr.echo_seq > 0 && m.hdr.echo_t_mono_ns > 0) {
      a.rtt_ms = static_cast<double>(recv_ns - m.hdr.echo_t_mono_ns - m.hdr.echo_hold_ns) * 1e-6;
      if (rtt_ms_.size() < rtt_ms_.capacity() || rtt_ms_.capacity() == 0) rtt_ms_.push_back(a.rtt_ms);
    }
    if (p_.same_host_clock) {
      a.one_way_ms = static_cast<double>(recv_ns - m.hdr.t_mono_ns) * 1e-6;
      if (one_way_ms_.size() < one_way_ms_.capacity() || one_way_ms_.capacity() == 0) one_way_ms_.push_back(a.one_way_ms);
    }
  }
  return a;
}

core::RemoteView Node::remote_view(std::int64_t now_ns, bool link_ok) const {
  core::RemoteView view;
  if (!have_remote_) return view;
  view.valid = link_ok;
  view.age_s = p_.same_host_clock ? static_cast<double>(now_ns - remote_.hdr.t_mono_ns) * 1e-9
                                  : static_cast<double>(now_ns - remote_recv_ns_) * 1e-9;
  copy_state(view, remote_);
  view.seq = remote_.hdr.seq;
  return view;
}

hw::Status Node::read_device() {
  const hw::Status read_status = pre_read_ ? pre_read_status_ : device_->read(meas_);
  pre_read_ = false;
  // A failed write() (sent after the state machine ran) counts on the next cycle, like a failed read.
  const hw::Status rs = read_status != hw::Status::Ok ? read_status : write_status_;
  if (rs != hw::Status::Ok) ++device_errors_;
  return rs;
}

bool Node::align(bool link_ok, const core::RemoteView& view) {
  // Slave alignment: a reference in the master's units that starts at the slave's own pose and
  // moves to the master's at a bounded speed; aligned when it got there and the slave followed.
  if (p_.role != Role::Slave) return true;
  if (sm_.state() != NodeState::Aligning || !link_ok) return false;
  const core::Vec3 slave_in_master = meas_.position / p_.slave_per_master;
  if (!aligner_.started()) aligner_.start(slave_in_master);
  aligner_.step(slave_in_master, view.position, dt_s_);
  return aligner_.aligned();
}

NodeState Node::step_safety(double t, hw::Status rs, bool link_ok, bool aligned) {
  safety::CycleInputs in;
  in.t_s = t;
  in.device_ok = rs == hw::Status::Ok;
  in.device_detail = hw::to_string(rs).data();
  in.link = watchdog_.cause();
  in.remote_valid = link_ok;
  in.aligned = aligned;
  const NodeState st = sm_.step(in);
  if (st != prev_state_) {
    collect_faults();
    if (st == NodeState::Aligning || st == NodeState::Engaged) controller_->reset();
    if (st == NodeState::Aligning) aligner_.reset();
    if (safety::commands_safe(st)) hold_.enter(meas_);
    if (prev_state_ == NodeState::Safe || prev_state_ == NodeState::Fault || prev_state_ == NodeState::Idle) hold_.release();
    prev_state_ = st;
  }
  return st;
}

void Node::record_device_fault(double t, hw::Status rs) {
  if (rs != hw::Status::Ok) {
    // The device's own words (heartbeat lost, EMCY code, ...) once per episode or new cause; the
    // transition log keeps only the static status name.
    std::string cause = device_->fault_cause();
    if (!cause.empty() && (device_was_ok_ || cause != device_cause_)) {
      faults_.push_back({t, "device " + std::string(hw::to_string(rs)) + ": " + cause});
      device_cause_ = std::move(cause);
    }
  }
  device_was_ok_ = rs == hw::Status::Ok;
}

core::Command Node::command(double t, NodeState st, const core::RemoteView& view) {
  const bool is_slave = p_.role == Role::Slave;
  if (st == NodeState::Engaged) {
    const core::Command cmd = controller_->step(meas_, view, dt_s_);
    if (const char* ev = controller_->fault_event()) faults_.push_back({t, std::string("scheme: ") + ev});
    return cmd;
  }
  if (st == NodeState::Aligning && is_slave && aligner_.started()) {
    core::RemoteView av = view;
    av.position = aligner_.reference();
    av.velocity = core::Vec3::Zero();
    return controller_->step(meas_, av, dt_s_);
  }
  if (is_slave) {
    // Safe states, and the first aligning cycle (the aligner starts on the next one): hold. Never
    // a bare zero effort on the slave: for a biased piezo drive 0 V is the end of its stroke (a
    // 100 um kick that also saturates the stage's hysteresis state).
    core::Command cmd = hold_.step(meas_);
    cmd.effort += p_.neutral_effort;
    return cmd;
  }
  return safety::zero_force();
}

core::Command Node::write_command(const core::Command& wanted) {
  const core::Command cmd = limiter_.apply(wanted, meas_, dt_s_);
  if (have_cmd_) {
    for (int i = 0; i < 3; ++i) max_cmd_step_ = std::max(max_cmd_step_, std::abs(cmd.effort[i] - last_cmd_.effort[i]));
  }
  last_cmd_ = cmd;
  have_cmd_ = true;
  write_status_ = device_->write(cmd);
  device_->advance(dt_s_);
  return cmd;
}

void Node::log_row(std::int64_t now_ns, double t, NodeState st, const core::Command& cmd, const core::RemoteView& view,
                   const ArrivalStats& a, const control::Outgoing& o, const core::StateMsg& out) {
  const core::Vec3 ref = reference_ ? reference_(t) : core::Vec3::Constant(NAN);
  double* r = row_.data();
  std::size_t k = 0;
  r[k++] = t;
  r[k++] = static_cast<double>(now_ns) * 1e-9;
  r[k++] = static_cast<double>(st);
  for (int i = 0; i < 3; ++i) r[k++] = meas_.position[i];
  for (int i = 0; i < 3; ++i) r[k++] = meas_.velocity[i];
  for (int i = 0; i < 3; ++i) r[k++] = meas_.force[i];
  for (int i = 0; i < 3; ++i) r[k++] = cmd.effort[i];
  for (int i = 0; i < 3; ++i) r[k++] = view.position[i];
  for (int i = 0; i < 3; ++i) r[k++] = view.force[i];
  r[k++] = view.valid ? 1.0 : 0.0;
  r[k++] = have_remote_ ? view.age_s * 1e3 : NAN;
  r[k++] = static_cast<double>(view.seq);
  r[k++] = a.rtt_ms;
  r[k++] = a.one_way_ms;
  for (int i = 0; i < 3; ++i) r[k++] = ref[i];
  r[k++] = o.energy_J;
  r[k++] = static_cast<double>(out.flags);
  for (int i = 0; i < 3; ++i) r[k++] = o.force[i];
  for (int i = 0; i < 3; ++i) r[k++] = meas_.force_aux[i];
  r[k++] = o.energy_out_J;
}

core::StateMsg Node::make_out(std::int64_t now_ns, std::int64_t wall_ns, NodeState st, const control::Outgoing& o) {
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
  copy_state(out, o);
  out.node_state = static_cast<std::uint32_t>(st);
  out.flags = (st == NodeState::Engaged ? core::kFlagEngaged : 0u) | (st == NodeState::Fault ? core::kFlagFault : 0u) |
              (sm_.estop_latched() ? core::kFlagEstop : 0u);
  return out;
}

core::StateMsg Node::publish(std::int64_t now_ns, std::int64_t wall_ns) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  pre_read_status_ = device_->read(meas_);
  pre_read_ = true;
  published_out_ = make_out(now_ns, wall_ns, sm_.state(), controller_->outgoing(meas_));
  published_ = true;
  return published_out_;
}

}  // namespace teleop::node
