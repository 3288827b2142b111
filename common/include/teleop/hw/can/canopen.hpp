#pragma once
// CANopen (CiA 301) frame codecs for the subset the adapter uses, as pure functions:
//   COB-IDs (pre-defined connection set, CiA 301 §7.3.5): NMT 0x000, SYNC 0x080, EMCY 0x080+id,
//   TPDO1 0x180+id, RPDO1 0x200+id, TPDO2 0x280+id, SDO server->client 0x580+id,
//   SDO client->server 0x600+id, heartbeat / boot-up 0x700+id; node ids 1..127.
//   NMT (§7.2.8.3.1): [command, node] (node 0 = all); heartbeat (§7.2.8.3.2.2): [NMT state];
//   SYNC (§7.2.5): empty or [counter 1..240]; EMCY (§7.2.7): [code lo, code hi, error register,
//   5 vendor bytes]; expedited SDO (§7.2.4.3): [command, index lo, index hi, sub, 4 data bytes].
// The process data objects use one fixed mapping (the master writes it to every drive by SDO,
// CiA 402 objects): RPDO1 = controlword 0x6040 + target position 0x607A (CSP, 6 bytes) or
// target torque 0x6071 (CST, 4 bytes); TPDO1 = statusword 0x6041 + position actual 0x6064 +
// torque actual 0x6077 (8 bytes); TPDO2 = velocity actual 0x606C (4 bytes).
// Every decoder checks the COB-ID, the length and the field values and returns a FrameError;
// none reads past `len`.
#include "teleop/hw/can/frame.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace teleop::hw::can {

// ---- COB-IDs ----
enum class Function { Nmt, Sync, Emcy, Tpdo1, Rpdo1, Tpdo2, Rpdo2, SdoTx, SdoRx, Heartbeat, Unknown };
constexpr std::uint32_t kNmtId = 0x000, kSyncId = 0x080;
constexpr std::uint32_t kEmcyBase = 0x080, kTpdo1Base = 0x180, kRpdo1Base = 0x200, kTpdo2Base = 0x280,
                        kRpdo2Base = 0x300, kSdoTxBase = 0x580, kSdoRxBase = 0x600, kHeartbeatBase = 0x700;

struct CobId {
  Function function = Function::Unknown;
  int node = 0;  ///< 1..127 for node-specific objects, 0 for NMT / SYNC
};
/// Classifies an 11-bit identifier by the pre-defined connection set.
CobId classify(std::uint32_t id);
std::string_view to_string(Function f);

// ---- NMT (§7.2.8) ----
enum class NmtCommand : std::uint8_t { Start = 0x01, Stop = 0x02, EnterPreOperational = 0x80, ResetNode = 0x81,
                                       ResetCommunication = 0x82 };
enum class NmtState : std::uint8_t { BootUp = 0x00, Stopped = 0x04, Operational = 0x05, PreOperational = 0x7F };
std::string_view to_string(NmtCommand c);
std::string_view to_string(NmtState s);

struct NmtFrame {
  NmtCommand command = NmtCommand::Start;
  int node = 0;  ///< 0 = all nodes
};
Frame encode_nmt(NmtCommand c, int node);
FrameError decode_nmt(const Frame& f, NmtFrame& out);

Frame encode_heartbeat(int node, NmtState s);
struct Heartbeat {
  int node = 0;
  NmtState state = NmtState::BootUp;
};
FrameError decode_heartbeat(const Frame& f, Heartbeat& out);

// ---- SYNC (§7.2.5) ----
/// counter 0 = no counter byte (the usual case); 1..240 otherwise.
Frame encode_sync(int counter = 0);
/// counter = 0 when the frame has none.
FrameError decode_sync(const Frame& f, int& counter);

// ---- EMCY (§7.2.7) ----
/// EMCY codes the adapter and the simulated drive act on by name (CiA 301 Table 21).
constexpr std::uint16_t kEmcyHeartbeatError = 0x8130, kEmcyRpdoTimeout = 0x8250;

