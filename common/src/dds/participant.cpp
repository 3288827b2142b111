#include "teleop/dds/participant.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <iterator>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "teleop/dds/binding.hpp"
#include "teleop/dds/domain.hpp"

namespace teleop::dds {

dds_entity_t check_entity(dds_entity_t ret, std::string_view what) {
  if (ret < 0) throw std::runtime_error(std::string(what) + ": " + dds_strretcode(ret));
  return ret;
}

void check_ret(dds_return_t ret, std::string_view what) {
  if (ret < 0) throw std::runtime_error(std::string(what) + ": " + dds_strretcode(ret));
}

namespace detail {

/// One explicitly created domain (handle > 0) or Cyclone's implicit one (handle 0, deleted by
/// Cyclone with its last participant).
struct DomainRef {
  std::uint32_t id = 0;
  dds_entity_t handle = 0;
  std::string config;
};

namespace {

// Cyclone keeps one instance per domain id per process, so the sharing has to be process-wide
// too: this mirrors Cyclone's own table, it is not application state.
struct Registry {
  std::recursive_mutex mu;  // recursive: a DomainRef dropped while acquiring (an exception) re-enters
  std::map<std::uint32_t, std::weak_ptr<DomainRef>> domains;
};
Registry& registry() {
  static Registry r;
  return r;
}

void release_domain(DomainRef* d) noexcept {
  // Delete first, then forget, without the lock: a creator waiting for the id retries until the
  // delete is through (see acquire_domain).
  if (d->handle > 0) (void)dds_delete(d->handle);
  {
    Registry& r = registry();
    std::lock_guard<std::recursive_mutex> lock(r.mu);
    auto it = r.domains.find(d->id);
    if (it != r.domains.end() && it->second.expired()) r.domains.erase(it);
  }
  delete d;
}

std::shared_ptr<DomainRef> acquire_domain(std::uint32_t id, std::string_view config) {
  Registry& r = registry();
  std::lock_guard<std::recursive_mutex> lock(r.mu);
  if (auto it = r.domains.find(id); it != r.domains.end()) {
    if (auto live = it->second.lock()) {
      if (live->config != config) {
        throw std::runtime_error("DDS domain " + std::to_string(id) +
                                 " is already in use in this process with a different Cyclone config");
      }
      return live;
    }
  }
  dds_entity_t handle = 0;
  if (!config.empty()) {
    const std::string cfg(config);
    handle = dds_create_domain(static_cast<dds_domainid_t>(id), cfg.c_str());
    // A domain being torn down by another thread (or Cyclone's implicit one whose last
    // participant just went) still exists for a moment: retry for up to ~1 s.
    for (int i = 0; i < 1000 && handle == DDS_RETCODE_PRECONDITION_NOT_MET; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      handle = dds_create_domain(static_cast<dds_domainid_t>(id), cfg.c_str());
    }
    (void)check_entity(handle, "dds_create_domain(" + std::to_string(id) + ")");
  }
  // Made only once the domain exists: the deleter takes the registry lock we are holding.
  auto ref = std::shared_ptr<DomainRef>(new DomainRef{id, handle, std::string(config)}, &release_domain);
  r.domains[id] = ref;
  return ref;
}

}  // namespace
}  // namespace detail

Participant::Participant(std::uint32_t domain_id, std::string_view config_xml) : domain_id_(domain_id) {
  validate_domain_id(domain_id);
  // Cyclone 0.10 binds its receive sockets to the wildcard address (binding.hpp): the sockets this
  // domain and participant create are restricted to the pinned device right after.
  const std::string device = bind_device_of(config_xml);
  const std::vector<int> before = device.empty() ? std::vector<int>{} : wildcard_udp_sockets();
  domain_ = detail::acquire_domain(domain_id, config_xml);
  pp_ = Entity(check_entity(dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr),
                            "dds_create_participant(" + std::to_string(domain_id) + ")"));
  if (!device.empty()) {
    const std::vector<int> after = wildcard_udp_sockets();
    std::vector<int> fresh;
    std::set_difference(after.begin(), after.end(), before.begin(), before.end(), std::back_inserter(fresh));
    const std::string ifname = interface_name_for(device);
    if (ifname.empty()) {
      spdlog::warn("DDS domain {}: no interface '{}' to bind the receive sockets to; they accept any interface",
                   domain_id, device);
    } else if (const BindResult r = bind_sockets_to_device(fresh, ifname); !r.error.empty()) {
      spdlog::warn("DDS domain {}: receive sockets not restricted to {} ({}); they accept any interface", domain_id,
                   ifname, r.error);
    }
  }
}

Participant::~Participant() = default;
Participant::Participant(Participant&&) noexcept = default;
Participant& Participant::operator=(Participant&&) noexcept = default;

}  // namespace teleop::dds
