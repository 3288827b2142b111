#include "teleop/hw/can/sim_drive.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace teleop::hw::can {

namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;
std::int64_t s_to_ns(double s) { return static_cast<std::int64_t>(s * 1e9); }
std::int32_t round_i32(double v) {
  if (!std::isfinite(v)) return 0;
  return static_cast<std::int32_t>(std::clamp(std::round(v), -2147483647.0, 2147483647.0));
}
bool is_map(std::uint16_t index) { return (index >= 0x1600 && index <= 0x1603) || (index >= 0x1A00 && index <= 0x1A03); }
bool is_comm(std::uint16_t index) { return (index >= 0x1400 && index <= 0x1403) || (index >= 0x1800 && index <= 0x1803); }
std::uint16_t comm_of_map(std::uint16_t map) { return static_cast<std::uint16_t>(map - 0x200); }
}  // namespace

void validate(const SimDriveParams& p) {
  core::require_range("node", p.node, 1, 127);
  core::require_range("joint", p.joint, 0, 1);
  core::require_positive("counts_per_rad", p.counts_per_rad);
  core::require_positive("rated_torque_Nm", p.rated_torque_Nm);
  core::require_nonnegative("kp_Nm_per_rad", p.kp_Nm_per_rad);
  core::require_nonnegative("kd_Nm_s_per_rad", p.kd_Nm_s_per_rad);
  core::require_nonnegative("current_gain_V_per_A", p.current_gain_V_per_A);
  core::require_nonnegative("quick_stop_kd_Nm_s_per_rad", p.quick_stop_kd_Nm_s_per_rad);
}

SimDrive::SimDrive(const SimDriveParams& p) : p_(p) {
  validate(p_);
  defaults_comm();
  defaults_app();
}

void SimDrive::defaults_comm() {
  const auto n = static_cast<std::uint32_t>(p_.node);
  auto set = [this](std::uint16_t i, std::uint8_t s, std::uint32_t v, std::uint8_t bits, bool w, bool m = false) {
    od_[key(i, s)] = Entry{v, bits, w, m};
  };
  set(0x1000, 0, 0x00020192, 32, false);  // CiA 402, servo drive
  set(0x1001, 0, 0, 8, false, true);
  set(0x1017, 0, 0, 16, true);             // heartbeat off until a master sets it
  set(0x1018, 0, 2, 8, false);
  set(0x1018, 1, 0x00000000, 32, false);   // vendor id: none (simulated)
  set(0x1018, 2, 0x7E1E0402, 32, false);   // product code
  struct Pdo {
    std::uint16_t comm, map;
    std::uint32_t cob;
    std::vector<std::uint32_t> entries;
    bool rx;
  };
  const Pdo pdos[] = {
      {0x1400, 0x1600, kRpdo1Base + n, {map_entry(0x6040, 0, 16), map_entry(0x607A, 0, 32)}, true},
      {0x1800, 0x1A00, kTpdo1Base + n, {map_entry(0x6041, 0, 16), map_entry(0x6064, 0, 32)}, false},
      {0x1801, 0x1A01, kTpdo2Base + n, {map_entry(0x606C, 0, 32)}, false},
  };
  for (const Pdo& d : pdos) {
    set(d.comm, 0, d.rx ? 5 : 2, 8, false);
    set(d.comm, 1, d.cob, 32, true);
    set(d.comm, 2, 0xFF, 8, true);  // asynchronous until configured
    if (d.rx) set(d.comm, 5, 0, 16, true);  // event timer = RPDO deadline (ms), off until configured
    set(d.map, 0, static_cast<std::uint32_t>(d.entries.size()), 8, true);
    for (std::uint8_t s = 1; s <= 8; ++s) set(d.map, s, s <= d.entries.size() ? d.entries[s - 1u] : 0, 32, true);
  }
}

