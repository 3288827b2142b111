#include "teleop/hw/can/cia402.hpp"

#include <gtest/gtest.h>

using namespace teleop::hw::can::cia402;

TEST(Cia402, StatuswordTable) {
  // CiA 402-2 table 30, with unrelated bits (remote, target reached, warning) set or not.
  for (std::uint16_t extra : {std::uint16_t{0}, std::uint16_t{0x0600}, std::uint16_t{0x0680}}) {
    EXPECT_EQ(decode_statusword(0x0000 | extra), State::NotReadyToSwitchOn);
    EXPECT_EQ(decode_statusword(0x0040 | extra), State::SwitchOnDisabled);
    EXPECT_EQ(decode_statusword(0x0021 | extra), State::ReadyToSwitchOn);
    EXPECT_EQ(decode_statusword(0x0031 | extra), State::ReadyToSwitchOn);  // voltage enabled bit free
    EXPECT_EQ(decode_statusword(0x0023 | extra), State::SwitchedOn);
    EXPECT_EQ(decode_statusword(0x0027 | extra), State::OperationEnabled);
    EXPECT_EQ(decode_statusword(0x0007 | extra), State::QuickStopActive);
    EXPECT_EQ(decode_statusword(0x000F | extra), State::FaultReactionActive);
    EXPECT_EQ(decode_statusword(0x0008 | extra), State::Fault);
  }
  for (State s : {State::NotReadyToSwitchOn, State::SwitchOnDisabled, State::ReadyToSwitchOn, State::SwitchedOn,
                  State::OperationEnabled, State::QuickStopActive, State::FaultReactionActive, State::Fault}) {
    EXPECT_EQ(decode_statusword(encode_statusword(s)), s) << to_string(s);
  }
  for (int v = 0; v <= 0xFFFF; ++v) (void)decode_statusword(static_cast<std::uint16_t>(v));  // total function
}

TEST(Cia402, ControlwordCommands) {
  EXPECT_EQ(decode_controlword(cw::kShutdown, 0), Command::Shutdown);
  EXPECT_EQ(decode_controlword(cw::kSwitchOn, 0), Command::SwitchOn);
  EXPECT_EQ(decode_controlword(cw::kEnableOperation, 0), Command::EnableOperation);
  EXPECT_EQ(decode_controlword(cw::kDisableVoltage, 0), Command::DisableVoltage);
  EXPECT_EQ(decode_controlword(cw::kQuickStop, 0), Command::QuickStop);
  EXPECT_EQ(decode_controlword(cw::kFaultReset, 0), Command::FaultReset);
  EXPECT_EQ(decode_controlword(cw::kFaultReset, cw::kFaultReset), Command::None);  // no edge
}

TEST(Cia402, MasterWalksEveryStateToOperationEnabled) {
  // The master's controlword applied by the drive's transition function reaches operation
  // enabled from each state within a few steps (fault reset needs its rising edge).
  for (State start : {State::NotReadyToSwitchOn, State::SwitchOnDisabled, State::ReadyToSwitchOn, State::SwitchedOn,
                      State::QuickStopActive, State::Fault}) {
    State s = start == State::NotReadyToSwitchOn ? State::SwitchOnDisabled : start;  // transition 1 is the drive's
    std::uint16_t prev_sent = 0, prev_seen = cw::kFaultReset;
    int steps = 0;
    for (; steps < 10 && s != State::OperationEnabled; ++steps) {
      const std::uint16_t c = controlword_towards_enabled(s, prev_sent);
      s = transition(s, decode_controlword(c, prev_seen));
      prev_sent = prev_seen = c;
    }
    EXPECT_EQ(s, State::OperationEnabled) << to_string(start);
    EXPECT_LE(steps, 6) << to_string(start);
  }
}

TEST(Cia402, QuickStopAndFaultTransitions) {
  EXPECT_EQ(transition(State::OperationEnabled, Command::QuickStop), State::QuickStopActive);      // 11
  EXPECT_EQ(transition(State::QuickStopActive, Command::DisableVoltage), State::SwitchOnDisabled); // 12
  EXPECT_EQ(transition(State::QuickStopActive, Command::EnableOperation), State::OperationEnabled); // 16
  EXPECT_EQ(transition(State::OperationEnabled, Command::DisableOperation), State::SwitchedOn);    // 5
  EXPECT_EQ(transition(State::OperationEnabled, Command::Shutdown), State::ReadyToSwitchOn);       // 8
  EXPECT_EQ(transition(State::Fault, Command::EnableOperation), State::Fault);  // only fault reset leaves
  EXPECT_EQ(transition(State::Fault, Command::FaultReset), State::SwitchOnDisabled);               // 15
  EXPECT_EQ(transition(State::SwitchOnDisabled, Command::EnableOperation), State::SwitchOnDisabled);  // no skipping
}
