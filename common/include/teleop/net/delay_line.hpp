#pragma once
// A time-ordered holding queue: items come out in release-time order, equal times in push order
// (FIFO), so a channel that never reorders stays in order. Used by the DDS relay, link mode and
// the virtual-time runner to hold samples for the delay a Channel decided.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace teleop::net {

template <class T>
class DelayLine {
 public:
  /// Pre-sizes the heap so that push() does not allocate below `n` items.
  void reserve(std::size_t n) { heap_.reserve(n); }

  void push(std::int64_t release_ns, T item) {
    heap_.push_back(Entry{release_ns, seq_++, std::move(item)});
    std::push_heap(heap_.begin(), heap_.end(), later);
  }

  /// Moves the earliest item out if its release time is <= now_ns.
  bool pop_due(std::int64_t now_ns, T& out) {
    if (heap_.empty() || heap_.front().release_ns > now_ns) return false;
    std::pop_heap(heap_.begin(), heap_.end(), later);
    out = std::move(heap_.back().item);
    heap_.pop_back();
    return true;
  }

  /// Release time of the earliest item; INT64_MAX when empty (a sleep-until that never fires).
  std::int64_t next_release_ns() const noexcept {
    return heap_.empty() ? std::numeric_limits<std::int64_t>::max() : heap_.front().release_ns;
  }

  std::size_t size() const noexcept { return heap_.size(); }
  bool empty() const noexcept { return heap_.empty(); }
  void clear() noexcept { heap_.clear(); }

 private:
  struct Entry {
    std::int64_t release_ns;
    std::uint64_t seq;  // push order breaks ties: a heap alone is not stable
    T item;
  };
  // std::*_heap build a max-heap; "later" as less-than puts the earliest on top.
  static bool later(const Entry& a, const Entry& b) noexcept {
    return a.release_ns != b.release_ns ? a.release_ns > b.release_ns : a.seq > b.seq;
  }
  std::vector<Entry> heap_;
  std::uint64_t seq_ = 0;
};

}  // namespace teleop::net
