#include "teleop/dds/convert.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace teleop::dds {
namespace {

// Distinct values in every field, so a swapped or forgotten field shows.
core::StateMsg sample_state() {
  core::StateMsg m;
  m.hdr = {101, 202, 303, 404, 505, 606, 707};
  m.position = {1.5, -2.5, 3.25};
  m.velocity = {4.5, 5.5, -6.5};
  m.force = {7.75, 8.5, 9.125};
  m.wave = {-10.5, 11.5, 12.5};
  m.energy_J = 13.0625;
  m.flags = core::kFlagEngaged | core::kFlagContact;
  m.node_state = 3;
  return m;
}

TEST(Convert, StateRoundTripsEveryField) {
  const core::StateMsg m = sample_state();
  const teleop_msg_State s = to_dds(m);
  EXPECT_EQ(s.hdr.seq, 101u);
  EXPECT_EQ(s.hdr.session_id, 202u);
  EXPECT_EQ(s.hdr.t_mono_ns, 303);
  EXPECT_EQ(s.hdr.t_wall_ns, 404);
  EXPECT_EQ(s.hdr.echo_seq, 505u);
  EXPECT_EQ(s.hdr.echo_t_mono_ns, 606);
  EXPECT_EQ(s.hdr.echo_hold_ns, 707);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_EQ(s.position[i], m.position[k]);
    EXPECT_EQ(s.velocity[i], m.velocity[k]);
    EXPECT_EQ(s.force[i], m.force[k]);
    EXPECT_EQ(s.wave[i], m.wave[k]);
  }
  EXPECT_EQ(s.energy_J, 13.0625);
  EXPECT_EQ(s.flags, m.flags);
  EXPECT_EQ(s.node_state, 3u);

  const core::StateMsg r = from_dds(s);
  EXPECT_EQ(r.hdr.seq, m.hdr.seq);
  EXPECT_EQ(r.hdr.session_id, m.hdr.session_id);
  EXPECT_EQ(r.hdr.t_mono_ns, m.hdr.t_mono_ns);
  EXPECT_EQ(r.hdr.t_wall_ns, m.hdr.t_wall_ns);
  EXPECT_EQ(r.hdr.echo_seq, m.hdr.echo_seq);
  EXPECT_EQ(r.hdr.echo_t_mono_ns, m.hdr.echo_t_mono_ns);
  EXPECT_EQ(r.hdr.echo_hold_ns, m.hdr.echo_hold_ns);
  EXPECT_EQ(r.position, m.position);
  EXPECT_EQ(r.velocity, m.velocity);
  EXPECT_EQ(r.force, m.force);
  EXPECT_EQ(r.wave, m.wave);
  EXPECT_EQ(r.energy_J, m.energy_J);
  EXPECT_EQ(r.flags, m.flags);
  EXPECT_EQ(r.node_state, m.node_state);
}

TEST(Convert, ControlRoundTripsEveryCommand) {
  for (auto cmd : {core::ControlCommand::Start, core::ControlCommand::Stop, core::ControlCommand::Estop}) {
    core::ControlMsg m;
    m.seq = 11;
    m.session_id = 22;
    m.t_mono_ns = -33;
    m.command = cmd;
    m.reason = 44;
    const core::ControlMsg r = from_dds(to_dds(m));
    EXPECT_EQ(r.seq, 11u);
    EXPECT_EQ(r.session_id, 22u);
    EXPECT_EQ(r.t_mono_ns, -33);
    EXPECT_EQ(r.command, cmd);
    EXPECT_EQ(r.reason, 44u);
  }
  EXPECT_EQ(to_dds(core::ControlMsg{0, 0, 0, core::ControlCommand::Stop, 0}).command, teleop_msg_CMD_STOP);
}

TEST(Convert, UnknownCommandFromTheWireIsAnEstop) {
  teleop_msg_Control s{};
  const int bogus = 17;
  std::memcpy(&s.command, &bogus, sizeof bogus);  // what a broken peer could send
  EXPECT_EQ(from_dds(s).command, core::ControlCommand::Estop);
}

TEST(Convert, NetemStatsRoundTripsEveryField) {
  core::NetemStatsMsg m;
  m.seq = 1;
  m.session_id = 2;
  m.t_mono_ns = 3;
  m.direction = 1;
  m.received = 5;
  m.dropped = 6;
  m.duplicated = 7;
  m.reordered = 8;
  m.released = 9;
  m.delay_mean_ms = 10.5;
  m.delay_max_ms = 11.25;
  const teleop_msg_NetemStats s = to_dds(m);
  EXPECT_EQ(s.direction, 1u);
  EXPECT_EQ(s.released, 9u);
  const core::NetemStatsMsg r = from_dds(s);
  EXPECT_EQ(r.seq, m.seq);
  EXPECT_EQ(r.session_id, m.session_id);
  EXPECT_EQ(r.t_mono_ns, m.t_mono_ns);
  EXPECT_EQ(r.direction, m.direction);
  EXPECT_EQ(r.received, m.received);
  EXPECT_EQ(r.dropped, m.dropped);
  EXPECT_EQ(r.duplicated, m.duplicated);
  EXPECT_EQ(r.reordered, m.reordered);
  EXPECT_EQ(r.released, m.released);
  EXPECT_EQ(r.delay_mean_ms, m.delay_mean_ms);
  EXPECT_EQ(r.delay_max_ms, m.delay_max_ms);
}

}  // namespace
}  // namespace teleop::dds
