#pragma once
// A classic CAN 2.0 frame as the codecs see it: independent of <linux/can.h>, so every codec is a
// pure function testable without a socket (the SocketCAN wrapper converts at the boundary).
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace teleop::hw::can {

struct Frame {
  std::uint32_t id = 0;   ///< 11-bit identifier (29-bit if `extended`); error class bits if `error`
  std::uint8_t len = 0;   ///< data length 0..8 (a decoder treats len > 8 as malformed)
  std::array<std::uint8_t, 8> data{};
  bool extended = false;  ///< 29-bit identifier (CANopen uses 11-bit only)
  bool rtr = false;       ///< remote transmission request
  bool error = false;     ///< a SocketCAN error frame (CAN_ERR_FLAG)
  std::int64_t t_ns = 0;  ///< receive time (SO_TIMESTAMP, CLOCK_REALTIME), 0 when unknown
};

/// Why a decoder refused a frame. Decoders never read beyond `len` and never beyond 8 bytes.
enum class FrameError {
  Ok,
  WrongId,        ///< not the frame type this decoder handles
  BadLength,      ///< len differs from what the protocol requires (truncated or oversized)
  BadValue,       ///< a field holds a value the protocol does not define
  NotCanopen,     ///< extended, remote or error frame
  Unsupported,    ///< valid CANopen, outside the supported subset (e.g. segmented SDO)
};

constexpr std::string_view to_string(FrameError e) {
  switch (e) {
    case FrameError::Ok: return "ok";
    case FrameError::WrongId: return "wrong COB-ID";
    case FrameError::BadLength: return "bad length";
    case FrameError::BadValue: return "bad value";
    case FrameError::NotCanopen: return "not a CANopen frame (extended, remote or error)";
    case FrameError::Unsupported: return "unsupported";
  }
  return "?";
}

/// Builds a frame with the given id and bytes (at most 8 are used).
Frame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes);

/// candump -L style "123#DEADBEEF" (error frames as "20000040#...", remote as "123#R").
std::string to_candump(const Frame& f);
/// Parses cansend syntax "123#11223344" / "123#R" / "12345678#.." (extended if > 3 hex digits).
/// Returns false on malformed text (no exception: it parses captured logs).
bool parse_candump(std::string_view text, Frame& out);

// Little-endian field access within the first `len` bytes (CANopen is little-endian).
inline std::uint16_t get_u16(const Frame& f, int at) {
  return static_cast<std::uint16_t>(f.data[static_cast<std::size_t>(at)] |
                                    (f.data[static_cast<std::size_t>(at) + 1] << 8));
}
inline std::uint32_t get_u32(const Frame& f, int at) {
  return static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at)]) |
         (static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at) + 1]) << 8) |
         (static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at) + 2]) << 16) |
         (static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at) + 3]) << 24);
}
inline void put_u16(Frame& f, int at, std::uint16_t v) {
  f.data[static_cast<std::size_t>(at)] = static_cast<std::uint8_t>(v & 0xFF);
  f.data[static_cast<std::size_t>(at) + 1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(Frame& f, int at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}

}  // namespace teleop::hw::can
