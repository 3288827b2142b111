#include "teleop/hw/can/canopen.hpp"

#include <cstdio>

namespace teleop::hw::can {

namespace {

std::uint8_t node_byte(int n) { return static_cast<std::uint8_t>(n & 0x7F); }
FrameError check_plain(const Frame& f) {
  if (f.extended || f.rtr || f.error) return FrameError::NotCanopen;
  if (f.len > 8) return FrameError::BadLength;
  return FrameError::Ok;
}
}  // namespace

std::string hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, static_cast<unsigned>(v));
  return buf;
}

CobId classify(std::uint32_t id) {
  if (id > 0x7FF) return {Function::Unknown, 0};
  if (id == kNmtId) return {Function::Nmt, 0};
  if (id == kSyncId) return {Function::Sync, 0};
  const int node = static_cast<int>(id & 0x7F);
  if (node == 0) return {Function::Unknown, 0};
  switch (id & 0x780) {
    case kEmcyBase: return {Function::Emcy, node};
    case kTpdo1Base: return {Function::Tpdo1, node};
    case kRpdo1Base: return {Function::Rpdo1, node};
    case kTpdo2Base: return {Function::Tpdo2, node};
    case kRpdo2Base: return {Function::Rpdo2, node};
    case kSdoTxBase: return {Function::SdoTx, node};
    case kSdoRxBase: return {Function::SdoRx, node};
    case kHeartbeatBase: return {Function::Heartbeat, node};
    default: return {Function::Unknown, node};
  }
}

std::string_view to_string(Function f) {
  switch (f) {
    case Function::Nmt: return "NMT";
    case Function::Sync: return "SYNC";
    case Function::Emcy: return "EMCY";
    case Function::Tpdo1: return "TPDO1";
    case Function::Rpdo1: return "RPDO1";
    case Function::Tpdo2: return "TPDO2";
    case Function::Rpdo2: return "RPDO2";
    case Function::SdoTx: return "SDO tx";
    case Function::SdoRx: return "SDO rx";
    case Function::Heartbeat: return "heartbeat";
    case Function::Unknown: return "unknown";
  }
  return "?";
}

std::string_view to_string(NmtCommand c) {
  switch (c) {
    case NmtCommand::Start: return "start";
    case NmtCommand::Stop: return "stop";
    case NmtCommand::EnterPreOperational: return "enter pre-operational";
    case NmtCommand::ResetNode: return "reset node";
    case NmtCommand::ResetCommunication: return "reset communication";
  }
  return "?";
}

std::string_view to_string(NmtState s) {
  switch (s) {
    case NmtState::BootUp: return "boot-up";
    case NmtState::Stopped: return "stopped";
    case NmtState::Operational: return "operational";
    case NmtState::PreOperational: return "pre-operational";
  }
  return "?";
}

Frame encode_nmt(NmtCommand c, int node) { return make_frame(kNmtId, {static_cast<std::uint8_t>(c), node_byte(node)}); }

FrameError decode_nmt(const Frame& f, NmtFrame& out) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  if (f.id != kNmtId) return FrameError::WrongId;
  if (f.len != 2) return FrameError::BadLength;
  const std::uint8_t c = f.data[0];
  if (c != 0x01 && c != 0x02 && c != 0x80 && c != 0x81 && c != 0x82) return FrameError::BadValue;
  if (f.data[1] > 127) return FrameError::BadValue;
  out.command = static_cast<NmtCommand>(c);
  out.node = f.data[1];
  return FrameError::Ok;
}

Frame encode_heartbeat(int node, NmtState s) {
  return make_frame(kHeartbeatBase + node_byte(node), {static_cast<std::uint8_t>(s)});
}

FrameError decode_heartbeat(const Frame& f, Heartbeat& out) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  const CobId c = classify(f.id);
  if (c.function != Function::Heartbeat) return FrameError::WrongId;
  if (f.len != 1) return FrameError::BadLength;
  const std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the node-guarding toggle bit
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) return FrameError::BadValue;
  out.node = c.node;
  out.state = static_cast<NmtState>(s);
  return FrameError::Ok;
}

Frame encode_sync(int counter) {
  if (counter >= 1 && counter <= 240) return make_frame(kSyncId, {static_cast<std::uint8_t>(counter)});
  return make_frame(kSyncId, {});
}

FrameError decode_sync(const Frame& f, int& counter) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  if (f.id != kSyncId) return FrameError::WrongId;
  if (f.len == 0) {
    counter = 0;
    return FrameError::Ok;
  }
  if (f.len != 1) return FrameError::BadLength;
  if (f.data[0] < 1 || f.data[0] > 240) return FrameError::BadValue;
  counter = f.data[0];
  return FrameError::Ok;
}

