#pragma once
// Lock-free single-producer / single-consumer rings, the hand-off between a real-time loop and a
// helper thread (CSV writer, telemetry). One thread may push, one other thread may pop; neither
// ever blocks, allocates or makes a system call, so the loop side is safe under SCHED_FIFO.
//
// Algorithm: the classic Lamport ring with monotonically increasing 64-bit head/tail counters
// (slot = counter % capacity, so the capacity is exactly what was asked for and no slot is wasted).
// The producer publishes a slot with a release store of `head`; the consumer frees it with a
// release store of `tail`; each side caches the other's counter and re-reads it (acquire) only
// when the cached value says full/empty, which keeps cache-line ping-pong to a minimum.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
#include <utility>

#include "teleop/core/error.hpp"

namespace teleop::core {

namespace detail {
// 64 bytes on every x86-64/aarch64 part this project targets; std::hardware_destructive_interference_size
// varies with compiler flags (GCC warns about using it in headers), so it is fixed here.
inline constexpr std::size_t kCacheLine = 64;

/// The index bookkeeping shared by both rings: counters on separate cache lines.
class SpscIndex {
 public:
  explicit SpscIndex(std::size_t capacity) : capacity_(capacity) {}
  std::size_t capacity() const noexcept { return capacity_; }

  // Producer side ------------------------------------------------------------------------------
  /// Slot the producer may write next, or `capacity()` when the ring is full.
  std::size_t producer_slot() noexcept {
    const std::uint64_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_cache_ >= capacity_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (h - tail_cache_ >= capacity_) return capacity_;
    }
    return static_cast<std::size_t>(h % capacity_);
  }
  void producer_commit() noexcept {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Consumer side ------------------------------------------------------------------------------
  /// Slot the consumer may read next, or `capacity()` when the ring is empty.
  std::size_t consumer_slot() noexcept {
    const std::uint64_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (t == head_cache_) return capacity_;
    }
    return static_cast<std::size_t>(t % capacity_);
  }
  void consumer_commit() noexcept {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  /// Approximate fill level (exact when called from either side while the other is idle).
  std::size_t size() const noexcept {
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(h - t);
  }

 private:
  const std::size_t capacity_;
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};  // written by producer
  std::uint64_t tail_cache_ = 0;                            // producer's copy of tail_
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};  // written by consumer
  std::uint64_t head_cache_ = 0;                            // consumer's copy of head_
  // alignas above rounds sizeof up to whole cache lines, so neighbours never share ours.
};
}  // namespace detail

/// SPSC ring of single elements. T must be default-constructible and nothrow copy-assignable
/// (all storage is allocated up front; push/pop copy-assign into it).
template <class T>
class SpscRing {
  static_assert(std::is_default_constructible_v<T>);
  static_assert(std::is_nothrow_copy_assignable_v<T>);

 public:
  /// Throws ParamError("capacity") when capacity == 0.
  explicit SpscRing(std::size_t capacity) : idx_(checked(capacity)), slots_(new T[capacity]) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const noexcept { return idx_.capacity(); }
  std::size_t size() const noexcept { return idx_.size(); }
  bool empty() const noexcept { return size() == 0; }

  /// Producer only. False (and nothing stored) when full.
  bool try_push(const T& v) noexcept {
    const std::size_t s = idx_.producer_slot();
    if (s == idx_.capacity()) return false;
    slots_[s] = v;
    idx_.producer_commit();
    return true;
  }
  /// Consumer only. False when empty.
  bool try_pop(T& out) noexcept {
    const std::size_t s = idx_.consumer_slot();
    if (s == idx_.capacity()) return false;
    out = slots_[s];
    idx_.consumer_commit();
    return true;
  }

 private:
  static std::size_t checked(std::size_t c) {
    if (c == 0) throw ParamError("capacity", "an SPSC ring needs capacity >= 1");
    return c;
  }
  detail::SpscIndex idx_;
  std::unique_ptr<T[]> slots_;
};

/// SPSC ring of fixed-width rows (e.g. one CSV row of `width` doubles). The consumer reads a row
/// in place with front() and releases it with pop(), so a row is copied exactly once (on push).
template <class T>
class SpscRowRing {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  /// Throws ParamError("capacity") / ParamError("width") when either is 0.
  SpscRowRing(std::size_t capacity_rows, std::size_t width)
      : idx_(checked("capacity", capacity_rows)),
        width_(checked("width", width)),
        data_(new T[capacity_rows * width]()) {}
  SpscRowRing(const SpscRowRing&) = delete;
  SpscRowRing& operator=(const SpscRowRing&) = delete;

  std::size_t capacity() const noexcept { return idx_.capacity(); }
  std::size_t width() const noexcept { return width_; }
  std::size_t size() const noexcept { return idx_.size(); }

  /// Producer only. False when full or row.size() != width().
  bool try_push(std::span<const T> row) noexcept {
    if (row.size() != width_) return false;
    const std::size_t s = idx_.producer_slot();
    if (s == idx_.capacity()) return false;
    T* dst = data_.get() + s * width_;
    for (std::size_t i = 0; i < width_; ++i) dst[i] = row[i];
    idx_.producer_commit();
    return true;
  }

  /// Consumer only. The oldest row, or an empty span when the ring is empty. Valid until pop().
  std::span<const T> front() noexcept {
    const std::size_t s = idx_.consumer_slot();
    if (s == idx_.capacity()) return {};
    return {data_.get() + s * width_, width_};
  }
  /// Consumer only; only after a non-empty front().
  void pop() noexcept { idx_.consumer_commit(); }

 private:
  static std::size_t checked(const char* key, std::size_t c) {
    if (c == 0) throw ParamError(key, "an SPSC row ring needs " + std::string(key) + " >= 1");
    return c;
  }
  detail::SpscIndex idx_;
  std::size_t width_;
  std::unique_ptr<T[]> data_;
};

}  // namespace teleop::core
