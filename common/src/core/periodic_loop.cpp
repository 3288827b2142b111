#include "teleop/core/periodic_loop.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>

#include "teleop/core/error.hpp"

namespace teleop::core {

int sleep_until_ns(std::int64_t deadline_ns, clockid_t clk) noexcept {
  const timespec ts = to_timespec(deadline_ns);
  int rc = 0;
  do {
    rc = clock_nanosleep(clk, TIMER_ABSTIME, &ts, nullptr);
  } while (rc == EINTR);
  return rc;
}

LatencyHistogram::LatencyHistogram() : counts_(new std::atomic<std::uint64_t>[kBuckets]) { reset(); }

void LatencyHistogram::reset() noexcept {
  for (std::size_t i = 0; i < kBuckets; ++i) counts_[i].store(0, std::memory_order_relaxed);
  total_.store(0, std::memory_order_relaxed);
  max_.store(0, std::memory_order_relaxed);
}

std::int64_t LatencyHistogram::percentile_ns(double q) const noexcept {
  const std::uint64_t n = count();
  if (n == 0) return 0;
  q = std::clamp(std::isnan(q) ? 0.0 : q, 0.0, 1.0);
  // Nearest rank: the ceil(q*N)-th smallest sample (at least the 1st).
  const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n))));
  std::uint64_t cum = 0;
  for (std::size_t i = 0; i < kBuckets; ++i) {
    cum += counts_[i].load(std::memory_order_relaxed);
    if (cum < rank) continue;
    std::int64_t mid = 0;
    if (i < kExact) {
      mid = static_cast<std::int64_t>(i);
    } else {
      const std::size_t j = i - kExact;
      const unsigned shift = static_cast<unsigned>(j / (kExact / 2)) + 1;
      const std::uint64_t lower = static_cast<std::uint64_t>(j % (kExact / 2) + kExact / 2) << shift;
      mid = static_cast<std::int64_t>(lower + ((std::uint64_t{1} << shift) - 1) / 2);
    }
    return std::min(mid, max_ns());
  }
  return max_ns();  // only reachable when read concurrently with record()
}

PeriodicLoop::PeriodicLoop(double rate_hz, std::atomic<bool>* stop) : rate_hz_(rate_hz), period_ns_(0), stop_(stop) {
  require_positive("rate_hz", rate_hz);
  require_range("rate_hz", rate_hz, 0.0, 100000.0);
  period_ns_ = std::llround(1e9 / rate_hz);
}

void PeriodicLoop::reset() noexcept {
  hist_.reset();
  cycles_.store(0, std::memory_order_relaxed);
  overruns_.store(0, std::memory_order_relaxed);
  skipped_.store(0, std::memory_order_relaxed);
}

LoopStats PeriodicLoop::stats() const noexcept {
  LoopStats s;
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.overruns = overruns_.load(std::memory_order_relaxed);
  s.skipped_deadlines = skipped_.load(std::memory_order_relaxed);
  s.lateness_p50_ns = hist_.percentile_ns(0.50);
  s.lateness_p99_ns = hist_.percentile_ns(0.99);
  s.lateness_max_ns = hist_.max_ns();
  s.period_s = period_s();
  return s;
}

}  // namespace teleop::core
