#include "teleop/hw/can/master.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace teleop::hw::can {

namespace {
std::string object(std::uint16_t index, std::uint8_t sub) { return hex(index, 4) + ":" + hex(sub, 2).substr(2); }
std::int64_t ms_ns(double ms) { return static_cast<std::int64_t>(ms * 1e6); }

void add_pdo(std::vector<SdoStep>& s, std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
             std::span<const std::uint32_t> entries, int event_timer_ms = 0) {
  s.push_back({false, comm, 1, cob | 0x80000000u, 4, 0});  // disable the PDO while it is remapped
  s.push_back({false, comm, 2, 1, 1, 0});                  // transmission type 1: every SYNC
  if (event_timer_ms > 0) {  // RPDO: deadline monitoring by the drive
    s.push_back({false, comm, 5, static_cast<std::uint32_t>(std::min(event_timer_ms, 65535)), 2, 0, true});
  }
  s.push_back({false, map, 0, 0, 1, 0});                   // mapping count 0 before writing entries
  std::uint8_t sub = 1;
  for (std::uint32_t e : entries) s.push_back({false, map, sub++, e, 4, 0});
  s.push_back({false, map, 0, static_cast<std::uint32_t>(entries.size()), 1, 0});
  s.push_back({false, comm, 1, cob, 4, 0});  // enable
}
}  // namespace

std::vector<SdoStep> setup_sequence(int node, DriveMode mode, int heartbeat_ms, int rpdo_timeout_ms) {
  const auto n = static_cast<std::uint32_t>(node);
  std::vector<SdoStep> s;
  s.push_back({true, 0x1000, 0, 0x0192, 4, 0xFFFF});  // device type: profile 402 in the low 16 bits
  s.push_back({false, 0x1017, 0, static_cast<std::uint32_t>(heartbeat_ms), 2, 0});
  s.push_back({false, 0x6060, 0, static_cast<std::uint8_t>(mode_of_operation(mode)), 1, 0});
  add_pdo(s, 0x1400, 0x1600, kRpdo1Base + n, rpdo1_mapping(mode), rpdo_timeout_ms);
  add_pdo(s, 0x1800, 0x1A00, kTpdo1Base + n, tpdo1_mapping());
  add_pdo(s, 0x1801, 0x1A01, kTpdo2Base + n, tpdo2_mapping());
  s.push_back({true, 0x6061, 0, static_cast<std::uint8_t>(mode_of_operation(mode)), 1, 0xFF});  // mode display
  return s;
}

std::string_view to_string(Phase p) {
  switch (p) {
    case Phase::Reset: return "reset";
    case Phase::WaitBoot: return "wait boot-up";
    case Phase::Configure: return "configure";
    case Phase::Starting: return "starting";
    case Phase::Enabling: return "enabling";
    case Phase::Enabled: return "enabled";
    case Phase::Lost: return "lost";
    case Phase::Failed: return "failed";
  }
  return "?";
}

DriveClient::DriveClient(const DriveClientParams& p) : p_(p) {
  core::require_range("node", p.node, 1, 127);
  core::require_range("heartbeat_ms", p.heartbeat_ms, 1, 65535);
  core::require_positive("heartbeat_timeout_ms", p.heartbeat_timeout_ms);
  core::require_positive("sdo_timeout_ms", p.sdo_timeout_ms);
  core::require_range("sdo_retries", p.sdo_retries, 1, 100);
  core::require_nonnegative("boot_wait_ms", p.boot_wait_ms);
  core::require_positive("start_timeout_ms", p.start_timeout_ms);
  core::require_positive("retry_ms", p.retry_ms);
  core::require_nonnegative("fault_reset_interval_ms", p.fault_reset_interval_ms);
  steps_ = setup_sequence(p.node, p.mode, p.heartbeat_ms, static_cast<int>(std::lround(p.heartbeat_timeout_ms)));
}

void DriveClient::enter(Phase ph, std::int64_t now_ns) {
  phase_ = ph;
  phase_since_ns_ = now_ns;
  if (ph == Phase::Configure) {
    step_ = 0;
    sdo_in_flight_ = false;
    sdo_tries_ = 0;
  }
  if (ph == Phase::Reset) reset_since_enabled_ = false;
  if (ph == Phase::Reset || ph == Phase::Lost || ph == Phase::Failed) {
    hb_armed_ = false;
    has_actual_ = false;
    sync_seen_ = false;
  }
  if (ph == Phase::Enabled) {
    faulted_ = false;
    ++c_.enabled_count;
    if (reset_since_enabled_) ++c_.enabled_after_fault_reset;
    reset_since_enabled_ = false;
  }
}

