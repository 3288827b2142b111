#pragma once
// Named QoS profiles (docs/architecture.md "QoS profiles"): what a run's `dds.qos` key selects.
//   udp      - best-effort, keep-last 1, volatile: what the SCARA paper did over raw UDP;
//   reliable - reliable, keep-last `depth`, volatile.
// Both carry a deadline (a reader expects a sample at least every deadline_ms) and an automatic
// liveliness lease (a writer's participant is declared lost after lease_ms of silence): the two
// status counters the safety watchdog polls. Readers and writers are given the same profile, so
// requested == offered and they always match.
#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace teleop::dds {

enum class QosKind { Udp, Reliable };

struct QosProfile {
  QosKind kind = QosKind::Udp;
  std::int32_t depth = 1;     ///< history depth (keep-last N); forced to 1 for udp
  double deadline_ms = 20.0;  ///< > 0
  double lease_ms = 50.0;     ///< > 0, automatic liveliness lease
};

/// "udp" or "reliable".
std::string_view to_string(QosKind kind) noexcept;

/// The profile named `name` with default deadline/lease/depth. Throws core::ConfigError naming
/// `dds.qos`, the value and the allowed names for anything else.
QosProfile parse_qos_profile(std::string_view name);

/// parse_qos_profile(name) with the numbers set, then validated (throws core::ParamError naming
/// dds.depth / dds.deadline_ms / dds.lease_ms).
QosProfile make_qos_profile(std::string_view name, double deadline_ms, double lease_ms, std::int32_t depth = 8);
QosProfile make_qos_profile(QosKind kind, double deadline_ms, double lease_ms, std::int32_t depth = 8);

/// Throws core::ParamError naming the key: deadline_ms and lease_ms finite and > 0, depth in
/// [1, 10000] for reliable. Called again by every Writer/Reader constructor.
void validate_qos_profile(const QosProfile& p);

struct QosDeleter {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

/// The dds_qos_t of a profile (validated first). `partition` empty = the default partition.
QosPtr make_endpoint_qos(const QosProfile& p);
/// A reader's QoS: as make_endpoint_qos, but `udp` readers keep the last kUdpReaderDepth samples
/// (the writer keeps 1). A 1 kHz loop that wakes late (host stalls of 20-100 ms were measured on
/// the development VM) then still sees every sample that arrived —
/// it acts on the newest, as with depth 1, but realized loss counts only what the network lost,
/// not what the reader cache overwrote (which was ~5 % on a loaded host). History is not a
/// matched QoS, so this changes no compatibility.
QosPtr make_reader_qos(const QosProfile& p);
inline constexpr std::int32_t kUdpReaderDepth = 128;  // a 128 ms stall at 1 kHz
/// A publisher/subscriber QoS holding one partition name (none if empty).
QosPtr make_partition_qos(std::string_view partition);

}  // namespace teleop::dds
