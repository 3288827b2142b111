#pragma once
// The fixed-rate control loop every node runs (docs/architecture.md "live": clock_nanosleep(TIMER_ABSTIME) on
// CLOCK_MONOTONIC).
//
// Timing model. Deadlines lie on an absolute grid  d_k = d_0 + k*T  (T = round(1e9 / rate_hz) ns,
// d_0 = one period after run() starts), so sleeping never accumulates drift. A cycle wakes at
// w_k >= d_k; its lateness is  w_k - d_k  (the scheduler's wake-up latency plus anything that
// delayed us), recorded in a preallocated histogram (no allocation in the loop).
//
// Overrun policy: SKIP-AHEAD. When the body of the cycle scheduled at d finishes at time f > d + T
// (after the next deadline), the cycle counts as one overrun, the  m = floor((f - d) / T)  grid
// points already in the past are dropped (counted in `skipped_deadlines`), and the next cycle is
// scheduled at the first grid point after f: d + (m + 1) T. The loop never bursts several bodies
// back to back to "catch up" — a controller would then see dt ≈ 0 steps, which is worse than one
// long step. Tick::t_s jumps by (m + 1) T over a skip, so a body that needs the true step computes
// it from consecutive t_s values; Tick::cycle counts body calls and does not jump.
#include <atomic>
#include <concepts>
#include <cstdint>
#include <ctime>
#include <memory>
#include <type_traits>

#include "teleop/core/time.hpp"

namespace teleop::core {

/// clock_nanosleep(clk, TIMER_ABSTIME, deadline) retried on EINTR (absolute deadlines make the
/// retry exact: a signal never shortens or lengthens the sleep). Returns 0 or the error number.
int sleep_until_ns(std::int64_t deadline_ns, clockid_t clk = CLOCK_MONOTONIC) noexcept;

/// Fixed-capacity log-linear histogram of non-negative nanosecond values (HdrHistogram's layout):
/// values below 128 ns are exact, larger ones fall in buckets of relative width <= 1/64, so a
/// reported percentile is within 0.8 % of the true sample (values are clamped to ~2^41 ns ≈ 36
/// min). All storage is allocated in the constructor; record() is wait-free and allocation-free.
/// One thread records; any thread may read (relaxed atomics: a read during recording is a
/// consistent-enough snapshot, exact once recording has stopped).
class LatencyHistogram {
 public:
  LatencyHistogram();
  /// Negative values (impossible for a monotonic wake-up, but cheap to guard) count as 0.
  void record(std::int64_t ns) noexcept {
    const std::uint64_t v = ns < 0 ? 0 : static_cast<std::uint64_t>(ns);
    bump(counts_[index_of(v)]);
    bump(total_);
    if (ns > max_.load(std::memory_order_relaxed)) max_.store(ns, std::memory_order_relaxed);
  }
  void reset() noexcept;
  std::uint64_t count() const noexcept { return total_.load(std::memory_order_relaxed); }
  std::int64_t max_ns() const noexcept { return max_.load(std::memory_order_relaxed); }
  /// Nearest-rank percentile, q in [0, 1] (clamped): the bucket holding the ceil(q*N)-th smallest
  /// sample, reported at its midpoint and never above max_ns(). 0 when empty.
  std::int64_t percentile_ns(double q) const noexcept;

  static constexpr unsigned kSubBits = 7;                   // 128 sub-buckets per octave...
  static constexpr std::size_t kExact = 1u << kSubBits;     // ...of which the upper 64 are used
  static constexpr unsigned kMaxShift = 34;                 // values < 2^(kMaxShift + kSubBits)
  static constexpr std::size_t kBuckets = kExact + kMaxShift * (kExact / 2);