struct Emcy {
  int node = 0;
  std::uint16_t code = 0;      ///< 0x0000 = error reset / no error
  std::uint8_t error_register = 0;  ///< object 0x1001
  std::array<std::uint8_t, 5> vendor{};
};
Frame encode_emcy(const Emcy& e);
FrameError decode_emcy(const Frame& f, Emcy& out);
/// Readable text of an emergency code (CiA 301 table 21 and CiA 402 codes), e.g. 0x2310 ->
/// "continuous over-current"; unknown codes are named by their class ("current, device output").
/// "0x2310": v in hexadecimal with `digits` digits, for messages.
std::string hex(std::uint32_t v, int digits);
std::string emcy_code_text(std::uint16_t code);
/// The bits set in the error register, e.g. "generic, current".
std::string error_register_text(std::uint8_t reg);
/// "EMCY node 1 code 0x2310 (continuous over-current) register 0x03 (generic, current) vendor 00 00 00 00 00"
std::string describe(const Emcy& e);

// ---- SDO, expedited transfers only (§7.2.4.3.3 - .6) ----
enum class SdoKind { UploadRequest, DownloadRequest, UploadResponse, DownloadResponse, Abort };
struct Sdo {
  SdoKind kind = SdoKind::UploadRequest;
  int node = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;  ///< data (download request, upload response) or abort code
  int size = 0;             ///< data bytes 1..4 (4 when the response did not indicate a size)
};
/// Client -> server (COB-ID 0x600 + node). `size` 1..4 bytes of `value`.
Frame encode_sdo_download(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size);
Frame encode_sdo_upload(int node, std::uint16_t index, std::uint8_t sub);
/// Server -> client (COB-ID 0x580 + node).
Frame encode_sdo_upload_response(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value, int size);
Frame encode_sdo_download_response(int node, std::uint16_t index, std::uint8_t sub);
/// Abort from either side: `to_server` picks COB-ID 0x600+node, else 0x580+node.
Frame encode_sdo_abort(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t code, bool to_server = false);
/// Decodes a request (0x600+node: UploadRequest, DownloadRequest or Abort).
FrameError decode_sdo_request(const Frame& f, Sdo& out);
/// Decodes a response (0x580+node: UploadResponse, DownloadResponse or Abort).
FrameError decode_sdo_response(const Frame& f, Sdo& out);
/// CiA 301 table 22, e.g. 0x06020000 -> "object does not exist in the object dictionary".
std::string sdo_abort_text(std::uint32_t code);
namespace sdo_abort {
constexpr std::uint32_t kTimeout = 0x05040000, kBadCommand = 0x05040001, kUnsupportedAccess = 0x06010000,
                        kWriteOnly = 0x06010001, kReadOnly = 0x06010002, kNoObject = 0x06020000,
                        kNotMappable = 0x06040041, kPdoTooLong = 0x06040042, kLengthMismatch = 0x06070010,
                        kNoSubindex = 0x06090011, kValueRange = 0x06090030, kGeneral = 0x08000000,
                        kDeviceState = 0x08000022;
}

// ---- PDOs (fixed mapping, see the header comment) ----
/// Mapping entry (objects 0x1600.., 0x1A00..): index << 16 | sub << 8 | bit length.
constexpr std::uint32_t map_entry(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}
enum class DriveMode { Csp, Cst };
std::string_view to_string(DriveMode m);
/// Modes of operation (0x6060): CSP = 8, CST = 10 (CiA 402-2 §6).
constexpr std::int8_t mode_of_operation(DriveMode m) { return m == DriveMode::Csp ? 8 : 10; }
std::span<const std::uint32_t> rpdo1_mapping(DriveMode m);
std::span<const std::uint32_t> tpdo1_mapping();
std::span<const std::uint32_t> tpdo2_mapping();

struct Rpdo1 {
  std::uint16_t controlword = 0;
  std::int32_t target_position = 0;  ///< counts (CSP)
  std::int16_t target_torque = 0;    ///< per mille of rated torque (CST)
};
Frame encode_rpdo1(int node, DriveMode m, const Rpdo1& p);
FrameError decode_rpdo1(const Frame& f, DriveMode m, int& node, Rpdo1& out);

struct Tpdo1 {
  std::uint16_t statusword = 0;
  std::int32_t position = 0;  ///< counts
  std::int16_t torque = 0;    ///< per mille of rated torque
};
Frame encode_tpdo1(int node, const Tpdo1& p);
FrameError decode_tpdo1(const Frame& f, int& node, Tpdo1& out);

struct Tpdo2 {
  std::int32_t velocity = 0;  ///< counts per second
};
Frame encode_tpdo2(int node, const Tpdo2& p);
FrameError decode_tpdo2(const Frame& f, int& node, Tpdo2& out);

}  // namespace teleop::hw::can
