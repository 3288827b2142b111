#pragma once
// netem jitter distribution tables (iproute2's normal.dist, pareto.dist, paretonormal.dist) and
// the kernel's table sampler.
//
// File format (iproute2 tc/q_netem.c get_distribution()): text; lines starting with '#' or empty
// are skipped; every other line holds whitespace-separated integers (strtol base 0), each an int16
// sample of the inverse CDF scaled by NETEM_DIST_SCALE = 8192 (so a unit-variance table gives
// sigma-scaled jitter). At most NETEM_DIST_MAX = 16384 entries; the shipped tables have 4096.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace teleop::net {

inline constexpr std::int32_t kNetemDistScale = 8192;   // NETEM_DIST_SCALE (include/uapi/linux/pkt_sched.h)
inline constexpr std::size_t kNetemDistMax = 16384;     // NETEM_DIST_MAX

struct DistTable {
  std::string name;             ///< "normal", "pareto", ...
  std::filesystem::path file;   ///< where it was read from
  std::vector<std::int16_t> table;
};

/// Directories searched for NAME.dist, in order. If TELEOP_TC_DIST_DIR is set it is the only
/// entry (an explicit override must not silently fall back); otherwise tc's own TC_LIB_DIR (if
/// set), /usr/lib/tc, every /usr/lib/<multiarch>/tc, /usr/lib64/tc, /usr/local/lib/tc.
std::vector<std::filesystem::path> tc_dist_dirs();

/// Reads NAME.dist from `dir` if not empty, else from the first of tc_dist_dirs() that has it.
/// Throws core::ConfigError naming the distribution, the directories searched and the override
/// variable when the file is missing, and FILE:LINE for a malformed or out-of-range entry.
DistTable load_dist_table(std::string_view name, const std::filesystem::path& dir = {});

/// Parses a table from text (the file format above); `file` only names the source in errors.
DistTable parse_dist_table(std::string_view text, std::string name, const std::filesystem::path& file);

/// sch_netem.c tabledist(): a value with location mu and scale sigma from one uniform u32 `rnd`.
///   sigma == 0:       mu
///   no table:         ((rnd % (2 sigma)) + mu) - sigma                    (uniform on [mu-sigma, mu+sigma))
///   table t = T[rnd % size]:
///     x = (sigma % 8192) * t, rounded half away from zero by +-4096;
///     return x / 8192 + (sigma / 8192) * t + mu                          (C integer division)
/// The split of sigma keeps the product inside 64 bits exactly as the kernel does, so results
/// match it bit for bit. sigma must be >= 0 (the kernel caps |jitter| to INT32_MAX ns).
std::int64_t tabledist(std::int64_t mu, std::int32_t sigma, std::uint32_t rnd, const DistTable* dist) noexcept;

}  // namespace teleop::net