void DriveClient::fault(const std::string& cause) {
  faulted_ = true;
  event_ = true;
  cause_ = cause;
}

std::optional<std::string> DriveClient::take_fault_event() {
  if (!event_) return std::nullopt;
  event_ = false;
  return cause_;
}

// Lost: the drive may be alive with only its heartbeat missing, still holding the last target:
// keep sending RPDOs with quick stop and a safe target so that it brakes and disables.
bool DriveClient::rpdo_due() const {
  return phase_ == Phase::Starting || phase_ == Phase::Enabling || phase_ == Phase::Enabled || phase_ == Phase::Lost;
}

std::uint16_t DriveClient::next_controlword(std::int64_t now_ns) {
  std::uint16_t cw = cia402::controlword_towards_enabled(drive_state_, last_cw_);
  if (phase_ == Phase::Starting) cw = cia402::cw::kDisableVoltage;  // wait for the first statusword
  if (phase_ == Phase::Lost) {
    last_cw_ = cia402::cw::kQuickStop;
    return last_cw_;
  }
  if (quick_stop_ && drive_state_ != cia402::State::Fault) {
    cw = (drive_state_ == cia402::State::OperationEnabled || drive_state_ == cia402::State::QuickStopActive)
             ? cia402::cw::kQuickStop
             : cia402::cw::kDisableVoltage;  // and stay off until released
  }
  if (cw == cia402::cw::kFaultReset) {
    if (now_ns - last_reset_ns_ < ms_ns(p_.fault_reset_interval_ms)) {
      cw = cia402::cw::kDisableVoltage;  // hold bit 7 low until the next allowed edge
    } else {
      last_reset_ns_ = now_ns;
      ++c_.fault_resets;
      reset_since_enabled_ = true;
    }
  }
  last_cw_ = cw;
  return cw;
}

void DriveClient::on_sync(std::int64_t /*now_ns*/) {
  // Not while Starting: the drive answers SYNCs only once it has acted on our NMT start, so the
  // windows before its first TPDO say nothing about lost PDOs.
  if (!rpdo_due() || phase_ == Phase::Starting) return;
  if (sync_seen_ && tpdo1_in_window_ == 0) ++c_.pdo_missing;
  sync_seen_ = true;
  tpdo1_in_window_ = 0;
}

FrameError DriveClient::on_frame(const Frame& f, Function fn, std::int64_t now_ns) {
  switch (fn) {
    case Function::Heartbeat: return on_heartbeat(f, now_ns);
    case Function::Emcy: {
      Emcy e;
      if (auto r = decode_emcy(f, e); r != FrameError::Ok) return r;
      ++c_.emcy;
      last_emcy_ = e;
      if (e.code != 0) fault(describe(e));
      return FrameError::Ok;
    }
    case Function::Tpdo1: return on_tpdo1(f, now_ns);
    case Function::Tpdo2: {
      int n = 0;
      Tpdo2 t;
      if (auto r = decode_tpdo2(f, n, t); r != FrameError::Ok) return r;
      ++c_.tpdo2;
      tpdo2_ = t;
      return FrameError::Ok;
    }
    case Function::SdoTx: return on_sdo(f, now_ns);
    default: return FrameError::WrongId;
  }
}

FrameError DriveClient::on_heartbeat(const Frame& f, std::int64_t now_ns) {
  Heartbeat hb;
  if (auto e = decode_heartbeat(f, hb); e != FrameError::Ok) return e;
  const std::string node = std::to_string(p_.node);
  ++c_.heartbeats;
  last_hb_ns_ = now_ns;
  nmt_ = hb.state;
  if (hb.state == NmtState::BootUp) {
    ++c_.boot_ups;
    if (phase_ == Phase::WaitBoot) {
      enter(Phase::Configure, now_ns);
    } else if (phase_ == Phase::Lost) {
      enter(Phase::Reset, now_ns);
    } else if (phase_ == Phase::Configure && step_ <= 1) {
      enter(Phase::Configure, now_ns);  // the late answer to our reset communication: start over, no fault
    } else if (phase_ == Phase::Configure || phase_ == Phase::Starting || phase_ == Phase::Enabling ||
               phase_ == Phase::Enabled) {
      fault("node " + node + " rebooted (boot-up message in phase " + std::string(to_string(phase_)) + ")");
      enter(Phase::Configure, now_ns);
    }
    return FrameError::Ok;
  }
  if (phase_ == Phase::Lost) {  // it speaks again without a reboot: set it up from scratch
    enter(Phase::Reset, now_ns);
    return FrameError::Ok;
  }
  if (phase_ == Phase::Starting || phase_ == Phase::Enabling || phase_ == Phase::Enabled) {
    if (hb.state == NmtState::Operational) {
      seen_operational_ = true;
      if (phase_ == Phase::Starting) enter(Phase::Enabling, now_ns);
    } else if (seen_operational_) {  // a pre-operational heartbeat sent before our NMT start is no news
      fault("node " + node + " left operational (heartbeat reports " + std::string(to_string(hb.state)) + ")");
      enter(Phase::Reset, now_ns);
    }
  }
  return FrameError::Ok;
}