void SimDrive::defaults_app() {
  auto set = [this](std::uint16_t i, std::uint32_t v, std::uint8_t bits, bool w, bool m) {
    od_[key(i, 0)] = Entry{v, bits, w, m};
  };
  set(0x603F, 0, 16, false, true);  // error code
  set(0x6040, 0, 16, true, true);   // controlword
  set(0x6041, 0, 16, false, true);  // statusword
  set(0x6060, 0, 8, true, true);    // modes of operation
  set(0x6061, 0, 8, false, true);   // modes of operation display
  set(0x6064, od(0x6064, 0), 32, false, true);
  set(0x606C, 0, 32, false, true);
  set(0x6071, 0, 16, true, true);
  set(0x6076, static_cast<std::uint32_t>(std::lround(p_.rated_torque_Nm * 1000.0)), 32, false, false);  // mN·m
  set(0x6077, 0, 16, false, true);
  set(0x607A, od(0x6064, 0), 32, true, true);
  set(0x6502, (1u << 7) | (1u << 9), 32, false, false);  // supported modes: CSP, CST
  state_ = cia402::State::NotReadyToSwitchOn;
  prev_cw_ = 0;
  rpdo_latched_ = false;
}

std::uint32_t SimDrive::od(std::uint16_t index, std::uint8_t sub) const {
  const auto it = od_.find(key(index, sub));
  return it == od_.end() ? 0 : it->second.value;
}

void SimDrive::send(const Frame& f, std::vector<Frame>& out) {
  if (silent_) return;
  ++c_.tx;
  out.push_back(f);
}

void SimDrive::boot(std::int64_t now_ns, std::vector<Frame>& out) {
  send(encode_heartbeat(p_.node, NmtState::BootUp), out);
  nmt_ = NmtState::PreOperational;
  last_rpdo_ns_ = -1;
  state_ = cia402::State::SwitchOnDisabled;  // self test passed (transition 1)
  update_statusword();
  const std::uint32_t hb = od(0x1017, 0);
  next_hb_ns_ = now_ns + static_cast<std::int64_t>(hb) * 1'000'000;
}

void SimDrive::power_on(std::int64_t now_ns, std::vector<Frame>& out) {
  start_ns_ = now_ns;
  boot(now_ns, out);
}

void SimDrive::power_on(std::int64_t now_ns, const SimDriveSnapshot& before, std::int64_t away_ns,
                        std::vector<Frame>& out) {
  power_on(now_ns, out);
  if (before.state == cia402::State::Fault && before.error_code != 0) {
    fault(before.error_code, out);  // a latched fault stays until a fault reset
  } else if (before.monitor_armed && before.rpdo_timeout_ms > 0 &&
             (away_ns < 0 || away_ns > static_cast<std::int64_t>(before.rpdo_timeout_ms) * 1'000'000)) {
    ++c_.rpdo_timeouts;
    fault(kEmcyRpdoTimeout, out);  // what its deadline monitor did while the process was away
  }
}

SimDriveSnapshot SimDrive::snapshot() const {
  SimDriveSnapshot s;
  s.node = p_.node;
  s.state = state_;
  s.error_code = static_cast<std::uint16_t>(od(0x603F, 0));
  s.rpdo_timeout_ms = static_cast<std::uint16_t>(od(0x1400, 5));
  s.monitor_armed = last_rpdo_ns_ >= 0;
  return s;
}

void SimDrive::update_statusword() {
  std::uint16_t extra = cia402::sw::kRemote;
  if (state_ == cia402::State::OperationEnabled) extra |= cia402::sw::kTargetReached;
  od_[key(0x6041, 0)].value = cia402::encode_statusword(state_, extra);
}

void SimDrive::apply_controlword(std::uint16_t cw) {
  const cia402::Command cmd = cia402::decode_controlword(cw, prev_cw_);
  prev_cw_ = cw;
  const cia402::State before = state_;
  state_ = cia402::transition(state_, cmd);
  if (before == cia402::State::Fault && state_ != cia402::State::Fault) {
    od_[key(0x603F, 0)].value = 0;
    od_[key(0x1001, 0)].value = 0;
  }
  if (state_ == cia402::State::QuickStopActive && before != state_) quick_stop_since_ns_ = -1;  // set in poll
  if (state_ == cia402::State::OperationEnabled && before != state_ && od(0x6060, 0) == 8) {
    // Entering operation enabled in CSP: a target far from the actual position would jump; real
    // drives take the actual position as the first target only if the master sent it. Keep what
    // the master sent (it follows the actual position while enabling).
  }
  update_statusword();
}

