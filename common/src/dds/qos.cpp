#include "teleop/dds/qos.hpp"

#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::dds {

std::string_view to_string(QosKind kind) noexcept {
  switch (kind) {
    case QosKind::Udp: return "udp";
    case QosKind::Reliable: return "reliable";
  }
  return "unknown";
}

QosProfile parse_qos_profile(std::string_view name) {
  if (name == "udp") return QosProfile{QosKind::Udp, 1, 20.0, 50.0};
  if (name == "reliable") return QosProfile{QosKind::Reliable, 8, 20.0, 50.0};
  throw core::ConfigError::at("dds.qos", "unknown QoS profile '" + std::string(name) +
                          "' (allowed: udp, reliable)");
}

QosProfile make_qos_profile(std::string_view name, double deadline_ms, double lease_ms, std::int32_t depth) {
  QosProfile p = parse_qos_profile(name);
  p.deadline_ms = deadline_ms;
  p.lease_ms = lease_ms;
  if (p.kind == QosKind::Reliable) p.depth = depth;
  validate_qos_profile(p);
  return p;
}

QosProfile make_qos_profile(QosKind kind, double deadline_ms, double lease_ms, std::int32_t depth) {
  return make_qos_profile(to_string(kind), deadline_ms, lease_ms, depth);
}

void validate_qos_profile(const QosProfile& p) {
  core::require_positive("dds.deadline_ms", p.deadline_ms);
  core::require_positive("dds.lease_ms", p.lease_ms);
  // An upper bound keeps the ms -> ns conversion far from int64 overflow (one day is plenty).
  core::require_range("dds.deadline_ms", p.deadline_ms, 0.0, 86'400'000.0);
  core::require_range("dds.lease_ms", p.lease_ms, 0.0, 86'400'000.0);
  if (p.kind == QosKind::Reliable) core::require_range("dds.depth", p.depth, 1, 10000);
}

namespace {
dds_duration_t ms_to_duration(double ms) { return static_cast<dds_duration_t>(std::llround(ms * 1e6)); }
}  // namespace

QosPtr make_endpoint_qos(const QosProfile& p) {
  validate_qos_profile(p);
  QosPtr q(dds_create_qos());
  if (p.kind == QosKind::Udp) {
    dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  } else {
    // Keep-last writers replace instead of blocking, so max_blocking_time only bounds a write
    // against a reader that stopped acknowledging; keep it short for a 1 kHz loop.
    dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(1));
    dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, p.depth);
  }
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_deadline(q.get(), ms_to_duration(p.deadline_ms));
  dds_qset_liveliness(q.get(), DDS_LIVELINESS_AUTOMATIC, ms_to_duration(p.lease_ms));
  return q;
}

QosPtr make_reader_qos(const QosProfile& p) {
  QosPtr q = make_endpoint_qos(p);
  if (p.kind == QosKind::Udp) dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, kUdpReaderDepth);
  return q;
}

QosPtr make_partition_qos(std::string_view partition) {
  QosPtr q(dds_create_qos());
  if (!partition.empty()) dds_qset_partition1(q.get(), std::string(partition).c_str());
  return q;
}

}  // namespace teleop::dds
