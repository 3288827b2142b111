#include "teleop/dds/domain.hpp"

#include "teleop/core/error.hpp"

namespace teleop::dds {

std::uint32_t auto_domain_id(std::uint64_t session_id) noexcept {
  // splitmix64 finalizer: sequential ids spread over the whole range.
  std::uint64_t z = session_id + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return kAutoDomainMin + static_cast<std::uint32_t>(z % (kAutoDomainMax - kAutoDomainMin + 1));
}

std::uint32_t validate_domain_id(std::int64_t id) {
  core::require_range("dds.domain_id", static_cast<double>(id), 0.0, static_cast<double>(kMaxDomainId));
  return static_cast<std::uint32_t>(id);
}

}  // namespace teleop::dds
