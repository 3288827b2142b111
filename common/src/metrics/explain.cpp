#include "teleop/metrics/explain.hpp"

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "teleop/core/error.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/safety/types.hpp"

namespace teleop::metrics {

using nlohmann::json;

const char* to_string(EndHow h) {
  switch (h) {
    case EndHow::Completed: return "completed";
    case EndHow::Interrupted: return "interrupted";
    case EndHow::TimeLimit: return "time_limit";
    case EndHow::ProcessDied: return "process_died";
    case EndHow::ProcessFailed: return "process_failed";
  }
  return "?";
}

std::string signal_name(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
}

json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) return json();
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

namespace {

// Faults of a node whose summary is missing (it died): every entry into safe or fault in its log.
json faults_from_log(const std::string& csv, const std::string& role) {
  json out = json::array();
  CsvTable t;
  try {
    t = read_csv(csv);
  } catch (const core::ConfigError&) {
    return out;
  }
  const int ts = t.col("t_s"), st = t.col("state");
  if (ts < 0 || st < 0) return out;
  int prev = -1;
  for (const auto& r : t.rows) {
    const int s = static_cast<int>(r[st]);
    if (s != prev && prev >= 0 &&
        (s == static_cast<int>(safety::NodeState::Safe) || s == static_cast<int>(safety::NodeState::Fault))) {
      out.push_back(json{{"t_s", r[ts]},
                         {"node", role},
                         {"cause", std::string(safety::to_string(static_cast<safety::NodeState>(prev))) + "->" +
                                       safety::to_string(static_cast<safety::NodeState>(s)) +
                                       ": cause unknown (from the log; the node left no summary)"}});
    }
    prev = s;
  }
  return out;
}

// Arrivals at the receiver of one direction, and why those not used were rejected.
json arrivals_of(const json& rx) {
  if (!rx.is_object() || !rx.contains("accepted")) return nullptr;
  const double acc = rx["accepted"].get<double>();
  double rej = 0;
  json by = json::object();
  if (rx.contains("rejected") && rx["rejected"].is_object()) {
    for (const auto& [k, v] : rx["rejected"].items()) {
      if (v.is_number() && v.get<double>() > 0) {
        by[k] = v;
        rej += v.get<double>();
      }
    }
  }
  const double n = acc + rej;
  return json{{"arrivals", n}, {"accepted", acc}, {"rejected", rej},
              {"rejected_share", n > 0 ? json(rej / n) : json(nullptr)}, {"rejected_by_cause", by}};
}

}  // namespace

std::string netem_words(const setup::ExperimentConfig& cfg, bool m2s) {
  return m2s ? cfg.network.m2s_text : cfg.network.s2m_text;
}

void explain(json& m, const std::string& dir, const setup::ExperimentConfig& cfg, const RunEnd& end) {
  const json ms = read_json_file(dir + "/master.json");
  const json ss = read_json_file(dir + "/slave.json");

  m["completed"] = end.how == EndHow::Completed;
  json procs = json::array();
  for (const auto& p : end.processes) {
    json j{{"name", p.name}};
    if (p.signal > 0) {
      j["signal"] = p.signal;
      j["signal_name"] = signal_name(p.signal);
    } else {
      j["exit_code"] = p.exit_code;
    }
    j["t_s"] = std::isfinite(p.t_s) ? json(p.t_s) : json(nullptr);
    procs.push_back(j);
  }
  m["ended"] = json{{"how", to_string(end.how)},
                    {"detail", end.detail},
                    {"t_s", std::isfinite(end.t_s) ? json(end.t_s) : json(nullptr)},
                    {"processes", procs}};

  // The span the master's log covers: the real duration of an interrupted or crashed run.
  try {
    const CsvTable t = read_csv(dir + "/master.csv");
    const int c = t.col("t_s");
    if (c >= 0 && t.rows.size() >= 2) {
      const double dt = t.rows[1][c] - t.rows[0][c];
      m["run_s"] = t.rows.back()[c] - t.rows.front()[c] + dt;
    } else {
      m["run_s"] = 0.0;
    }
  } catch (const core::ConfigError&) {
    m["run_s"] = nullptr;
  }

  m["netem_words"] = json{{"m2s", netem_words(cfg, true)}, {"s2m", netem_words(cfg, false)}};
  m["security"] = !cfg.dds.security.dir.empty();
  // m2s samples arrive at the slave, s2m at the master.
  m["arrivals"] = json{{"m2s", arrivals_of(ss)}, {"s2m", arrivals_of(ms)}};
  auto all = [](const json& j) { return j.is_object() && j.contains("one_way_all_ms") ? j["one_way_all_ms"] : json(nullptr); };
  m["one_way_ms_all"] = json{{"m2s", all(ss)}, {"s2m", all(ms)}};

  // A node that died left no summary: its faults come from its log.
  if (!m.contains("faults") || !m["faults"].is_array()) m["faults"] = json::array();
  for (const auto& [role, sum] : {std::pair<std::string, const json*>{"master", &ms}, {"slave", &ss}}) {
    if (sum->is_object()) continue;
    for (const auto& f : faults_from_log(dir + "/" + role + ".csv", role)) m["faults"].push_back(f);
  }
}

}  // namespace teleop::metrics
