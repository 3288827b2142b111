#include "teleop/net/inline_link.hpp"

#include <algorithm>
#include <chrono>

#include "teleop/core/time.hpp"

namespace teleop::net {

std::int64_t delay_anchor_ns(std::int64_t stamp_ns, std::int64_t arrival_ns) noexcept {
  return stamp_ns > 0 && stamp_ns <= arrival_ns && arrival_ns - stamp_ns < 10 * core::kNsPerS ? stamp_ns : arrival_ns;
}

InlineLink::InlineLink(Schedule schedule, std::uint64_t seed, std::int64_t epoch_ns, std::size_t bytes,
                       std::size_t reserve)
    : channel_(std::move(schedule), seed, epoch_ns), bytes_(bytes) {
  line_.reserve(reserve);
  delays_ms_.reserve(reserve);
}

void InlineLink::arrive(const core::StateMsg& m, std::int64_t arrival_ns) {
  bool notify = false;
  {
    std::lock_guard<std::mutex> lk(mu_);
    const std::int64_t a = delay_anchor_ns(m.hdr.t_mono_ns, arrival_ns);
    if (a != arrival_ns) ++stamp_anchored_;
    // The channel wants non-decreasing send times; a stamp older than the last one (a sample
    // overtaken on the way) counts from the last.
    const std::int64_t anchor = std::max(a, last_anchor_ns_);
    last_anchor_ns_ = anchor;
    const Decision d = channel_.on_send(anchor, bytes_);
    for (const std::int64_t r : d.releases()) {
      line_.push(r, m);
      if (delays_ms_.size() < delays_ms_.capacity()) delays_ms_.push_back(static_cast<double>(r - anchor) * 1e-6);
      notify = true;
    }
  }
  if (notify) cv_.notify_all();
}

std::size_t InlineLink::take_due(std::int64_t now_ns, std::vector<core::StateMsg>& out) {
  std::lock_guard<std::mutex> lk(mu_);
  std::size_t n = 0;
  core::StateMsg m;
  while (line_.pop_due(now_ns, m)) {
    out.push_back(m);
    ++n;
  }
  released_ += n;
  return n;
}

bool InlineLink::wait_due(std::int64_t deadline_ns, std::int64_t spin_ns) {
  using clock = std::chrono::steady_clock;  // CLOCK_MONOTONIC on Linux, as core::mono_ns()
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    const std::int64_t now = core::mono_ns();
    const std::int64_t next = line_.next_release_ns();
    if (next <= now) return true;
    if (now >= deadline_ns) return false;
    const std::int64_t target = std::min(next, deadline_ns);
    if (target - now > spin_ns) {
      // Woken early by arrive() when a new copy may be due sooner.
      const auto wake = clock::time_point(std::chrono::nanoseconds(target - spin_ns));
      cv_.wait_until(lk, wake);
      continue;
    }
    lk.unlock();
    while (core::mono_ns() < target) core::cpu_relax();
    lk.lock();
  }
}

std::int64_t InlineLink::next_release_ns() const {
  std::lock_guard<std::mutex> lk(mu_);
  return line_.next_release_ns();
}

InlineStats InlineLink::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return {channel_.stats(), released_, line_.size(), stamp_anchored_};
}

std::vector<double> InlineLink::delays_ms() const {
  std::lock_guard<std::mutex> lk(mu_);
  return delays_ms_;
}

}  // namespace teleop::net
