#pragma once
// RAII over Cyclone DDS (C API 0.10.2) entities: a handle deleted on destruction, move-only.
// Every setup-time failure of the C API throws std::runtime_error carrying dds_strretcode();
// calls made inside a control loop (write, take, status polls) return a value and never throw.
#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

namespace teleop::dds {

/// Throws std::runtime_error("<what>: <dds_strretcode(ret)>") if ret < 0, else returns ret.
dds_entity_t check_entity(dds_entity_t ret, std::string_view what);
void check_ret(dds_return_t ret, std::string_view what);

/// Owns one dds_entity_t; dds_delete() on destruction deletes its children too.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t h) noexcept : h_(h) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : h_(std::exchange(o.h_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = std::exchange(o.h_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const noexcept { return h_; }
  explicit operator bool() const noexcept { return h_ > 0; }
  /// Deleting an entity whose parent was deleted first returns an error we can ignore: the
  /// handle is already gone.
  void reset() noexcept {
    if (h_ > 0) (void)dds_delete(h_);
    h_ = 0;
  }

 private:
  dds_entity_t h_ = 0;
};

namespace detail {
struct DomainRef;
}

/// A domain participant. With a non-empty `config_xml` (a Cyclone XML document or fragment, see
/// cyclone_config_xml()) the domain is created first with dds_create_domain(), so a run can pin
/// its interface and peers without touching CYCLONEDDS_URI; with an empty one, Cyclone's defaults
/// (and CYCLONEDDS_URI) apply. Participants of one process on the same domain share one domain
/// instance, which must then have the same config (else std::runtime_error); the domain is
/// deleted with the last of them. A config carrying the bind-device marker (binding.hpp; the
/// localhost profile does) gets the wildcard receive sockets Cyclone creates for it bound to that
/// device; if that fails, a warning is logged and the participant works unrestricted.
class Participant {
 public:
  /// Throws core::ParamError (dds.domain_id) for an id outside [0, 232], std::runtime_error on a
  /// DDS failure (e.g. an XML config Cyclone rejects).
  explicit Participant(std::uint32_t domain_id, std::string_view config_xml = {});
  ~Participant();
  Participant(Participant&&) noexcept;
  Participant& operator=(Participant&&) noexcept;
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  dds_entity_t handle() const noexcept { return pp_.get(); }
  std::uint32_t domain_id() const noexcept { return domain_id_; }

 private:
  std::shared_ptr<detail::DomainRef> domain_;  // outlives pp_ (declared first, destroyed last)
  Entity pp_;
  std::uint32_t domain_id_ = 0;
};

}  // namespace teleop::dds