 private:
  static void bump(std::atomic<std::uint64_t>& c) noexcept {
    // Single writer: load+store instead of a locked read-modify-write.
    c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  static std::size_t index_of(std::uint64_t v) noexcept {
    if (v < kExact) return static_cast<std::size_t>(v);
    unsigned shift = static_cast<unsigned>(64 - __builtin_clzll(v)) - kSubBits;  // v >> shift in [64, 128)
    if (shift > kMaxShift) return kBuckets - 1;
    return kExact + (shift - 1) * (kExact / 2) + static_cast<std::size_t>((v >> shift) - kExact / 2);
  }
  std::unique_ptr<std::atomic<std::uint64_t>[]> counts_;
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::int64_t> max_{0};
};

/// What the body sees each cycle.
struct Tick {
  std::uint64_t cycle = 0;         ///< body calls so far (0, 1, 2, ...), no gaps
  std::int64_t scheduled_ns = 0;   ///< this cycle's deadline, CLOCK_MONOTONIC
  std::int64_t woke_ns = 0;        ///< when the sleep returned, CLOCK_MONOTONIC
  std::int64_t lateness_ns = 0;    ///< woke_ns - scheduled_ns
  double t_s = 0.0;                ///< scheduled time since the first deadline (0 for cycle 0)
};

struct LoopStats {
  std::uint64_t cycles = 0;             ///< body calls
  std::uint64_t overruns = 0;           ///< cycles whose body finished after the next deadline
  std::uint64_t skipped_deadlines = 0;  ///< grid points dropped by the skip-ahead policy
  std::int64_t lateness_p50_ns = 0;
  std::int64_t lateness_p99_ns = 0;
  std::int64_t lateness_max_ns = 0;
  double period_s = 0.0;
};

/// Runs a body at a fixed rate on the calling thread (call apply_realtime on that thread first).
class PeriodicLoop {
 public:
  /// Throws ParamError("rate_hz") unless 0 < rate_hz <= 100000. `stop`, if given, is checked each
  /// cycle right after waking: when true the loop returns without calling the body again.
  explicit PeriodicLoop(double rate_hz, std::atomic<bool>* stop = nullptr);

  void set_stop_flag(std::atomic<bool>* stop) noexcept { stop_ = stop; }
  double rate_hz() const noexcept { return rate_hz_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  double period_s() const noexcept { return ns_to_s(period_ns_); }

  /// Calls body(const Tick&) once per period until it returns false or the stop flag is set, then
  /// returns stats(). Statistics restart with each run(). The body is called inline (a template,
  /// no std::function), so nothing in the loop allocates unless the body does. An exception from
  /// the body propagates (statistics stay valid up to that cycle).
  template <class Body>
    requires std::is_invocable_r_v<bool, Body&, const Tick&>
  LoopStats run(Body&& body);

  /// Safe to call from any thread, also while run() is in progress.
  LoopStats stats() const noexcept;

 private:
  void reset() noexcept;
  static void bump(std::atomic<std::uint64_t>& c, std::uint64_t by = 1) noexcept {
    c.store(c.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
  }

  double rate_hz_;
  std::int64_t period_ns_;
  std::atomic<bool>* stop_;
  LatencyHistogram hist_;
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> skipped_{0};
};

template <class Body>
  requires std::is_invocable_r_v<bool, Body&, const Tick&>
LoopStats PeriodicLoop::run(Body&& body) {
  reset();
  std::int64_t scheduled = mono_ns() + period_ns_;
  const std::int64_t first = scheduled;
  for (std::uint64_t cycle = 0;; ++cycle) {
    sleep_until_ns(scheduled);  // only fails for an invalid deadline, which cannot happen here
    const std::int64_t woke = mono_ns();
    if (stop_ != nullptr && stop_->load(std::memory_order_acquire)) break;
    const Tick tick{cycle, scheduled, woke, woke - scheduled, ns_to_s(scheduled - first)};
    hist_.record(tick.lateness_ns);
    bump(cycles_);
    const bool keep_going = body(static_cast<const Tick&>(tick));
    const std::int64_t done = mono_ns();
    std::int64_t next = scheduled + period_ns_;
    if (done > next) {  // overrun: skip ahead to the first grid point after `done`
      const std::int64_t missed = (done - scheduled) / period_ns_;
      next = scheduled + (missed + 1) * period_ns_;
      bump(overruns_);
      bump(skipped_, static_cast<std::uint64_t>(missed));
    }
    if (!keep_going) break;
    scheduled = next;
  }
  return stats();
}

}  // namespace teleop::core
