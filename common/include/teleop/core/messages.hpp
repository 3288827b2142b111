#pragma once
// DDS-free mirror of idl/teleop.idl, so node logic and the virtual-time runner never touch DDS.
// teleop/dds/convert.hpp maps these to the generated C structs field by field.
#include <array>
#include <cstdint>

namespace teleop::core {

using Arr3 = std::array<double, 3>;

struct Header {
  std::uint64_t seq = 0;
  std::uint64_t session_id = 0;
  std::int64_t t_mono_ns = 0;
  std::int64_t t_wall_ns = 0;
  std::uint64_t echo_seq = 0;
  std::int64_t echo_t_mono_ns = 0;
  std::int64_t echo_hold_ns = 0;
};

/// Flag bits of StateMsg::flags.
enum StateFlag : std::uint32_t {
  kFlagEngaged = 1u << 0,
  kFlagFault = 1u << 1,
  kFlagContact = 1u << 2,
  kFlagSensorFault = 1u << 3,
  kFlagEstop = 1u << 4,
};

struct StateMsg {
  Header hdr;
  Arr3 position{};
  Arr3 velocity{};
  Arr3 force{};
  Arr3 wave{};
  double energy_J = 0.0;
  std::uint32_t flags = 0;
  std::uint32_t node_state = 0;
};

enum class ControlCommand : std::uint32_t { Start = 0, Stop = 1, Estop = 2 };

struct ControlMsg {
  std::uint64_t seq = 0;
  std::uint64_t session_id = 0;
  std::int64_t t_mono_ns = 0;
  ControlCommand command = ControlCommand::Start;
  std::uint32_t reason = 0;
};

struct NetemStatsMsg {
  std::uint64_t seq = 0;
  std::uint64_t session_id = 0;
  std::int64_t t_mono_ns = 0;
  std::uint32_t direction = 0;  // 0 = m2s, 1 = s2m
  std::uint64_t received = 0, dropped = 0, duplicated = 0, reordered = 0, released = 0;
  double delay_mean_ms = 0.0, delay_max_ms = 0.0;
};

}  // namespace teleop::core
