#pragma once
// Field-by-field mapping between the DDS-free mirrors in core/messages.hpp and the idlc-generated
// C structs of idl/teleop.idl. Pure functions, no allocation, never throw (used in the loop).
#include "teleop.h"
#include "teleop/core/messages.hpp"

namespace teleop::dds {

teleop_msg_State to_dds(const core::StateMsg& m) noexcept;
core::StateMsg from_dds(const teleop_msg_State& s) noexcept;

teleop_msg_Control to_dds(const core::ControlMsg& m) noexcept;
/// A command value outside the IDL enum (a newer or broken peer) maps to Estop: fail safe.
core::ControlMsg from_dds(const teleop_msg_Control& s) noexcept;

teleop_msg_NetemStats to_dds(const core::NetemStatsMsg& m) noexcept;
core::NetemStatsMsg from_dds(const teleop_msg_NetemStats& s) noexcept;

}  // namespace teleop::dds
