#include "teleop/metrics/format.hpp"

#include <cmath>
#include <sstream>

namespace teleop::metrics {
namespace {

std::string fmt(const nlohmann::json& v, int prec = 4) {
  if (v.is_null()) return "n/a";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) {
    std::ostringstream os;
    os.precision(prec);
    os << v.get<double>();
    return os.str();
  }
  return v.dump();
}

// Why a receiver rejects a sample, in words a user can act on.
const char* reject_meaning(const std::string& cause) {
  if (cause == "old_sequence") return "arrived after a newer sample: reordered by jitter/reorder";
  if (cause == "too_old") return "older than the staleness bound on arrival";
  if (cause == "wrong_session") return "from another session";
  if (cause == "future_stamp") return "stamped in the future (clock)";
  if (cause == "not_finite") return "non-finite values";
  if (cause == "out_of_range") return "values beyond the validator's limits";
  return "";
}

std::string ended_words(const nlohmann::json& e) {
  const std::string how = e.value("how", "completed");
  if (how == "completed") return "completed";
  const std::string d = e.value("detail", "");
  if (how == "interrupted") return "INTERRUPTED by the user" + (d.empty() ? "" : " (" + d + ")");
  if (how == "time_limit") return "TIME LIMIT hit" + (d.empty() ? "" : " (" + d + ")");
  return "NOT COMPLETED: " + d;
}

// The round trip, one-way delays and rejected arrivals lines (those the run has).
void format_link(std::ostringstream& os, const nlohmann::json& m) {
  if (m["rtt_ms"].is_object()) {
    os << "  rtt       p50 " << fmt(m["rtt_ms"]["p50"]) << " ms, p99 " << fmt(m["rtt_ms"]["p99"]) << " ms, max "
       << fmt(m["rtt_ms"]["max"]) << " ms\n";
  }
  const auto& ow = m["one_way_ms"];
  if (ow["m2s"].is_object()) {
    os << "  one-way   m2s p50 " << fmt(ow["m2s"]["p50"]) << " ms, s2m p50 " << fmt(ow["s2m"]["p50"])
       << " ms (accepted samples)\n";
    if (m.contains("one_way_ms_all") && m["one_way_ms_all"]["m2s"].is_object()) {
      const auto& a = m["one_way_ms_all"];
      os << "            m2s p50 " << fmt(a["m2s"]["p50"]) << " ms, s2m p50 "
         << (a["s2m"].is_object() ? fmt(a["s2m"]["p50"]) : std::string("n/a")) << " ms (all arrivals)\n";
    }
  }
  if (m.contains("arrivals")) {
    for (const char* d : {"m2s", "s2m"}) {
      const auto& a = m["arrivals"][d];
      if (!a.is_object() || !a["rejected_share"].is_number() || a["rejected"].get<double>() <= 0) continue;
      os << "  rejected  " << d << " " << fmt(100.0 * a["rejected_share"].get<double>(), 3) << " % of "
         << fmt(a["arrivals"], 10) << " arrivals:";
      for (const auto& [k, v] : a["rejected_by_cause"].items()) {
        os << " " << k << " " << fmt(v, 10);
        const char* why = reject_meaning(k);
        if (*why) os << " (" << why << ")";
      }
      os << "\n";
    }
  }
}

}  // namespace

std::string format_summary(const nlohmann::json& m, const std::string& out_dir) {
  std::ostringstream os;
  // The real duration when the run was cut short (duration_s is what the file asked for).
  std::string dur = fmt(m["duration_s"]) + " s";
  if (m.contains("run_s") && m["run_s"].is_number() && m["duration_s"].is_number() &&
      std::abs(m["run_s"].get<double>() - m["duration_s"].get<double>()) > 0.05) {
    dur = fmt(m["run_s"]) + " s of " + fmt(m["duration_s"]) + " s";
  }
  os << "scheme " << m.value("scheme", "?") << (m.value("virtual", false) ? " (virtual time)" : " (live)") << ", "
     << dur << ", " << fmt(m["cycles"]["master"]) << "/" << fmt(m["cycles"]["slave"])
     << " cycles (master/slave)\n";
  if (m.contains("ended")) os << "  ended     " << ended_words(m["ended"]) << "\n";
  if (m.contains("netem_words")) {
    const auto& w = m["netem_words"];
    const std::string a = w.value("m2s", ""), b = w.value("s2m", "");
    os << "  network   m2s \"" << (a.empty() ? "none" : a) << "\", s2m \"" << (b.empty() ? "none" : b) << "\"\n";
  }
  if (m.contains("security")) os << "  security  DDS Security " << (m.value("security", false) ? "on" : "off") << "\n";
  os << "  tracking  rms " << fmt(m["tracking"]["rms"]) << " " << m["tracking"].value("unit", "")
     << ", max " << fmt(m["tracking"]["max"]) << "  (slave vs master, same instant)\n";
  if (m.contains("tracking_delay_compensated")) {
    const auto& c = m["tracking_delay_compensated"];
    os << "            rms " << fmt(c["rms"]) << " " << c.value("unit", "") << " against the master delayed by "
       << fmt(c["delay_ms"]) << " ms (m2s p50)\n";
  }
  if (m.contains("force")) {
    os << "  force     rms " << fmt(m["force"]["rms"]) << " " << m["force"].value("unit", "") << ", max "
       << fmt(m["force"]["max"]) << "\n";
  }
  format_link(os, m);
  os << "  loss      m2s " << fmt(m["loss"]["m2s"]) << ", s2m " << fmt(m["loss"]["s2m"]) << "\n";
  os << "  overruns  master " << fmt(m["overruns"]["master"]) << ", slave " << fmt(m["overruns"]["slave"]) << "\n";
  os << "  faults    " << m["faults"].size() << "\n";
  for (const auto& f : m["faults"]) {
    os << "            " << fmt(f.value("t_s", nlohmann::json()), 4) << " s " << f.value("node", "?") << " "
       << f.value("cause", "") << "\n";
  }
  os << "  stable    " << (m.value("stable", false) ? "yes" : "NO") << " (" << m.value("stability_reason", "") << ")\n";
  os << "  results   " << out_dir << "/metrics.json\n";
  return os.str();
}

}  // namespace teleop::metrics
