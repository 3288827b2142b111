#include "teleop/dds/endpoint.hpp"

#include <algorithm>
#include <string>
#include <thread>

namespace teleop::dds {

dds_entity_t create_topic(const Participant& pp, const dds_topic_descriptor_t* desc, std::string_view name) {
  return check_entity(dds_create_topic(pp.handle(), desc, std::string(name).c_str(), nullptr, nullptr),
                      "dds_create_topic(" + std::string(name) + ")");
}

namespace detail {

EndpointHandles create_writer(const Participant& pp, dds_entity_t topic, const QosProfile& qos,
                              std::string_view partition) {
  const QosPtr eq = make_endpoint_qos(qos);  // validates first: ParamError before any entity exists
  const QosPtr pq = make_partition_qos(partition);
  EndpointHandles h;
  h.group = Entity(check_entity(dds_create_publisher(pp.handle(), pq.get(), nullptr), "dds_create_publisher"));
  h.endpoint = check_entity(dds_create_writer(h.group.get(), topic, eq.get(), nullptr),
                            "dds_create_writer(partition '" + std::string(partition) + "')");
  return h;
}

EndpointHandles create_reader(const Participant& pp, dds_entity_t topic, const QosProfile& qos,
                              std::string_view partition) {
  const QosPtr eq = make_reader_qos(qos);
  const QosPtr pq = make_partition_qos(partition);
  EndpointHandles h;
  h.group = Entity(check_entity(dds_create_subscriber(pp.handle(), pq.get(), nullptr), "dds_create_subscriber"));
  h.endpoint = check_entity(dds_create_reader(h.group.get(), topic, eq.get(), nullptr),
                            "dds_create_reader(partition '" + std::string(partition) + "')");
  return h;
}

EndpointHandles create_monitor_reader(const Participant& pp, dds_entity_t topic, std::int32_t depth,
                                      const std::vector<std::string>& partitions) {
  QosPtr eq(dds_create_qos());
  dds_qset_reliability(eq.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(eq.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(eq.get(), DDS_HISTORY_KEEP_LAST, std::max<std::int32_t>(1, depth));
  QosPtr pq(dds_create_qos());
  std::vector<const char*> names;
  for (const auto& p : partitions) names.push_back(p.c_str());
  if (!names.empty()) dds_qset_partition(pq.get(), static_cast<uint32_t>(names.size()), names.data());
  EndpointHandles h;
  h.group = Entity(check_entity(dds_create_subscriber(pp.handle(), pq.get(), nullptr), "dds_create_subscriber"));
  h.endpoint = check_entity(dds_create_reader(h.group.get(), topic, eq.get(), nullptr), "dds_create_reader(monitor)");
  return h;
}

std::uint32_t publication_matched(dds_entity_t writer) noexcept {
  dds_publication_matched_status_t st{};
  return dds_get_publication_matched_status(writer, &st) < 0 ? 0 : st.current_count;
}

std::uint32_t subscription_matched(dds_entity_t reader) noexcept {
  dds_subscription_matched_status_t st{};
  return dds_get_subscription_matched_status(reader, &st) < 0 ? 0 : st.current_count;
}

std::uint64_t offered_deadline_missed_total(dds_entity_t writer) noexcept {
  dds_offered_deadline_missed_status_t st{};
  return dds_get_offered_deadline_missed_status(writer, &st) < 0 ? 0 : st.total_count;
}

std::uint64_t liveliness_lost_total(dds_entity_t writer) noexcept {
  dds_liveliness_lost_status_t st{};
  return dds_get_liveliness_lost_status(writer, &st) < 0 ? 0 : st.total_count;
}

std::uint64_t requested_deadline_missed_total(dds_entity_t reader) noexcept {
  dds_requested_deadline_missed_status_t st{};
  return dds_get_requested_deadline_missed_status(reader, &st) < 0 ? 0 : st.total_count;
}

void liveliness_changed(dds_entity_t reader, LivelinessCounts& counts) noexcept {
  dds_liveliness_changed_status_t st{};
  if (dds_get_liveliness_changed_status(reader, &st) < 0) return;
  counts.alive = st.alive_count;
  counts.not_alive = st.not_alive_count;
  if (st.not_alive_count_change > 0) counts.lost_total += static_cast<std::uint64_t>(st.not_alive_count_change);
}

bool wait_count(std::uint32_t (*count)(dds_entity_t) noexcept, dds_entity_t e, std::uint32_t n,
                std::chrono::nanoseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (count(e) < n) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

namespace {
void on_data_available(dds_entity_t /*reader*/, void* arg) { (*static_cast<std::function<void()>*>(arg))(); }
}  // namespace

void set_data_listener(dds_entity_t reader, std::function<void()>* fn) {
  dds_listener_t* l = dds_create_listener(fn);
  dds_lset_data_available(l, fn ? &on_data_available : nullptr);
  const dds_return_t rc = dds_set_listener(reader, l);
  dds_delete_listener(l);
  check_ret(rc, "dds_set_listener");
}

ReaderWait::ReaderWait(const Participant& pp, dds_entity_t reader)
    : waitset(check_entity(dds_create_waitset(pp.handle()), "dds_create_waitset")) {
  // The read condition is the reader's child: it goes with the reader's subscriber.
  const dds_entity_t rc = check_entity(dds_create_readcondition(reader, DDS_ANY_STATE), "dds_create_readcondition");
  check_ret(dds_waitset_attach(waitset.get(), rc, 0), "dds_waitset_attach");
}

bool ReaderWait::wait(std::chrono::nanoseconds timeout) const noexcept {
  const dds_return_t n = dds_waitset_wait(waitset.get(), nullptr, 0, static_cast<dds_duration_t>(timeout.count()));
  return n > 0;
}

}  // namespace detail
}  // namespace teleop::dds