Frame encode_emcy(const Emcy& e) {
  Frame f = make_frame(kEmcyBase + node_byte(e.node), {0, 0, e.error_register, e.vendor[0], e.vendor[1], e.vendor[2],
                                                      e.vendor[3], e.vendor[4]});
  put_u16(f, 0, e.code);
  return f;
}

FrameError decode_emcy(const Frame& f, Emcy& out) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  const CobId c = classify(f.id);
  if (c.function != Function::Emcy) return FrameError::WrongId;
  if (f.len != 8) return FrameError::BadLength;
  out.node = c.node;
  out.code = get_u16(f, 0);
  out.error_register = f.data[2];
  for (std::size_t i = 0; i < 5; ++i) out.vendor[i] = f.data[3 + i];
  return FrameError::Ok;
}

std::string emcy_code_text(std::uint16_t code) {
  switch (code) {  // CiA 301 table 21 and the CiA 402 drive codes most drives emit
    case 0x0000: return "error reset or no error";
    case 0x1000: return "generic error";
    case 0x2310: return "continuous over-current";
    case 0x2320: return "short circuit at outputs";
    case 0x3210: return "DC link over-voltage";
    case 0x3220: return "DC link under-voltage";
    case 0x4210: return "excess temperature device";
    case 0x4310: return "excess temperature drive";
    case 0x5530: return "data storage (EEPROM)";
    case 0x6010: return "software reset (watchdog)";
    case 0x7121: return "motor blocked";
    case 0x7305: return "incremental sensor 1 fault";
    case 0x8110: return "CAN overrun (objects lost)";
    case 0x8120: return "CAN in error passive mode";
    case 0x8130: return "life guard or heartbeat error";
    case 0x8140: return "recovered from bus off";
    case 0x8210: return "PDO not processed due to length error";
    case 0x8220: return "PDO length exceeded";
    case 0x8250: return "RPDO timeout";
    case 0x8611: return "following error";
    case 0x9000: return "external error";
    case 0xFF00: return "device specific";
    default: break;
  }
  switch (code >> 12) {
    case 0x0: return "error reset class";
    case 0x1: return "generic error class";
    case 0x2: return "current class";
    case 0x3: return "voltage class";
    case 0x4: return "temperature class";
    case 0x5: return "device hardware class";
    case 0x6: return "device software class";
    case 0x7: return "additional modules class";
    case 0x8: return "monitoring class";
    case 0x9: return "external error class";
    case 0xF: return (code >> 8) == 0xFF ? "device specific" : "additional functions class";
    default: return "reserved code";
  }
}

std::string error_register_text(std::uint8_t reg) {
  static constexpr const char* kBits[8] = {"generic", "current", "voltage", "temperature",
                                           "communication", "device profile", "reserved", "manufacturer"};
  std::string s;
  for (int b = 0; b < 8; ++b) {
    if (reg & (1u << b)) {
      if (!s.empty()) s += ", ";
      s += kBits[b];
    }
  }
  return s.empty() ? "none" : s;
}

std::string describe(const Emcy& e) {
  std::string s = "EMCY node " + std::to_string(e.node) + " code " + hex(e.code, 4) + " (" + emcy_code_text(e.code) +
                  ") register " + hex(e.error_register, 2) + " (" + error_register_text(e.error_register) + ") vendor";
  char buf[8];
  for (std::uint8_t b : e.vendor) {
    std::snprintf(buf, sizeof buf, " %02X", b);
    s += buf;
  }
  return s;
}

// ---- SDO ----
namespace {
Frame sdo_frame(std::uint32_t cob, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub, std::uint32_t value) {
  Frame f;
  f.id = cob;
  f.len = 8;
  f.data[0] = cmd;
  put_u16(f, 1, index);
  f.data[3] = sub;
  put_u32(f, 4, value);
  return f;
}
std::uint32_t masked(std::uint32_t v, int size) { return size >= 4 ? v : (v & ((1u << (8 * size)) - 1u)); }
int clamp_size(int size) { return size < 1 ? 1 : (size > 4 ? 4 : size); }
}  // namespace