FrameError DriveClient::on_tpdo1(const Frame& f, std::int64_t now_ns) {
  int n = 0;
  Tpdo1 t;
  if (auto r = decode_tpdo1(f, n, t); r != FrameError::Ok) return r;
  ++c_.tpdo1;
  tpdo1_ = t;
  has_actual_ = true;
  if (sync_seen_ && ++tpdo1_in_window_ > 1) ++c_.pdo_late;
  drive_state_ = cia402::decode_statusword(t.statusword);
  if (phase_ == Phase::Starting) enter(Phase::Enabling, now_ns);
  if (phase_ == Phase::Enabling && drive_state_ == cia402::State::OperationEnabled) {
    enter(Phase::Enabled, now_ns);
  } else if (phase_ == Phase::Enabled && drive_state_ != cia402::State::OperationEnabled && quick_stop_ &&
             drive_state_ != cia402::State::Fault && drive_state_ != cia402::State::FaultReactionActive) {
    enter(Phase::Enabling, now_ns);  // the quick stop we asked for: not a fault
  } else if (phase_ == Phase::Enabled && drive_state_ != cia402::State::OperationEnabled) {
    char sw[8];
    std::snprintf(sw, sizeof sw, "0x%04X", t.statusword);
    fault("node " + std::to_string(p_.node) + " drive left operation enabled: " +
          std::string(cia402::to_string(drive_state_)) + " (statusword " + sw + ")" +
          (last_emcy_ && last_emcy_->code ? "; last " + describe(*last_emcy_) : ""));
    enter(Phase::Enabling, now_ns);
  }
  return FrameError::Ok;
}

FrameError DriveClient::on_sdo(const Frame& f, std::int64_t now_ns) {
  Sdo s;
  if (auto e = decode_sdo_response(f, s); e != FrameError::Ok) return e;
  if (phase_ != Phase::Configure || !sdo_in_flight_ || step_ >= steps_.size()) return FrameError::BadValue;  // unsolicited
  const SdoStep& st = steps_[step_];
  if (s.index != st.index || s.sub != st.sub) return FrameError::BadValue;  // answer to something else
  const std::string node = std::to_string(p_.node);
  sdo_in_flight_ = false;
  if (s.kind == SdoKind::Abort && st.optional) {  // a feature the drive lacks: go on without it
    ++c_.sdo_skipped;
    ++step_;
    sdo_tries_ = 0;
    if (step_ == steps_.size()) nmt_start_pending_ = true;
    return FrameError::Ok;
  }
  if (s.kind == SdoKind::Abort) {
    ++c_.sdo_aborts;
    fault("SDO abort node " + node + " " + object(st.index, st.sub) + " code " + hex(s.value, 8) + " (" +
          sdo_abort_text(s.value) + ")");
    enter(Phase::Failed, now_ns);
    return FrameError::Ok;
  }
  if (st.upload != (s.kind == SdoKind::UploadResponse)) return FrameError::BadValue;
  if (st.upload && st.expect_mask != 0 && (s.value & st.expect_mask) != (st.value & st.expect_mask)) {
    if (st.index == 0x1000) {
      fault("node " + node + " is not a CiA 402 drive (device type " + hex(s.value, 8) + ")");
    } else {
      fault("node " + node + " " + object(st.index, st.sub) + " reads " + hex(s.value, 2) + ", expected " +
            hex(st.value, 2));
    }
    enter(Phase::Failed, now_ns);
    return FrameError::Ok;
  }
  ++step_;
  sdo_tries_ = 0;
  if (step_ == steps_.size()) nmt_start_pending_ = true;
  return FrameError::Ok;
}

