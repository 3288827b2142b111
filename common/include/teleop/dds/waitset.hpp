#pragma once
// A waitset over several readers, so a relay (the emulator) blocks until any direction has data,
// with a guard condition another thread sets to wake it for shutdown.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/participant.hpp"

namespace teleop::dds {

class WaitSet {
 public:
  /// Token reported for wake() in wait()'s `triggered`.
  static constexpr std::intptr_t kWakeToken = -1;

  /// Throws std::runtime_error on a DDS failure.
  explicit WaitSet(const Participant& pp);

  /// Wait for data on `reader`, reported as `token` (>= 0). The reader must outlive the waitset's
  /// waits (its read condition goes with it).
  template <class T>
  void attach(const Reader<T>& reader, std::intptr_t token) {
    attach_reader(reader.handle(), token);
  }

  /// Blocks until an attached reader has data, wake() was called, or `timeout` passed. Writes up
  /// to triggered.size() tokens of the ready attachments; returns how many are ready (0 on
  /// timeout or error). Never throws; resets the wake flag.
  std::size_t wait(std::chrono::nanoseconds timeout, std::span<std::intptr_t> triggered = {}) noexcept;

  /// Wakes a thread blocked in wait() (thread-safe).
  void wake() noexcept;

 private:
  void attach_reader(dds_entity_t reader, std::intptr_t token);

  Entity ws_;
  Entity guard_;
  std::vector<Entity> conditions_;  // read conditions (children of their readers)
};

}  // namespace teleop::dds
