#include "teleop/hw/can/can_device.hpp"

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"
#include "teleop/hw/can/socketcan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace teleop::hw::can {

namespace {
std::int32_t to_counts(double rad, double cpr) {
  const double c = std::round(rad * cpr);
  if (!std::isfinite(c)) return 0;
  return static_cast<std::int32_t>(std::clamp(c, static_cast<double>(std::numeric_limits<std::int32_t>::min()),
                                              static_cast<double>(std::numeric_limits<std::int32_t>::max())));
}
std::int16_t to_permille(double torque_Nm, double rated_Nm) {
  const double v = std::round(torque_Nm / rated_Nm * 1000.0);
  if (!std::isfinite(v)) return 0;
  return static_cast<std::int16_t>(std::clamp(v, -32767.0, 32767.0));
}
}  // namespace

DriveMode parse_drive_mode(const std::string& text, const std::string& key) {
  if (text == "csp") return DriveMode::Csp;
  if (text == "cst") return DriveMode::Cst;
  throw core::ParamError(key, "value '" + text + "' is not a supported mode (allowed: csp, cst)");
}

void validate(const CanDeviceParams& p, const std::string& prefix) {
  if (p.interface.empty() || p.interface.size() > 15)
    throw core::ParamError(prefix + "interface", "value '" + p.interface + "' must be a network interface name of 1..15 characters");
  if (p.nodes.empty()) throw core::ParamError(prefix + "nodes", "at least one node is required");
  if (p.nodes.size() > 3) throw core::ParamError(prefix + "nodes", "at most 3 nodes (one per joint), got " + std::to_string(p.nodes.size()));
  for (std::size_t i = 0; i < p.nodes.size(); ++i) {
    const std::string k = prefix + "nodes[" + std::to_string(i) + "].";
    const CanNodeConfig& n = p.nodes[i];
    core::require_range(k + "id", n.id, 1, 127);
    core::require_range(k + "joint", n.joint, 0, 2);
    core::require_positive(k + "counts_per_rad", n.counts_per_rad);
    core::require_positive(k + "rated_torque_Nm", n.rated_torque_Nm);
    for (std::size_t j = 0; j < i; ++j) {
      if (p.nodes[j].id == n.id)
        throw core::ParamError(k + "id", "value " + std::to_string(n.id) + " is already used by nodes[" + std::to_string(j) + "]");
      if (p.nodes[j].joint == n.joint)
        throw core::ParamError(k + "joint", "value " + std::to_string(n.joint) + " is already driven by nodes[" + std::to_string(j) + "]");
    }
  }
  core::require_range(prefix + "sync_period_ms", p.sync_period_ms, 0.1, 1000.0);
  core::require_range(prefix + "heartbeat_ms", p.heartbeat_ms, 1, 65535);
  core::require_range(prefix + "heartbeat_timeout_factor", p.heartbeat_timeout_factor, 1.1, 10.0);
  core::require_range(prefix + "sdo_timeout_ms", p.sdo_timeout_ms, 1.0, 10000.0);
  core::require_range(prefix + "start_timeout_ms", p.start_timeout_ms, 1.0, 60000.0);
  core::require_positive(prefix + "effort_to_Nm", p.effort_to_Nm);
}

CanDevice::CanDevice(const CanDeviceParams& p, std::unique_ptr<Transport> transport, Clock clock)
    : p_(p), t_(std::move(transport)), clock_(std::move(clock)) {
  validate(p_);
  if (!clock_) clock_ = [] { return core::mono_ns(); };
  if (!t_) {
    std::vector<int> ids;
    for (const auto& n : p_.nodes) ids.push_back(n.id);
    t_ = std::make_unique<SocketCan>(p_.interface, filters_for_nodes(ids, true));
  }
  index_of_node_.assign(128, -1);
  for (std::size_t i = 0; i < p_.nodes.size(); ++i) {
    DriveClientParams dp;
    dp.node = p_.nodes[i].id;
    dp.mode = p_.mode;
    dp.heartbeat_ms = p_.heartbeat_ms;
    dp.heartbeat_timeout_ms = p_.heartbeat_timeout_factor * p_.heartbeat_ms;
    dp.sdo_timeout_ms = p_.sdo_timeout_ms;
    dp.start_timeout_ms = p_.start_timeout_ms;
    clients_.emplace_back(dp);
    index_of_node_[static_cast<std::size_t>(p_.nodes[i].id)] = static_cast<int>(i);
    dof_ = std::max(dof_, p_.nodes[i].joint + 1);
  }
  target_counts_.assign(p_.nodes.size(), 0);
  t0_ns_ = clock_();
  next_sync_ns_ = t0_ns_;
  out_.reserve(64);
}

