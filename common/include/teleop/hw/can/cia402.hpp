#pragma once
// CiA 402 (IEC 61800-7-201) drive state machine, both sides:
//  - the master decodes the statusword (0x6041) into a state (table 30 of CiA 402-2):
//      not ready to switch on   xxxx xxxx x0xx 0000   (mask 0x4F)
//      switch on disabled       xxxx xxxx x1xx 0000   (mask 0x4F)
//      ready to switch on       xxxx xxxx x01x 0001   (mask 0x6F)
//      switched on              xxxx xxxx x01x 0011   (mask 0x6F)
//      operation enabled        xxxx xxxx x01x 0111   (mask 0x6F)
//      quick stop active        xxxx xxxx x00x 0111   (mask 0x6F)
//      fault reaction active    xxxx xxxx x0xx 1111   (mask 0x4F)
//      fault                    xxxx xxxx x0xx 1000   (mask 0x4F)
//    and picks the controlword (0x6040) that moves it towards operation enabled:
//      shutdown 0x06 (transitions 2, 6, 8), switch on 0x07 (3), enable operation 0x0F (4, 16),
//      disable voltage 0x00 (7, 9, 10, 12), quick stop 0x02 (7, 10, 11), fault reset 0x80 on a
//      rising edge of bit 7 (15);
//  - the simulated drive decodes the controlword into a command and applies the transition.
#include <cstdint>
#include <string_view>

namespace teleop::hw::can::cia402 {

enum class State {
  NotReadyToSwitchOn,
  SwitchOnDisabled,
  ReadyToSwitchOn,
  SwitchedOn,
  OperationEnabled,
  QuickStopActive,
  FaultReactionActive,
  Fault,
};
std::string_view to_string(State s);

namespace sw {  // statusword bits
constexpr std::uint16_t kReadyToSwitchOn = 1u << 0, kSwitchedOn = 1u << 1, kOperationEnabled = 1u << 2,
                        kFault = 1u << 3, kVoltageEnabled = 1u << 4, kQuickStop = 1u << 5,
                        kSwitchOnDisabled = 1u << 6, kWarning = 1u << 7, kRemote = 1u << 9,
                        kTargetReached = 1u << 10;
}

namespace cw {  // controlword commands (bits 0..3 and 7)
constexpr std::uint16_t kShutdown = 0x0006, kSwitchOn = 0x0007, kDisableVoltage = 0x0000, kQuickStop = 0x0002,
                        kDisableOperation = 0x0007, kEnableOperation = 0x000F, kFaultReset = 0x0080;
}

/// Statusword -> state (the table above). Every 16-bit value maps to one state.
State decode_statusword(std::uint16_t statusword);
/// The statusword a drive in `s` reports (bits 0-6; voltage enabled set in the powered states,
/// `extra` ORed in: remote, target reached, warning).
std::uint16_t encode_statusword(State s, std::uint16_t extra = sw::kRemote);

/// Device-side command decoded from a controlword (CiA 402-2 table 28).
enum class Command { Shutdown, SwitchOn, SwitchOnEnable, DisableVoltage, QuickStop, DisableOperation,
                     EnableOperation, FaultReset, None };
std::string_view to_string(Command c);
/// `previous` is the controlword the drive saw before (fault reset acts on the 0 -> 1 edge of bit 7).
Command decode_controlword(std::uint16_t controlword, std::uint16_t previous);

/// Drive side: the state after `cmd` in state `s` (no change when the command does not apply).
/// Quick stop active -> switch on disabled (the drive's quick stop option code 2) is the drive's
/// own transition after it has stopped, not a command, so it is not here.
State transition(State s, Command cmd);

/// Master side: the controlword that moves a drive in `s` one step towards operation enabled.
/// In Fault it alternates 0x00 / 0x80 so that bit 7 has a rising edge (`previous` = last sent).
std::uint16_t controlword_towards_enabled(State s, std::uint16_t previous);

}  // namespace teleop::hw::can::cia402
