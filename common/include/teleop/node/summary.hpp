#pragma once
// DIR/<role>.json: what one node measured (cycles, loop lateness, RTT/one-way percentiles, rejected
// samples by cause, faults). Written by live and virtual runs alike; metrics.json is built from it.
#include <nlohmann/json.hpp>

#include <string>

#include "teleop/core/cpu_time.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/node/node.hpp"

namespace teleop::node {

class SummaryBuilder {
 public:
  explicit SummaryBuilder(Role role) : role_(role) {}
  void finish(const Node& node, const core::LoopStats& loop, const std::string& policy, std::uint64_t log_dropped,
              bool stopped_by_peer, bool interrupted);
  const nlohmann::json& json() const { return j_; }
  /// An extra key (after finish()).
  void set(const std::string& key, nlohmann::json value) { j_[key] = std::move(value); }
  /// A live run's `cpu` key (after finish()): the loop's wall and CPU time (core::CpuMeter around
  /// it) and the CPU time per cycle, cpu / cycles (cycles = the loop's body calls, at least 1).
  void set_cpu(const core::CpuUse& loop, std::uint64_t cycles);
  /// Writes atomically (temp file + rename) so a crash never leaves half a summary.
  void write(const std::string& path) const;

 private:
  Role role_;
  nlohmann::json j_;
};

}  // namespace teleop::node
