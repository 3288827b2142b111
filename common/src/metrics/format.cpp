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

}  // namespace

std::string format_summary(const nlohmann::json& m, const std::string& out_dir) {
  std::ostringstream os;
  os << "scheme " << m.value("scheme", "?") << (m.value("virtual", false) ? " (virtual time)" : " (live)") << ", "
     << fmt(m["duration_s"]) << " s, " << fmt(m["cycles"]["master"]) << "/" << fmt(m["cycles"]["slave"])
     << " cycles (master/slave)\n";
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
  if (m["rtt_ms"].is_object()) {
    os << "  rtt       p50 " << fmt(m["rtt_ms"]["p50"]) << " ms, p99 " << fmt(m["rtt_ms"]["p99"]) << " ms, max "
       << fmt(m["rtt_ms"]["max"]) << " ms\n";
  }
  const auto& ow = m["one_way_ms"];
  if (ow["m2s"].is_object()) {
    os << "  one-way   m2s p50 " << fmt(ow["m2s"]["p50"]) << " ms, s2m p50 " << fmt(ow["s2m"]["p50"]) << " ms\n";
  }
  os << "  loss      m2s " << fmt(m["loss"]["m2s"]) << ", s2m " << fmt(m["loss"]["s2m"]) << "\n";
  os << "  overruns  master " << fmt(m["overruns"]["master"]) << ", slave " << fmt(m["overruns"]["slave"]) << "\n";
  os << "  faults    " << m["faults"].size() << "\n";
  os << "  stable    " << (m.value("stable", false) ? "yes" : "NO") << " (" << m.value("stability_reason", "") << ")\n";
  os << "  results   " << out_dir << "/metrics.json\n";
  return os.str();
}

}  // namespace teleop::metrics