void SimDrive::inject_fault(std::vector<Frame>& out) { fault(p_.faults.emcy_code, out); }

void SimDrive::fault(std::uint16_t code, std::vector<Frame>& out) {
  Emcy e;
  e.node = p_.node;
  e.code = code;
  // error register 0x1001 (CiA 301 §7.5.2.2): generic, plus current / voltage / temperature /
  // communication by the code's class
  const unsigned cls = e.code >> 12;
  e.error_register = static_cast<std::uint8_t>(0x01 | (cls == 2 ? 0x02 : cls == 3 ? 0x04 : cls == 4 ? 0x08
                                                       : cls == 8 ? 0x10 : 0x00));
  od_[key(0x603F, 0)].value = e.code;
  od_[key(0x1001, 0)].value = e.error_register;
  state_ = cia402::State::Fault;  // the fault reaction (motor off) is immediate here
  update_statusword();
  if (nmt_ != NmtState::Stopped) send(encode_emcy(e), out);
}

void SimDrive::poll(std::int64_t now_ns, std::vector<Frame>& out) {
  if (start_ns_ < 0) return;
  const std::int64_t t = now_ns - start_ns_;
  const SimFaults& f = p_.faults;
  if (f.silent_at_s >= 0 && t >= s_to_ns(f.silent_at_s)) silent_ = true;
  if (f.stop_heartbeat_at_s >= 0 && t >= s_to_ns(f.stop_heartbeat_at_s)) hb_stopped_ = true;
  if (f.emcy_at_s >= 0 && !emcy_done_ && t >= s_to_ns(f.emcy_at_s)) {
    emcy_done_ = true;
    inject_fault(out);
  }
  if (state_ == cia402::State::QuickStopActive) {
    if (quick_stop_since_ns_ < 0) quick_stop_since_ns_ = now_ns;
    if (std::abs(velocity_rad_s_) < 0.01 || now_ns - quick_stop_since_ns_ > kNsPerS) {
      state_ = cia402::State::SwitchOnDisabled;  // quick stop option code 2
      update_statusword();
    }
  }
  monitor_rpdo(now_ns, out);
  const std::uint32_t hb = od(0x1017, 0);
  if (hb > 0 && !hb_stopped_ && now_ns >= next_hb_ns_) {
    send(encode_heartbeat(p_.node, nmt_), out);
    next_hb_ns_ += static_cast<std::int64_t>(hb) * 1'000'000;
    if (next_hb_ns_ <= now_ns) next_hb_ns_ = now_ns + static_cast<std::int64_t>(hb) * 1'000'000;
  }
}

void SimDrive::monitor_rpdo(std::int64_t now_ns, std::vector<Frame>& out) {
  const std::int64_t timer_ns = static_cast<std::int64_t>(od(0x1400, 5)) * 1'000'000;
  // This process's own stall (not the master's silence) is not counted, as the adapter does.
  if (last_poll_ns_ >= 0 && timer_ns > 0 && now_ns - last_poll_ns_ > timer_ns / 2 && last_rpdo_ns_ >= 0) {
    last_rpdo_ns_ += now_ns - last_poll_ns_;
    ++c_.own_stalls;
  }
  last_poll_ns_ = now_ns;
  if (timer_ns <= 0 || last_rpdo_ns_ < 0 || nmt_ != NmtState::Operational || silent_) return;
  if (now_ns - last_rpdo_ns_ <= timer_ns) return;
  last_rpdo_ns_ = -1;  // re-armed by the next RPDO
  ++c_.rpdo_timeouts;
  if (state_ != cia402::State::Fault) fault(kEmcyRpdoTimeout, out);
}