Frame encode_sdo_download(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size) {
  size = clamp_size(size);
  const auto cmd = static_cast<std::uint8_t>(0x23 | ((4 - size) << 2));  // ccs=1, expedited, size indicated
  return sdo_frame(kSdoRxBase + node_byte(node), cmd, index, sub, masked(value, size));
}
Frame encode_sdo_upload(int node, std::uint16_t index, std::uint8_t sub) {
  return sdo_frame(kSdoRxBase + node_byte(node), 0x40, index, sub, 0);
}
Frame encode_sdo_upload_response(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size) {
  size = clamp_size(size);
  const auto cmd = static_cast<std::uint8_t>(0x43 | ((4 - size) << 2));  // scs=2, expedited, size indicated
  return sdo_frame(kSdoTxBase + node_byte(node), cmd, index, sub, masked(value, size));
}
Frame encode_sdo_download_response(int node, std::uint16_t index, std::uint8_t sub) {
  return sdo_frame(kSdoTxBase + node_byte(node), 0x60, index, sub, 0);
}
Frame encode_sdo_abort(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t code, bool to_server) {
  return sdo_frame((to_server ? kSdoRxBase : kSdoTxBase) + node_byte(node), 0x80, index, sub, code);
}

FrameError decode_sdo_request(const Frame& f, Sdo& out) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  const CobId c = classify(f.id);
  if (c.function != Function::SdoRx) return FrameError::WrongId;
  if (f.len != 8) return FrameError::BadLength;  // CiA 301: SDO frames always carry 8 bytes
  const std::uint8_t cmd = f.data[0];
  Sdo s;
  s.node = c.node;
  s.index = get_u16(f, 1);
  s.sub = f.data[3];
  switch (cmd >> 5) {
    case 1: {  // initiate download
      if (!(cmd & 0x02)) return FrameError::Unsupported;  // segmented
      s.kind = SdoKind::DownloadRequest;
      s.size = (cmd & 0x01) ? 4 - ((cmd >> 2) & 0x03) : 4;
      s.value = masked(get_u32(f, 4), s.size);
      break;
    }
    case 2:  // initiate upload
      if (cmd & 0x1F) return FrameError::BadValue;
      s.kind = SdoKind::UploadRequest;
      break;
    case 4:  // abort
      s.kind = SdoKind::Abort;
      s.value = get_u32(f, 4);
      break;
    case 0:
    case 3:
    case 5:
    case 6: return FrameError::Unsupported;  // segmented / block transfers
    default: return FrameError::BadValue;
  }
  out = s;
  return FrameError::Ok;
}

FrameError decode_sdo_response(const Frame& f, Sdo& out) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  const CobId c = classify(f.id);
  if (c.function != Function::SdoTx) return FrameError::WrongId;
  if (f.len != 8) return FrameError::BadLength;
  const std::uint8_t cmd = f.data[0];
  Sdo s;
  s.node = c.node;
  s.index = get_u16(f, 1);
  s.sub = f.data[3];
  switch (cmd >> 5) {
    case 2: {  // initiate upload response
      if (!(cmd & 0x02)) return FrameError::Unsupported;  // segmented upload follows
      s.kind = SdoKind::UploadResponse;
      s.size = (cmd & 0x01) ? 4 - ((cmd >> 2) & 0x03) : 4;
      s.value = masked(get_u32(f, 4), s.size);
      break;
    }
    case 3:  // initiate download response
      if (cmd & 0x1F) return FrameError::BadValue;
      s.kind = SdoKind::DownloadResponse;
      break;
    case 4:
      s.kind = SdoKind::Abort;
      s.value = get_u32(f, 4);
      break;
    case 0:
    case 1:
    case 5:
    case 6: return FrameError::Unsupported;
    default: return FrameError::BadValue;
  }
  out = s;
  return FrameError::Ok;
}

std::string sdo_abort_text(std::uint32_t code) {
  switch (code) {
    case 0x05030000: return "toggle bit not alternated";
    case 0x05040000: return "SDO protocol timed out";
    case 0x05040001: return "client/server command specifier not valid or unknown";
    case 0x05040005: return "out of memory";
    case 0x06010000: return "unsupported access to an object";
    case 0x06010001: return "attempt to read a write only object";
    case 0x06010002: return "attempt to write a read only object";
    case 0x06020000: return "object does not exist in the object dictionary";
    case 0x06040041: return "object cannot be mapped to the PDO";
    case 0x06040042: return "the number and length of the objects to be mapped would exceed PDO length";
    case 0x06040043: return "general parameter incompatibility";
    case 0x06060000: return "access failed due to a hardware error";
    case 0x06070010: return "data type does not match, length of service parameter does not match";
    case 0x06090011: return "sub-index does not exist";
    case 0x06090030: return "invalid value for parameter";
    case 0x06090031: return "value of parameter written too high";
    case 0x06090032: return "value of parameter written too low";
    case 0x08000000: return "general error";
    case 0x08000020: return "data cannot be transferred or stored to the application";
    case 0x08000021: return "data cannot be transferred because of local control";
    case 0x08000022: return "data cannot be transferred because of the present device state";
    default: return "unknown abort code";
  }
}