void DriveClient::send_sdo(std::int64_t now_ns, std::vector<Frame>& out) {
  const SdoStep& st = steps_[step_];
  out.push_back(st.upload ? encode_sdo_upload(p_.node, st.index, st.sub)
                          : encode_sdo_download(p_.node, st.index, st.sub, st.value, st.size));
  sdo_in_flight_ = true;
  sdo_sent_ns_ = now_ns;
  ++sdo_tries_;
}

void DriveClient::service(std::int64_t now_ns, std::vector<Frame>& out) {
  if (!started_) {
    started_ = true;
    enter(Phase::Reset, now_ns);
  }
  check_heartbeat(now_ns);
  switch (phase_) {
    case Phase::Reset:
      out.push_back(encode_nmt(NmtCommand::ResetCommunication, p_.node));
      enter(Phase::WaitBoot, now_ns);
      break;
    case Phase::WaitBoot:
      // A drive that was already up may not answer reset communication with a boot-up in time.
      if (now_ns - phase_since_ns_ > ms_ns(p_.boot_wait_ms)) enter(Phase::Configure, now_ns);
      break;
    case Phase::Configure: service_configure(now_ns, out); break;
    case Phase::Starting:
    case Phase::Enabling:
      if (quick_stop_) phase_since_ns_ = now_ns;  // held off on purpose: the timeout counts from the release
      if (now_ns - phase_since_ns_ > ms_ns(p_.start_timeout_ms)) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "node %d did not reach operation enabled within %.0f ms (drive %s, phase %s)",
                      p_.node, p_.start_timeout_ms, std::string(cia402::to_string(drive_state_)).c_str(),
                      std::string(to_string(phase_)).c_str());
        fault(buf);
        enter(Phase::Failed, now_ns);
      }
      break;
    case Phase::Enabled:
    case Phase::Lost: break;
    case Phase::Failed:
      if (now_ns - phase_since_ns_ > ms_ns(p_.retry_ms)) enter(Phase::Reset, now_ns);
      break;
  }
}

void DriveClient::check_heartbeat(std::int64_t now_ns) {
  // Silence counts only while we were running: if this process itself was stalled (no service()
  // for more than half the timeout: a starved VM, a swapped-out host), the drive had no chance to
  // be heard either, so the stall is not blamed on it. Frames that did arrive were drained first.
  if (last_service_ns_ != 0 && now_ns - last_service_ns_ > ms_ns(p_.heartbeat_timeout_ms) / 2) {
    last_hb_ns_ += now_ns - last_service_ns_;
    ++c_.own_stalls;
  }
  last_service_ns_ = now_ns;
  if (hb_armed_ && now_ns - last_hb_ns_ > ms_ns(p_.heartbeat_timeout_ms)) {
    ++c_.heartbeat_lost;
    char buf[96];
    std::snprintf(buf, sizeof buf, " (none for %.0f ms, timeout %.0f ms)", static_cast<double>(now_ns - last_hb_ns_) * 1e-6,
                  p_.heartbeat_timeout_ms);
    fault("heartbeat lost node " + std::to_string(p_.node) + buf);
    enter(Phase::Lost, now_ns);
  }
}

void DriveClient::service_configure(std::int64_t now_ns, std::vector<Frame>& out) {
  if (nmt_start_pending_) {
    nmt_start_pending_ = false;
    out.push_back(encode_nmt(NmtCommand::Start, p_.node));
    drive_state_ = cia402::State::NotReadyToSwitchOn;
    last_cw_ = 0;
    // The heartbeat time is written: from now on silence longer than the timeout is a loss.
    hb_armed_ = true;
    seen_operational_ = false;
    last_hb_ns_ = now_ns;
    enter(Phase::Starting, now_ns);
    return;
  }
  if (!sdo_in_flight_) {
    send_sdo(now_ns, out);
  } else if (now_ns - sdo_sent_ns_ > ms_ns(p_.sdo_timeout_ms)) {
    ++c_.sdo_timeouts;
    if (sdo_tries_ >= p_.sdo_retries) {
      const SdoStep& st = steps_[step_];
      char buf[64];
      std::snprintf(buf, sizeof buf, ", %d tries of %.0f ms)", sdo_tries_, p_.sdo_timeout_ms);
      fault("no SDO answer from node " + std::to_string(p_.node) + " (" + object(st.index, st.sub) + buf);
      enter(Phase::Failed, now_ns);
    } else {
      send_sdo(now_ns, out);
    }
  }
}

}  // namespace teleop::hw::can
