#include "teleop/node/summary.hpp"

#include "teleop/core/error.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/stats.hpp"

namespace teleop::node {

void SummaryBuilder::finish(const Node& node, const core::LoopStats& loop, const std::string& policy,
                            std::uint64_t log_dropped, bool stopped_by_peer, bool interrupted) {
  using nlohmann::json;
  j_ = json::object();
  j_["role"] = to_string(role_);
  j_["cycles"] = node.cycles();
  j_["sent"] = node.cycles();
  j_["overruns"] = loop.overruns;
  j_["lateness_us"] = json{{"p50", static_cast<double>(loop.lateness_p50_ns) * 1e-3},
                           {"p99", static_cast<double>(loop.lateness_p99_ns) * 1e-3},
                           {"max", static_cast<double>(loop.lateness_max_ns) * 1e-3}};
  j_["policy"] = policy;
  j_["accepted"] = node.accepted();
  j_["seq_first"] = node.first_seq();
  j_["seq_last"] = node.last_seq();
  json rej = json::object();
  for (int r = 0; r < static_cast<int>(Reject::Count); ++r) rej[to_string(static_cast<Reject>(r))] = node.rejected(static_cast<Reject>(r));
  j_["rejected"] = rej;
  j_["device_errors"] = node.device_errors();
  // Only devices that keep counters (CAN): the simulated devices' summaries stay as they were.
  if (const auto dc = node.device().summary_counters(); !dc.empty()) {
    json d = json::object();
    for (const auto& [name, value] : dc) d[name] = value;
    j_["device_counters"] = d;
  }
  j_["remote_restarts"] = node.remote_restarts();
  j_["rtt_ms"] = core::to_json(core::percentile_summary(node.rtt_ms()));
  j_["one_way_ms"] = core::to_json(core::percentile_summary(node.one_way_ms()));
  j_["one_way_all_ms"] = core::to_json(core::percentile_summary(node.one_way_all_ms()));
  json faults = json::array();
  for (const auto& f : node.faults()) faults.push_back(json{{"t_s", f.t_s}, {"node", to_string(role_)}, {"cause", f.cause}});
  j_["faults"] = faults;
  j_["final_state"] = to_string(node.state());
  j_["log_dropped_rows"] = log_dropped;
  j_["stopped_by_peer"] = stopped_by_peer;
  j_["interrupted"] = interrupted;
}

void SummaryBuilder::set_cpu(const core::CpuUse& loop, std::uint64_t cycles) {
  const double n = cycles > 0 ? static_cast<double>(cycles) : 1.0;
  j_["cpu"] = nlohmann::json{{"loop_wall_s", loop.wall_s},
                             {"process_cpu_s", loop.process_cpu_s},
                             {"loop_thread_cpu_s", loop.thread_cpu_s},
                             {"process_cpu_per_cycle_us", loop.process_cpu_s / n * 1e6},
                             {"loop_thread_cpu_per_cycle_us", loop.thread_cpu_s / n * 1e6}};
}

void SummaryBuilder::write(const std::string& path) const { core::write_file_atomic(path, j_.dump(2) + "\n"); }

}  // namespace teleop::node