void SimDrive::on_frame(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out) {
  if (silent_ || start_ns_ < 0) {
    ++c_.ignored;
    return;
  }
  if (f.error || f.extended || f.rtr || f.len > 8) {
    ++c_.ignored;
    return;
  }
  const CobId c = classify(f.id);
  if (c.function == Function::Nmt) {
    on_nmt(f, now_ns, out);
    return;
  }
  if (c.function == Function::Sync) {
    on_sync(now_ns, out);
    return;
  }
  if (c.node != p_.node) {
    ++c_.ignored;
    return;
  }
  ++c_.rx;
  if (c.function == Function::SdoRx) {
    if (nmt_ == NmtState::PreOperational || nmt_ == NmtState::Operational) on_sdo(f, out);
    return;
  }
  if (c.function == Function::Rpdo1 || c.function == Function::Rpdo2) {
    if (nmt_ == NmtState::Operational) on_rpdo(f, now_ns);
    return;
  }
  ++c_.ignored;
}

void SimDrive::on_nmt(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out) {
  NmtFrame n;
  if (decode_nmt(f, n) != FrameError::Ok || (n.node != 0 && n.node != p_.node)) {
    ++c_.ignored;
    return;
  }
  ++c_.nmt;
  const NmtState before = nmt_;
  switch (n.command) {
    case NmtCommand::Start: nmt_ = NmtState::Operational; break;
    case NmtCommand::Stop: nmt_ = NmtState::Stopped; break;
    case NmtCommand::EnterPreOperational: nmt_ = NmtState::PreOperational; break;
    case NmtCommand::ResetNode:
      defaults_app();
      defaults_comm();
      boot(now_ns, out);
      return;
    case NmtCommand::ResetCommunication:
      defaults_comm();
      if (state_ == cia402::State::OperationEnabled || state_ == cia402::State::QuickStopActive) {
        state_ = cia402::State::SwitchOnDisabled;  // the communication it was driven through is gone
      }
      {
        const cia402::State keep = state_;
        boot(now_ns, out);
        if (keep == cia402::State::Fault) state_ = keep;  // a fault survives a communication reset
        update_statusword();
      }
      return;
  }
  if (nmt_ != NmtState::Operational) last_rpdo_ns_ = -1;  // monitoring only in operational
  if (before == NmtState::Operational && nmt_ != NmtState::Operational &&
      (state_ == cia402::State::OperationEnabled || state_ == cia402::State::QuickStopActive)) {
    state_ = cia402::State::SwitchOnDisabled;  // no more PDOs: take the power off the motor
    update_statusword();
  }
}

std::uint32_t SimDrive::sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size) {
  auto it = od_.find(key(index, sub));
  if (it == od_.end()) {
    return od_.count(key(index, 0)) ? sdo_abort::kNoSubindex : sdo_abort::kNoObject;
  }
  Entry& e = it->second;
  if (!e.writable) return sdo_abort::kReadOnly;
  if (size * 8 != e.bits) return sdo_abort::kLengthMismatch;
  if (index == 0x6060 && value != 8 && value != 10) return sdo_abort::kValueRange;
  if (index == 0x1017 && value > 65535) return sdo_abort::kValueRange;
  if (is_comm(index) && sub == 1) {
    const std::uint32_t old = e.value;
    if (!(old & 0x80000000u) && !(value & 0x80000000u) && old != value) return sdo_abort::kValueRange;
  }
  if (is_comm(index) && sub == 2) {
    if (value > 240 && value != 254 && value != 255) return sdo_abort::kValueRange;
  }
  if (is_map(index)) {
    const bool pdo_valid = !(od(comm_of_map(index), 1) & 0x80000000u);
    if (pdo_valid) return sdo_abort::kUnsupportedAccess;  // remap only a disabled PDO (CiA 301 §7.5.2.36)
    if (sub >= 1) {
      if (od(index, 0) != 0) return sdo_abort::kUnsupportedAccess;  // count must be 0 while entries change
      const auto mi = static_cast<std::uint16_t>(value >> 16);
      const auto ms = static_cast<std::uint8_t>((value >> 8) & 0xFF);
      const auto mb = static_cast<std::uint8_t>(value & 0xFF);
      auto target = od_.find(key(mi, ms));
      if (target == od_.end() || !target->second.mappable || target->second.bits != mb) return sdo_abort::kNotMappable;
      const bool rx = index < 0x1A00;
      if (rx && !target->second.writable) return sdo_abort::kNotMappable;
    } else {
      if (value > 8) return sdo_abort::kValueRange;
      unsigned bits = 0;
      for (std::uint8_t s = 1; s <= value; ++s) {
        const std::uint32_t m = od(index, s);
        if (!od_.count(key(static_cast<std::uint16_t>(m >> 16), static_cast<std::uint8_t>((m >> 8) & 0xFF))))
          return sdo_abort::kNotMappable;
        bits += m & 0xFF;
      }
      if (bits > 64) return sdo_abort::kPdoTooLong;
    }
  }
  e.value = value;
  if (index == 0x6060) od_[key(0x6061, 0)].value = value;
  if (index == 0x1017) next_hb_ns_ = 0;  // the next poll sends one and restarts the period
  if (index == 0x6040) apply_controlword(static_cast<std::uint16_t>(value));
  return 0;
}

