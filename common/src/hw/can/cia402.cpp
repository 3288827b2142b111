#include "teleop/hw/can/cia402.hpp"

namespace teleop::hw::can::cia402 {

std::string_view to_string(State s) {
  switch (s) {
    case State::NotReadyToSwitchOn: return "not ready to switch on";
    case State::SwitchOnDisabled: return "switch on disabled";
    case State::ReadyToSwitchOn: return "ready to switch on";
    case State::SwitchedOn: return "switched on";
    case State::OperationEnabled: return "operation enabled";
    case State::QuickStopActive: return "quick stop active";
    case State::FaultReactionActive: return "fault reaction active";
    case State::Fault: return "fault";
  }
  return "?";
}

State decode_statusword(std::uint16_t s) {
  const unsigned m4f = s & 0x4Fu, m6f = s & 0x6Fu;
  if (m4f == 0x00) return State::NotReadyToSwitchOn;
  if (m4f == 0x40) return State::SwitchOnDisabled;
  if (m4f == 0x0F) return State::FaultReactionActive;
  if (m4f == 0x08) return State::Fault;
  if (m6f == 0x21) return State::ReadyToSwitchOn;
  if (m6f == 0x23) return State::SwitchedOn;
  if (m6f == 0x27) return State::OperationEnabled;
  if (m6f == 0x07) return State::QuickStopActive;
  // Bit patterns the table leaves undefined (e.g. 0x01 with bit 5 clear, or 0x4F with bit 6):
  // treat as a fault, the conservative reading.
  if (s & sw::kFault) return State::Fault;
  return State::NotReadyToSwitchOn;
}

std::uint16_t encode_statusword(State s, std::uint16_t extra) {
  std::uint16_t base = 0;
  switch (s) {
    case State::NotReadyToSwitchOn: base = 0x0000; break;
    case State::SwitchOnDisabled: base = 0x0040; break;
    case State::ReadyToSwitchOn: base = 0x0021; break;
    case State::SwitchedOn: base = 0x0033; break;
    case State::OperationEnabled: base = 0x0037; break;
    case State::QuickStopActive: base = 0x0017; break;
    case State::FaultReactionActive: base = 0x001F; break;
    case State::Fault: base = 0x0008; break;
  }
  return static_cast<std::uint16_t>(base | (extra & ~0x006Fu));
}

std::string_view to_string(Command c) {
  switch (c) {
    case Command::Shutdown: return "shutdown";
    case Command::SwitchOn: return "switch on";
    case Command::SwitchOnEnable: return "switch on + enable operation";
    case Command::DisableVoltage: return "disable voltage";
    case Command::QuickStop: return "quick stop";
    case Command::DisableOperation: return "disable operation";
    case Command::EnableOperation: return "enable operation";
    case Command::FaultReset: return "fault reset";
    case Command::None: return "none";
  }
  return "?";
}

Command decode_controlword(std::uint16_t c, std::uint16_t previous) {
  if ((c & 0x80u) && !(previous & 0x80u)) return Command::FaultReset;
  if (c & 0x80u) return Command::None;  // bit 7 held high: no new command (the edge already acted)
  if (!(c & 0x02u)) return Command::DisableVoltage;           // xxxx xx0x
  if ((c & 0x06u) == 0x02u) return Command::QuickStop;        // xxxx x01x
  const unsigned low = c & 0x0Fu;
  if (low == 0x06u || low == 0x0Eu) return Command::Shutdown;  // xxxx x110
  if (low == 0x07u) return Command::SwitchOn;                  // 0111: switch on / disable operation
  if (low == 0x0Fu) return Command::EnableOperation;           // 1111: switch on + enable / enable
  return Command::None;
}

State transition(State s, Command cmd) {
  switch (s) {
    case State::NotReadyToSwitchOn: return s;  // leaves by itself (transition 1) after self test
    case State::SwitchOnDisabled:
      return cmd == Command::Shutdown ? State::ReadyToSwitchOn : s;  // 2
    case State::ReadyToSwitchOn:
      if (cmd == Command::SwitchOn || cmd == Command::EnableOperation || cmd == Command::SwitchOnEnable)
        return State::SwitchedOn;  // 3 (enable then follows with 4)
      if (cmd == Command::DisableVoltage || cmd == Command::QuickStop) return State::SwitchOnDisabled;  // 7
      return s;
    case State::SwitchedOn:
      if (cmd == Command::EnableOperation || cmd == Command::SwitchOnEnable) return State::OperationEnabled;  // 4
      if (cmd == Command::Shutdown) return State::ReadyToSwitchOn;                                      // 6
      if (cmd == Command::DisableVoltage || cmd == Command::QuickStop) return State::SwitchOnDisabled;  // 10
      return s;
    case State::OperationEnabled:
      if (cmd == Command::SwitchOn || cmd == Command::DisableOperation) return State::SwitchedOn;  // 5
      if (cmd == Command::Shutdown) return State::ReadyToSwitchOn;                               // 8
      if (cmd == Command::DisableVoltage) return State::SwitchOnDisabled;                        // 9
      if (cmd == Command::QuickStop) return State::QuickStopActive;                              // 11
      return s;
    case State::QuickStopActive:
      if (cmd == Command::DisableVoltage) return State::SwitchOnDisabled;  // 12
      if (cmd == Command::EnableOperation) return State::OperationEnabled; // 16
      return s;
    case State::FaultReactionActive: return s;  // -> Fault by itself (14)
    case State::Fault:
      return cmd == Command::FaultReset ? State::SwitchOnDisabled : s;  // 15
  }
  return s;
}

std::uint16_t controlword_towards_enabled(State s, std::uint16_t previous) {
  switch (s) {
    case State::NotReadyToSwitchOn: return cw::kDisableVoltage;
    case State::SwitchOnDisabled: return cw::kShutdown;
    case State::ReadyToSwitchOn: return cw::kSwitchOn;
    case State::SwitchedOn: return cw::kEnableOperation;
    case State::OperationEnabled: return cw::kEnableOperation;
    case State::QuickStopActive: return cw::kDisableVoltage;  // 12, then up again from switch on disabled
    case State::FaultReactionActive: return cw::kDisableVoltage;
    case State::Fault: return (previous & cw::kFaultReset) ? cw::kDisableVoltage : cw::kFaultReset;
  }
  return cw::kDisableVoltage;
}

}  // namespace teleop::hw::can::cia402
