#pragma once
// Seeded, portable pseudo-random generator shared by every seeded model (netem emulator, sensor
// noise): xoshiro256** (Blackman & Vigna 2018) seeded through splitmix64. Integer-only, so one
// seed yields the same stream on every compiler, standard library and CPU (std::*_distribution
// make no such promise).
#include <cstdint>

namespace teleop::core {

/// splitmix64 step (Steele, Lea, Flood 2014): used to expand one 64-bit seed into a full state.
constexpr std::uint64_t splitmix64(std::uint64_t& x) noexcept {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// xoshiro256**: next_u64() = rotl(s1 * 5, 7) * 9, period 2^256 - 1. The state is four
/// successive splitmix64 outputs of the seed.
class Rng {
 public:
  explicit constexpr Rng(std::uint64_t seed = 0) noexcept { reseed(seed); }

  constexpr void reseed(std::uint64_t seed) noexcept {
    std::uint64_t x = seed;
    for (auto& w : s_) w = splitmix64(x);
  }

  constexpr std::uint64_t next_u64() noexcept {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Upper half: the better-mixed bits of xoshiro256**.
  constexpr std::uint32_t next_u32() noexcept { return static_cast<std::uint32_t>(next_u64() >> 32); }
  /// Uniform in [0, 1) with 53 random bits.
  constexpr double next_unit() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4]{};
};

}  // namespace teleop::core