void CanDevice::record(const std::string& cause) {
  ++c_.faults;
  pending_fault_ = true;
  cause_ = cause;
  if (events_.size() >= 256) events_.erase(events_.begin());
  events_.push_back({core::ns_to_s(clock_() - t0_ns_), cause});
}

void CanDevice::handle_frame(const Frame& f) {
  ++c_.rx;
  const std::int64_t now = clock_();
  if (f.error) {
    ++c_.error_frames;
    const BusErrors e = decode_error_frame(f);
    if (e.error_passive) ++c_.error_passive;
    if (e.bus_off) {
      ++c_.bus_off;
      bus_off_ = true;
      record("CAN bus-off on " + p_.interface + " (" + e.text + ")");
    } else if (e.restarted || e.back_to_active) {
      bus_off_ = false;
    }
    return;
  }
  if (f.extended || f.rtr || f.len > 8) {
    ++c_.rx_rejected;
    return;
  }
  bus_off_ = false;  // a frame arrived: the controller is on the bus again
  const CobId c = classify(f.id);
  if (c.function == Function::Nmt) {
    NmtFrame n;
    if (decode_nmt(f, n) == FrameError::Ok) {
      ++c_.rx_nmt;
      ++c_.rx_accepted;
    } else {
      ++c_.rx_rejected;
    }
    return;
  }
  if (c.function == Function::Sync) {
    int counter = 0;
    if (decode_sync(f, counter) == FrameError::Ok) {
      ++c_.rx_sync;
      ++c_.rx_accepted;
    } else {
      ++c_.rx_rejected;
    }
    return;
  }
  if (c.node < 1 || c.node > 127 || index_of_node_[static_cast<std::size_t>(c.node)] < 0) {
    ++c_.rx_unknown_node;
    ++c_.rx_rejected;
    return;
  }
  DriveClient& d = clients_[static_cast<std::size_t>(index_of_node_[static_cast<std::size_t>(c.node)])];
  if (d.on_frame(f, c.function, now) == FrameError::Ok) {
    ++c_.rx_accepted;
  } else {
    ++c_.rx_rejected;
  }
  if (auto ev = d.take_fault_event()) record(*ev);
}

void CanDevice::flush() {
  for (const Frame& f : out_) {
    const IoStatus s = t_->send(f);
    if (s == IoStatus::Ok) {
      ++c_.tx;
    } else {
      ++c_.tx_failed;
      if (s == IoStatus::Down || s == IoStatus::Error) {
        if (!comm_error_) record("CAN send on " + p_.interface + " failed: " + t_->describe_error());
        comm_error_ = true;
      }
    }
  }
  out_.clear();
}

void CanDevice::service() {
  // Bounded: a flooded bus cannot keep the loop here (the rest waits for the next cycle).
  bool io_ok = true;
  for (int i = 0; i < 4096; ++i) {
    Frame f;
    const IoStatus s = t_->receive(f);
    if (s == IoStatus::WouldBlock) break;
    if (s == IoStatus::Ok) {
      handle_frame(f);
      continue;
    }
    if (s == IoStatus::Truncated) {
      ++c_.rx;
      ++c_.rx_truncated;
      ++c_.rx_rejected;
      continue;
    }
    io_ok = false;
    if (!comm_error_) record("CAN receive on " + p_.interface + " failed: " + t_->describe_error());
    comm_error_ = true;
    break;
  }
  const std::int64_t now = clock_();
  for (auto& d : clients_) {
    d.service(now, out_);
    if (auto ev = d.take_fault_event()) record(*ev);
  }
  const std::size_t before = c_.tx_failed;
  flush();
  if (io_ok && c_.tx_failed == before && comm_error_) comm_error_ = false;
}

Status CanDevice::status() {
  Status s = Status::Ok;
  bool not_ready = false, faulted = pending_fault_ || bus_off_;
  for (const auto& d : clients_) {
    if (d.faulted()) faulted = true;
    if (!d.enabled()) not_ready = true;
  }
  pending_fault_ = false;
  if (comm_error_) {
    s = Status::CommError;
  } else if (faulted) {
    s = Status::Fault;
  } else if (not_ready) {
    s = Status::NotReady;
  }
  return s;
}

Status CanDevice::read(core::Measurement& out) {
  service();
  out = core::Measurement{};
  out.t_s = core::ns_to_s(clock_() - t0_ns_);
  for (std::size_t i = 0; i < clients_.size(); ++i) {
    const CanNodeConfig& n = p_.nodes[i];
    const DriveClient& d = clients_[i];
    const auto j = static_cast<Eigen::Index>(n.joint);
    out.position(j) = static_cast<double>(d.tpdo1().position) / n.counts_per_rad;
    out.velocity(j) = static_cast<double>(d.tpdo2().velocity) / n.counts_per_rad;
    out.effort(j) = static_cast<double>(d.tpdo1().torque) * 1e-3 * n.rated_torque_Nm;
  }
  return status();
}

