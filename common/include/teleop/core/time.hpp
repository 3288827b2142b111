#pragma once
#include <cstdint>
#include <ctime>

namespace teleop::core {

/// A CLOCK_MONOTONIC time that never comes (no deadline, nothing due).
inline constexpr std::int64_t kNeverNs = INT64_MAX;

constexpr std::int64_t kNsPerS = 1'000'000'000;

inline std::int64_t now_ns(clockid_t clk = CLOCK_MONOTONIC) {
  timespec ts{};
  clock_gettime(clk, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}
inline std::int64_t mono_ns() { return now_ns(CLOCK_MONOTONIC); }
inline std::int64_t wall_ns() { return now_ns(CLOCK_REALTIME); }
inline timespec to_timespec(std::int64_t ns) {
  return timespec{static_cast<time_t>(ns / kNsPerS), static_cast<long>(ns % kNsPerS)};
}
inline double ns_to_s(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }
inline std::int64_t s_to_ns(double s) { return static_cast<std::int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }
/// One iteration of a busy-wait: the CPU's spin hint (`pause` on x86), which saves power and
/// hands an SMT sibling its share while a thread spins to a deadline.
inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

}  // namespace teleop::core
