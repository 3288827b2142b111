#pragma once
// Typed writer and reader, each in one partition (through its own publisher/subscriber with
// dds_qset_partition1), with the QoS of a named profile (qos.hpp). The status queries are what a
// safety watchdog polls every cycle without callbacks; they and write/take never throw.
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "teleop/dds/participant.hpp"
#include "teleop/dds/qos.hpp"
#include "teleop/dds/topic.hpp"

namespace teleop::dds {

/// Liveliness of the writers a reader is matched with (DDS LIVELINESS_CHANGED): alive/not_alive
/// are current counts; lost_total counts alive -> not-alive transitions seen by this reader.
struct LivelinessCounts {
  std::uint32_t alive = 0;
  std::uint32_t not_alive = 0;
  std::uint64_t lost_total = 0;
};

namespace detail {

/// The non-template part of a writer or reader: publisher/subscriber (owns the endpoint as its
/// child) plus the endpoint's handle.
struct EndpointHandles {
  Entity group;              // publisher or subscriber carrying the partition
  dds_entity_t endpoint = 0; // child of group, deleted with it
};

EndpointHandles create_writer(const Participant& pp, dds_entity_t topic, const QosProfile& qos,
                              std::string_view partition);
EndpointHandles create_reader(const Participant& pp, dds_entity_t topic, const QosProfile& qos,
                              std::string_view partition);
/// A monitoring reader (the web view): best-effort, keep-last `depth`, volatile, no deadline, an
/// infinite liveliness lease — compatible with every writer profile, and it asks nothing of the
/// writers (no acknowledgements, no resends), so a monitor cannot hold up a node's writes. Each
/// name in `partitions` may hold DDS partition wildcards (`*`, `?`).
EndpointHandles create_monitor_reader(const Participant& pp, dds_entity_t topic, std::int32_t depth,
                                      const std::vector<std::string>& partitions);

std::uint32_t publication_matched(dds_entity_t writer) noexcept;
std::uint32_t subscription_matched(dds_entity_t reader) noexcept;
std::uint64_t offered_deadline_missed_total(dds_entity_t writer) noexcept;
std::uint64_t liveliness_lost_total(dds_entity_t writer) noexcept;
std::uint64_t requested_deadline_missed_total(dds_entity_t reader) noexcept;
/// Adds positive not_alive changes to lost_total (the change fields reset on each query: this
/// reader object must be the only one asking).
void liveliness_changed(dds_entity_t reader, LivelinessCounts& counts) noexcept;
/// Polls `count()` every millisecond until it is >= n or `timeout` passed.
bool wait_count(std::uint32_t (*count)(dds_entity_t) noexcept, dds_entity_t e, std::uint32_t n,
                std::chrono::nanoseconds timeout);

/// Installs (fn non-null) a DATA_AVAILABLE listener calling (*fn)() on Cyclone's delivery thread.
void set_data_listener(dds_entity_t reader, std::function<void()>* fn);

/// Blocks on a per-reader waitset with a read condition until data is present or timeout.
struct ReaderWait {
  Entity waitset;  // child of the participant; deleted before the reader's subscriber
  ReaderWait() = default;
  ReaderWait(const Participant& pp, dds_entity_t reader);
  bool wait(std::chrono::nanoseconds timeout) const noexcept;
};

}  // namespace detail

template <class T>
class Writer {
 public:
  /// Throws core::ParamError for a bad profile, std::runtime_error on a DDS failure.
  Writer(const Participant& pp, const Topic<T>& topic, const QosProfile& qos, std::string_view partition)
      : h_(detail::create_writer(pp, topic.handle(), qos, partition)), partition_(partition) {}

  /// False if the sample could not be written (e.g. reliable and a blocked reader); never throws.
  bool write(const T& sample) noexcept { return dds_write(h_.endpoint, &sample) >= 0; }

  std::uint32_t matched_count() const noexcept { return detail::publication_matched(h_.endpoint); }
  /// Setup-time wait for `n` matched readers (e.g. the peer node), bounded by `timeout`.
  bool wait_matched(std::uint32_t n, std::chrono::nanoseconds timeout) const {
    return detail::wait_count(&detail::publication_matched, h_.endpoint, n, timeout);
  }
  std::uint64_t offered_deadline_missed_total() const noexcept {
    return detail::offered_deadline_missed_total(h_.endpoint);
  }
  std::uint64_t liveliness_lost_total() const noexcept { return detail::liveliness_lost_total(h_.endpoint); }

  dds_entity_t handle() const noexcept { return h_.endpoint; }
  const std::string& partition() const noexcept { return partition_; }