void SimDrive::on_sdo(const Frame& f, std::vector<Frame>& out) {
  Sdo s;
  const FrameError e = decode_sdo_request(f, s);
  ++c_.sdo;
  if (e != FrameError::Ok) {
    if (f.len == 8) {  // a well-formed frame we do not support: abort as CiA 301 requires
      ++c_.sdo_aborts;
      send(encode_sdo_abort(p_.node, get_u16(f, 1), f.data[3], sdo_abort::kBadCommand), out);
    }
    return;
  }
  if (s.kind == SdoKind::Abort) return;  // the client gave up: nothing in flight for expedited
  if (s.kind == SdoKind::UploadRequest) {
    const auto it = od_.find(key(s.index, s.sub));
    if (it == od_.end()) {
      ++c_.sdo_aborts;
      send(encode_sdo_abort(p_.node, s.index, s.sub, od_.count(key(s.index, 0)) ? sdo_abort::kNoSubindex : sdo_abort::kNoObject), out);
      return;
    }
    send(encode_sdo_upload_response(p_.node, s.index, s.sub, it->second.value, it->second.bits / 8), out);
    return;
  }
  const std::uint32_t abort = sdo_write(s.index, s.sub, s.value, s.size);
  if (abort != 0) {
    ++c_.sdo_aborts;
    send(encode_sdo_abort(p_.node, s.index, s.sub, abort), out);
  } else {
    send(encode_sdo_download_response(p_.node, s.index, s.sub), out);
  }
}

void SimDrive::on_rpdo(const Frame& f, std::int64_t now_ns) {
  const std::uint16_t comm = classify(f.id).function == Function::Rpdo1 ? 0x1400 : 0x1401;
  if (!od_.count(key(comm, 1))) return;
  const std::uint32_t cob = od(comm, 1);
  if ((cob & 0x80000000u) || (cob & 0x7FF) != f.id) return;
  ++c_.rpdo;
  const std::uint16_t map = static_cast<std::uint16_t>(comm + 0x200);
  unsigned bits = 0;
  for (std::uint8_t s = 1; s <= od(map, 0); ++s) bits += od(map, s) & 0xFF;
  if (f.len * 8u < bits) {
    ++c_.rpdo_length_errors;  // CiA 301: not processed (a real drive may also send EMCY 0x8210)
    return;
  }
  const std::uint32_t type = od(comm, 2);
  if (comm == 0x1400) last_rpdo_ns_ = now_ns;  // the deadline monitor counts from here
  rpdo_ = f;
  rpdo_latched_ = true;
  if (type > 240) apply_rpdo();  // asynchronous (254/255): act on reception, not on SYNC
}

void SimDrive::on_sync(std::int64_t /*now_ns*/, std::vector<Frame>& out) {
  if (nmt_ != NmtState::Operational) return;
  ++c_.syncs;
  if (rpdo_latched_) apply_rpdo();
  Frame f;
  if (tpdo(0x1800, 0x1A00, f)) send(f, out);
  if (tpdo(0x1801, 0x1A01, f)) send(f, out);
}

