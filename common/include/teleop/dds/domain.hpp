#pragma once
// DDS domain ids. Cyclone maps domain d to UDP ports 7400 + 250*d + offset, so with 16-bit ports
// the usable ids are 0..232. Every run gets a domain of its own so that parallel tests, sweep
// points and a user's other DDS applications never cross-talk (docs/architecture.md "Units ... isolated").
#include <cstdint>

namespace teleop::dds {

inline constexpr std::uint32_t kMaxDomainId = 232;
inline constexpr std::uint32_t kAutoDomainMin = 1;    ///< 0 is everybody's default domain: never auto
inline constexpr std::uint32_t kAutoDomainMax = 230;

/// A domain in [1, 230] derived from a session id by a 64-bit mix (splitmix64 finalizer), so that
/// consecutive session ids land on unrelated domains. Deterministic: same id, same domain.
std::uint32_t auto_domain_id(std::uint64_t session_id) noexcept;

/// Throws core::ParamError naming `dds.domain_id` unless 0 <= id <= 232.
std::uint32_t validate_domain_id(std::int64_t id);

}  // namespace teleop::dds
