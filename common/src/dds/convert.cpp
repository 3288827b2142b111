#include "teleop/dds/convert.hpp"

#include <cstdint>
#include <cstring>

namespace teleop::dds {

namespace {
void copy3(const core::Arr3& a, double (&out)[3]) noexcept {
  for (int i = 0; i < 3; ++i) out[i] = a[static_cast<std::size_t>(i)];
}
core::Arr3 copy3(const double (&a)[3]) noexcept { return core::Arr3{a[0], a[1], a[2]}; }
}  // namespace

teleop_msg_State to_dds(const core::StateMsg& m) noexcept {
  teleop_msg_State s{};
  s.hdr.seq = m.hdr.seq;
  s.hdr.session_id = m.hdr.session_id;
  s.hdr.t_mono_ns = m.hdr.t_mono_ns;
  s.hdr.t_wall_ns = m.hdr.t_wall_ns;
  s.hdr.echo_seq = m.hdr.echo_seq;
  s.hdr.echo_t_mono_ns = m.hdr.echo_t_mono_ns;
  s.hdr.echo_hold_ns = m.hdr.echo_hold_ns;
  copy3(m.position, s.position);
  copy3(m.velocity, s.velocity);
  copy3(m.force, s.force);
  copy3(m.wave, s.wave);
  s.energy_J = m.energy_J;
  s.flags = m.flags;
  s.node_state = m.node_state;
  return s;
}

core::StateMsg from_dds(const teleop_msg_State& s) noexcept {
  core::StateMsg m;
  m.hdr.seq = s.hdr.seq;
  m.hdr.session_id = s.hdr.session_id;
  m.hdr.t_mono_ns = s.hdr.t_mono_ns;
  m.hdr.t_wall_ns = s.hdr.t_wall_ns;
  m.hdr.echo_seq = s.hdr.echo_seq;
  m.hdr.echo_t_mono_ns = s.hdr.echo_t_mono_ns;
  m.hdr.echo_hold_ns = s.hdr.echo_hold_ns;
  m.position = copy3(s.position);
  m.velocity = copy3(s.velocity);
  m.force = copy3(s.force);
  m.wave = copy3(s.wave);
  m.energy_J = s.energy_J;
  m.flags = s.flags;
  m.node_state = s.node_state;
  return m;
}

teleop_msg_Control to_dds(const core::ControlMsg& m) noexcept {
  teleop_msg_Control s{};
  s.seq = m.seq;
  s.session_id = m.session_id;
  s.t_mono_ns = m.t_mono_ns;
  switch (m.command) {
    case core::ControlCommand::Start: s.command = teleop_msg_CMD_START; break;
    case core::ControlCommand::Stop: s.command = teleop_msg_CMD_STOP; break;
    case core::ControlCommand::Estop: s.command = teleop_msg_CMD_ESTOP; break;
    default: s.command = teleop_msg_CMD_ESTOP; break;  // an invalid enum value: fail safe
  }
  s.reason = m.reason;
  return s;
}

core::ControlMsg from_dds(const teleop_msg_Control& s) noexcept {
  core::ControlMsg m;
  m.seq = s.seq;
  m.session_id = s.session_id;
  m.t_mono_ns = s.t_mono_ns;
  // Read the wire value as an integer: a C enum holding a value outside its enumerators (a
  // broken or newer peer) must not be loaded as the enum type (undefined behaviour in C++).
  std::int32_t raw = 0;
  static_assert(sizeof raw == sizeof s.command);
  std::memcpy(&raw, &s.command, sizeof raw);
  switch (raw) {
    case teleop_msg_CMD_START: m.command = core::ControlCommand::Start; break;
    case teleop_msg_CMD_STOP: m.command = core::ControlCommand::Stop; break;
    default: m.command = core::ControlCommand::Estop; break;
  }
  m.reason = s.reason;
  return m;
}

teleop_msg_NetemStats to_dds(const core::NetemStatsMsg& m) noexcept {
  teleop_msg_NetemStats s{};
  s.seq = m.seq;
  s.session_id = m.session_id;
  s.t_mono_ns = m.t_mono_ns;
  s.direction = m.direction;
  s.received = m.received;
  s.dropped = m.dropped;
  s.duplicated = m.duplicated;
  s.reordered = m.reordered;
  s.released = m.released;
  s.delay_mean_ms = m.delay_mean_ms;
  s.delay_max_ms = m.delay_max_ms;
  return s;
}

core::NetemStatsMsg from_dds(const teleop_msg_NetemStats& s) noexcept {
  core::NetemStatsMsg m;
  m.seq = s.seq;
  m.session_id = s.session_id;
  m.t_mono_ns = s.t_mono_ns;
  m.direction = s.direction;
  m.received = s.received;
  m.dropped = s.dropped;
  m.duplicated = s.duplicated;
  m.reordered = s.reordered;
  m.released = s.released;
  m.delay_mean_ms = s.delay_mean_ms;
  m.delay_max_ms = s.delay_max_ms;
  return m;
}

}  // namespace teleop::dds