void SimDrive::apply_rpdo() {
  {
    rpdo_latched_ = false;
    unsigned at = 0;
    std::uint16_t cw = static_cast<std::uint16_t>(od(0x6040, 0));
    bool has_cw = false;
    for (std::uint8_t s = 1; s <= od(0x1600, 0); ++s) {
      const std::uint32_t m = od(0x1600, s);
      const auto mi = static_cast<std::uint16_t>(m >> 16);
      const auto ms = static_cast<std::uint8_t>((m >> 8) & 0xFF);
      const unsigned bytes = (m & 0xFF) / 8;
      std::uint32_t v = 0;
      for (unsigned b = 0; b < bytes && at + b < 8; ++b) v |= static_cast<std::uint32_t>(rpdo_.data[at + b]) << (8 * b);
      at += bytes;
      if (mi == 0x6040) {
        cw = static_cast<std::uint16_t>(v);
        has_cw = true;
      } else {
        od_[key(mi, ms)].value = v;
      }
    }
    if (has_cw) {
      od_[key(0x6040, 0)].value = cw;
      apply_controlword(cw);
    }
  }
}

bool SimDrive::tpdo(std::uint16_t comm, std::uint16_t map, Frame& f) const {
  const std::uint32_t cob = od(comm, 1);
  const std::uint32_t type = od(comm, 2);
  if ((cob & 0x80000000u) || type > 240) return false;
  f = Frame{};
  f.id = cob & 0x7FF;
  unsigned at = 0;
  for (std::uint8_t s = 1; s <= od(map, 0); ++s) {
    const std::uint32_t m = od(map, s);
    const std::uint32_t v = od(static_cast<std::uint16_t>(m >> 16), static_cast<std::uint8_t>((m >> 8) & 0xFF));
    const unsigned bytes = (m & 0xFF) / 8;
    for (unsigned b = 0; b < bytes && at < 8; ++b, ++at) f.data[at] = static_cast<std::uint8_t>((v >> (8 * b)) & 0xFF);
  }
  f.len = static_cast<std::uint8_t>(at);
  return true;
}

double SimDrive::voltage(double position_rad, double velocity_rad_s, double current_A,
                         const plant::DcMotorParams& motor) const {
  double tau = 0.0;
  if (state_ == cia402::State::QuickStopActive) {
    tau = -p_.quick_stop_kd_Nm_s_per_rad * velocity_rad_s;
  } else if (state_ == cia402::State::OperationEnabled && od(0x6060, 0) == 8) {
    const double target = static_cast<double>(static_cast<std::int32_t>(od(0x607A, 0))) / p_.counts_per_rad;
    tau = p_.kp_Nm_per_rad * (target - position_rad) - p_.kd_Nm_s_per_rad * velocity_rad_s;
  } else if (state_ == cia402::State::OperationEnabled && od(0x6060, 0) == 10) {
    tau = static_cast<double>(static_cast<std::int16_t>(od(0x6071, 0))) * 1e-3 * p_.rated_torque_Nm;
  } else {
    return 0.0;  // not powered
  }
  const double i_ref = tau / motor.torque_constant_Nm_per_A;
  return motor.resistance_ohm * i_ref + motor.back_emf_V_s_per_rad * velocity_rad_s +
         p_.current_gain_V_per_A * (i_ref - current_A);
}

void SimDrive::set_actual(double position_rad, double velocity_rad_s, double torque_Nm) {
  velocity_rad_s_ = velocity_rad_s;
  od_[key(0x6064, 0)].value = static_cast<std::uint32_t>(round_i32(position_rad * p_.counts_per_rad));
  od_[key(0x606C, 0)].value = static_cast<std::uint32_t>(round_i32(velocity_rad_s * p_.counts_per_rad));
  const double pm = std::clamp(std::round(torque_Nm / p_.rated_torque_Nm * 1000.0), -32767.0, 32767.0);
  od_[key(0x6077, 0)].value = static_cast<std::uint16_t>(static_cast<std::int16_t>(std::isfinite(pm) ? pm : 0.0));
}

