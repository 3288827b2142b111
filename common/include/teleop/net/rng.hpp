#pragma once
// The emulator's generator is the project's one seeded generator, core::Rng (xoshiro256**
// seeded through splitmix64; teleop/core/rng.hpp). Its next_u32() plays the kernel's
// prandom_u32_state() in the netem algorithms. Kept as net names so net code reads as before.
#include "teleop/core/rng.hpp"

namespace teleop::net {

using Rng = core::Rng;
using core::splitmix64;

}  // namespace teleop::net