 private:
  detail::EndpointHandles h_;
  std::string partition_;
};

/// Selects Reader's monitoring constructor (detail::create_monitor_reader).
struct MonitorQos {
  std::int32_t depth = 256;
};

template <class T>
class Reader {
 public:
  /// A monitoring reader on several partitions (wildcards allowed); see detail::create_monitor_reader.
  Reader(const Participant& pp, const Topic<T>& topic, MonitorQos mq, const std::vector<std::string>& partitions)
      : h_(detail::create_monitor_reader(pp, topic.handle(), mq.depth, partitions)),
        wait_(pp, h_.endpoint),
        partition_(join(partitions)) {}

  /// Throws core::ParamError for a bad profile, std::runtime_error on a DDS failure.
  Reader(const Participant& pp, const Topic<T>& topic, const QosProfile& qos, std::string_view partition)
      : h_(detail::create_reader(pp, topic.handle(), qos, partition)),
        wait_(pp, h_.endpoint),
        partition_(partition) {}

  /// Appends every valid sample waiting in the reader (oldest first) to `out`; returns how many.
  /// Reserve `out` beforehand to keep the loop allocation-free. Thread-safe (stack buffers).
  std::size_t take_all(std::vector<T>& out) {
    std::size_t added = 0;
    Batch b;
    // Bounded: the reader cache holds at most `depth` samples per writer, so a few rounds drain it.
    for (int round = 0; round < kMaxRounds; ++round) {
      const int n = take_batch(b);
      for (int i = 0; i < n; ++i) {
        if (b.info[static_cast<std::size_t>(i)].valid_data) {
          out.push_back(b.buf[static_cast<std::size_t>(i)]);
          ++added;
        }
      }
      if (n < static_cast<int>(kBatch)) break;
    }
    return added;
  }

  /// Takes everything waiting and keeps only the newest valid sample in `out`; false (and `out`
  /// untouched) if there was none. Thread-safe (stack buffers).
  bool take_latest(T& out) noexcept {
    bool got = false;
    Batch b;
    for (int round = 0; round < kMaxRounds; ++round) {
      const int n = take_batch(b);
      for (int i = n - 1; i >= 0; --i) {
        if (b.info[static_cast<std::size_t>(i)].valid_data) {
          out = b.buf[static_cast<std::size_t>(i)];
          got = true;
          break;
        }
      }
      if (n < static_cast<int>(kBatch)) break;
    }
    return got;
  }

  /// Blocks until a sample is waiting or `timeout` passes; true if data is there.
  bool wait(std::chrono::nanoseconds timeout) const noexcept { return wait_.wait(timeout); }

  /// Runs `fn` on Cyclone's delivery thread whenever data arrives: no thread wake-up between the
  /// network and the application, which halves the round trip against wait() (bench-rtt). `fn`
  /// must be short, must not block and must not throw (it runs inside the C library); take and
  /// write from inside it are fine. Set it once; it stays until the reader is destroyed, and the
  /// reader must not be moved after it is set (the callback may refer to it).
  void on_data(std::function<void()> fn) {
    on_data_ = std::make_unique<std::function<void()>>(std::move(fn));
    detail::set_data_listener(h_.endpoint, on_data_.get());
  }

  std::uint32_t matched_count() const noexcept { return detail::subscription_matched(h_.endpoint); }
  bool wait_matched(std::uint32_t n, std::chrono::nanoseconds timeout) const {
    return detail::wait_count(&detail::subscription_matched, h_.endpoint, n, timeout);
  }
  /// Cumulative count of deadline periods in which no sample arrived (per instance).
  std::uint64_t deadline_missed_total() const noexcept {
    return detail::requested_deadline_missed_total(h_.endpoint);
  }
  /// Current alive/not-alive writer counts, plus the lost transitions accumulated by this object.
  /// Call from one thread (it keeps the running total).
  LivelinessCounts liveliness() noexcept {
    detail::liveliness_changed(h_.endpoint, live_);
    return live_;
  }

  dds_entity_t handle() const noexcept { return h_.endpoint; }
  const std::string& partition() const noexcept { return partition_; }

 private:
  static constexpr std::size_t kBatch = 8;
  static constexpr int kMaxRounds = 128;
  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& p : v) s += (s.empty() ? "" : ",") + p;
    return s;
  }
  struct Batch {
    std::array<T, kBatch> buf;
    std::array<dds_sample_info_t, kBatch> info;
  };

  int take_batch(Batch& b) noexcept {
    void* ptrs[kBatch];
    for (std::size_t i = 0; i < kBatch; ++i) ptrs[i] = &b.buf[i];
    // Caller-owned buffers: Cyclone deserializes into them (fixed-size types, no loans, no heap).
    const dds_return_t n = dds_take(h_.endpoint, ptrs, b.info.data(), kBatch, kBatch);
    return n < 0 ? 0 : static_cast<int>(n);
  }

  std::unique_ptr<std::function<void()>> on_data_;  // outlives the reader entity (declared first)
  detail::EndpointHandles h_;
  detail::ReaderWait wait_;  // destroyed before h_ (declared after it)
  std::string partition_;
  LivelinessCounts live_;
};

}  // namespace teleop::dds