// ---- SimDriveBus ----

SimDriveBus::SimDriveBus(std::vector<SimDriveParams> drives, const plant::ScaraParams& plant) : plant_(plant) {
  if (drives.empty()) throw core::ParamError("drives", "at least one drive is required");
  for (std::size_t i = 0; i < drives.size(); ++i) {
    const std::string k = "drives[" + std::to_string(i) + "].";
    try {
      validate(drives[i]);
    } catch (const core::ParamError& e) {
      throw core::ParamError(k + e.key(), e.detail());
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (drives[j].node == drives[i].node) throw core::ParamError(k + "node", "node id " + std::to_string(drives[i].node) + " is used twice");
      if (drives[j].joint == drives[i].joint) throw core::ParamError(k + "joint", "joint " + std::to_string(drives[i].joint) + " is used twice");
    }
    drives_.push_back(std::make_unique<SimDrive>(drives[i]));
  }
}

std::vector<int> SimDriveBus::nodes() const {
  std::vector<int> n;
  for (const auto& d : drives_) n.push_back(d->params().node);
  return n;
}

void SimDriveBus::power_on(std::int64_t now_ns, std::vector<Frame>& out) {
  t_ns_ = now_ns;
  advance(now_ns);
  for (auto& d : drives_) d->power_on(now_ns, out);
}

void SimDriveBus::power_on(std::int64_t now_ns, const SimBusSnapshot& before, std::vector<Frame>& out) {
  plant_.reset(before.position_rad);  // the arm did not move while the process was away (motors off)
  t_ns_ = now_ns;
  const std::int64_t away_ns = now_ns >= before.t_ns ? now_ns - before.t_ns : -1;
  for (auto& d : drives_) {
    const SimDriveSnapshot* mine = nullptr;
    for (const auto& s : before.drives) {
      if (s.node == d->params().node) mine = &s;
    }
    if (mine) {
      d->power_on(now_ns, *mine, away_ns, out);
    } else {
      d->power_on(now_ns, out);
    }
  }
  advance(now_ns);
}

SimBusSnapshot SimDriveBus::snapshot() const {
  SimBusSnapshot s;
  s.t_ns = t_ns_;
  const core::Vec3 q = plant_.true_position();
  s.position_rad = {q(0), q(1)};
  for (const auto& d : drives_) s.drives.push_back(d->snapshot());
  return s;
}

void SimDriveBus::advance(std::int64_t now_ns) {
  if (t_ns_ < 0) t_ns_ = now_ns;
  double dt = static_cast<double>(now_ns - t_ns_) * 1e-9;
  t_ns_ = std::max(t_ns_, now_ns);
  dt = std::min(dt, 0.1);
  const plant::DcMotorParams& motor = plant_.params().motor;
  while (dt > 1e-9) {
    const double h = std::min(dt, plant_.params().substep_s);  // the drives' loops run at the plant's sub-step
    const core::Vec3 q = plant_.true_position(), w = plant_.true_velocity();
    const Eigen::Vector2d i = plant_.motor_current_A();
    core::Command u;
    for (const auto& d : drives_) {
      const int j = d->params().joint;
      u.effort(j) = d->voltage(q(j), w(j), i(j), motor);
    }
    plant_.step(u, core::Vec3::Zero(), h);
    dt -= h;
  }
  const core::Vec3 q = plant_.true_position(), w = plant_.true_velocity();
  const Eigen::Vector2d current = plant_.motor_current_A();
  for (auto& d : drives_) {
    const int j = d->params().joint;
    d->set_actual(q(j), w(j), motor.torque_constant_Nm_per_A * current(j));
  }
}

void SimDriveBus::on_frame(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out) {
  advance(now_ns);
  for (auto& d : drives_) d->on_frame(f, now_ns, out);
}

void SimDriveBus::poll(std::int64_t now_ns, std::vector<Frame>& out) {
  advance(now_ns);
  for (auto& d : drives_) d->poll(now_ns, out);
}

}  // namespace teleop::hw::can