Status CanDevice::write(const core::Command& cmd) {
  const std::int64_t now = clock_();
  const bool finite = cmd.effort.allFinite() && cmd.position_ref.allFinite();
  for (std::size_t i = 0; i < clients_.size(); ++i) {
    DriveClient& d = clients_[i];
    if (!d.rpdo_due()) continue;
    const CanNodeConfig& n = p_.nodes[i];
    const auto j = static_cast<Eigen::Index>(n.joint);
    Rpdo1 r;
    r.controlword = d.next_controlword(now);
    if (!d.enabled()) {
      target_counts_[i] = d.tpdo1().position;  // follow the actual position until enabled
      r.target_position = target_counts_[i];
      r.target_torque = 0;
    } else if (p_.mode == DriveMode::Csp) {
      if (finite && cmd.position_mode) target_counts_[i] = to_counts(cmd.position_ref(j), n.counts_per_rad);
      r.target_position = target_counts_[i];
    } else {
      r.target_torque = finite ? to_permille(cmd.effort(j) * p_.effort_to_Nm, n.rated_torque_Nm) : 0;
    }
    out_.push_back(encode_rpdo1(n.id, p_.mode, r));
  }
  const auto period = static_cast<std::int64_t>(p_.sync_period_ms * 1e6);
  if (now >= next_sync_ns_) {
    out_.push_back(encode_sync());
    ++c_.syncs;
    for (auto& d : clients_) d.on_sync(now);
    next_sync_ns_ += period;
    if (next_sync_ns_ <= now) next_sync_ns_ = now + period;  // after a stall: no burst of SYNCs
  }
  flush();
  const Status s = status();
  if (!finite && s == Status::Ok) return Status::Fault;
  return s;
}

void CanDevice::set_quick_stop(bool on) {
  for (auto& d : clients_) d.set_quick_stop(on);
}

bool CanDevice::all_enabled() const {
  return std::all_of(clients_.begin(), clients_.end(), [](const DriveClient& d) { return d.enabled(); });
}

const CanCounters& CanDevice::counters() const {
  c_.pdo_missing = c_.pdo_late = c_.heartbeat_lost = c_.emcy = c_.sdo_timeouts = c_.sdo_aborts = 0;
  c_.rx_kernel_dropped = t_->dropped();
  for (const auto& d : clients_) {
    c_.pdo_missing += d.counters().pdo_missing;
    c_.pdo_late += d.counters().pdo_late;
    c_.heartbeat_lost += d.counters().heartbeat_lost;
    c_.emcy += d.counters().emcy;
    c_.sdo_timeouts += d.counters().sdo_timeouts;
    c_.sdo_aborts += d.counters().sdo_aborts;
  }
  return c_;
}

std::vector<std::pair<std::string, std::uint64_t>> CanDevice::summary_counters() const {
  const CanCounters& c = counters();
  DriveCounters sum;
  for (const auto& d : clients_) {
    const DriveCounters& n = d.counters();
    sum.tpdo1 += n.tpdo1;
    sum.fault_resets += n.fault_resets;
    sum.enabled_after_fault_reset += n.enabled_after_fault_reset;
    sum.enabled_count += n.enabled_count;
    sum.own_stalls += n.own_stalls;
    sum.sdo_skipped += n.sdo_skipped;
  }
  return {{"rx", c.rx},
          {"tx", c.tx},
          {"tx_failed", c.tx_failed},
          {"rx_accepted", c.rx_accepted},
          {"rx_rejected", c.rx_rejected},
          {"rx_kernel_dropped", c.rx_kernel_dropped},
          {"error_frames", c.error_frames},
          {"syncs", c.syncs},
          {"tpdo1", sum.tpdo1},
          {"pdo_missing", c.pdo_missing},
          {"pdo_late", c.pdo_late},
          {"pdo_lost", c.pdo_missing >= c.pdo_late ? c.pdo_missing - c.pdo_late : 0},
          {"heartbeat_lost", c.heartbeat_lost},
          {"emcy", c.emcy},
          {"faults", c.faults},
          {"enabled", sum.enabled_count},
          {"fault_resets", sum.fault_resets},
          {"enabled_after_fault_reset", sum.enabled_after_fault_reset},
          {"own_stalls", sum.own_stalls},
          {"sdo_timeouts", c.sdo_timeouts},
          {"sdo_aborts", c.sdo_aborts},
          {"sdo_skipped", sum.sdo_skipped}};
}

std::string CanDevice::describe() const {
  std::string s;
  for (const auto& d : clients_) {
    if (!s.empty()) s += ", ";
    s += "node " + std::to_string(d.params().node) + " " + std::string(to_string(d.phase())) + " (" +
         std::string(cia402::to_string(d.drive_state())) + ")";
  }
  return s;
}

}  // namespace teleop::hw::can