// ---- PDOs ----
std::string_view to_string(DriveMode m) { return m == DriveMode::Csp ? "csp" : "cst"; }

namespace {
constexpr std::array<std::uint32_t, 2> kRpdoCsp = {map_entry(0x6040, 0, 16), map_entry(0x607A, 0, 32)};
constexpr std::array<std::uint32_t, 2> kRpdoCst = {map_entry(0x6040, 0, 16), map_entry(0x6071, 0, 16)};
constexpr std::array<std::uint32_t, 3> kTpdo1 = {map_entry(0x6041, 0, 16), map_entry(0x6064, 0, 32),
                                                 map_entry(0x6077, 0, 16)};
constexpr std::array<std::uint32_t, 1> kTpdo2 = {map_entry(0x606C, 0, 32)};

FrameError pdo_header(const Frame& f, Function fn, int& node) {
  if (auto e = check_plain(f); e != FrameError::Ok) return e;
  const CobId c = classify(f.id);
  if (c.function != fn) return FrameError::WrongId;
  node = c.node;
  return FrameError::Ok;
}
}  // namespace

std::span<const std::uint32_t> rpdo1_mapping(DriveMode m) {
  return m == DriveMode::Csp ? std::span<const std::uint32_t>(kRpdoCsp) : std::span<const std::uint32_t>(kRpdoCst);
}
std::span<const std::uint32_t> tpdo1_mapping() { return kTpdo1; }
std::span<const std::uint32_t> tpdo2_mapping() { return kTpdo2; }

Frame encode_rpdo1(int node, DriveMode m, const Rpdo1& p) {
  Frame f;
  f.id = kRpdo1Base + node_byte(node);
  put_u16(f, 0, p.controlword);
  if (m == DriveMode::Csp) {
    put_u32(f, 2, static_cast<std::uint32_t>(p.target_position));
    f.len = 6;
  } else {
    put_u16(f, 2, static_cast<std::uint16_t>(p.target_torque));
    f.len = 4;
  }
  return f;
}

FrameError decode_rpdo1(const Frame& f, DriveMode m, int& node, Rpdo1& out) {
  if (auto e = pdo_header(f, Function::Rpdo1, node); e != FrameError::Ok) return e;
  if (f.len != (m == DriveMode::Csp ? 6 : 4)) return FrameError::BadLength;
  out.controlword = get_u16(f, 0);
  if (m == DriveMode::Csp) {
    out.target_position = static_cast<std::int32_t>(get_u32(f, 2));
  } else {
    out.target_torque = static_cast<std::int16_t>(get_u16(f, 2));
  }
  return FrameError::Ok;
}

Frame encode_tpdo1(int node, const Tpdo1& p) {
  Frame f;
  f.id = kTpdo1Base + node_byte(node);
  f.len = 8;
  put_u16(f, 0, p.statusword);
  put_u32(f, 2, static_cast<std::uint32_t>(p.position));
  put_u16(f, 6, static_cast<std::uint16_t>(p.torque));
  return f;
}

FrameError decode_tpdo1(const Frame& f, int& node, Tpdo1& out) {
  if (auto e = pdo_header(f, Function::Tpdo1, node); e != FrameError::Ok) return e;
  if (f.len != 8) return FrameError::BadLength;
  out.statusword = get_u16(f, 0);
  out.position = static_cast<std::int32_t>(get_u32(f, 2));
  out.torque = static_cast<std::int16_t>(get_u16(f, 6));
  return FrameError::Ok;
}

Frame encode_tpdo2(int node, const Tpdo2& p) {
  Frame f;
  f.id = kTpdo2Base + node_byte(node);
  f.len = 4;
  put_u32(f, 0, static_cast<std::uint32_t>(p.velocity));
  return f;
}

FrameError decode_tpdo2(const Frame& f, int& node, Tpdo2& out) {
  if (auto e = pdo_header(f, Function::Tpdo2, node); e != FrameError::Ok) return e;
  if (f.len != 4) return FrameError::BadLength;
  out.velocity = static_cast<std::int32_t>(get_u32(f, 0));
  return FrameError::Ok;
}

}  // namespace teleop::hw::can
