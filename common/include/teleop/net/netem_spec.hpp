#pragma once
// A netem configuration parsed from netem's own words, exactly as `tc qdisc ... netem WORDS`
// takes them (iproute2 tc/q_netem.c netem_parse_opt(), tc-netem(8)), plus project extensions.
// See docs/netem.md for the vocabulary, semantics and differences from the kernel.
//
//   delay TIME [JITTER [CORRELATION]]          (alias: latency)
//   distribution {uniform|normal|pareto|paretonormal}
//   loss [random] PERCENT [CORRELATION]        (alias: drop)
//   loss state P13 [P31 [P32 [P23 [P14]]]]     4-state Markov (GI) model
//   loss gemodel P [R [1-H [1-K]]]             Gilbert-Elliott
//   duplicate PERCENT [CORRELATION]
//   reorder PERCENT [CORRELATION] [gap DISTANCE]   (gap may also stand alone after reorder)
//   corrupt PERCENT [CORRELATION]
//   rate RATE [PACKETOVERHEAD [CELLSIZE [CELLOVERHEAD]]]
//   slot MIN [MAX] [packets N] [bytes N] | slot distribution NAME DELAY JITTER [packets N] [bytes N]
//   limit PACKETS, seed SEED, ecn
// Extensions: `order preserve`, `trace FILE.csv [cycle|hold]`; schedules are a separate type.
//
// Keywords may be abbreviated as tc allows (a prefix, first match in tc's order); sub-keywords
// (random, state, gemodel, distribution names, units) must be exact. TIME: number + ns|us|usec|
// usecs|ms|msec|msecs|s|sec|secs (a unit is required except for 0;
// tc reads a bare number as us); PERCENT: number with optional '%', in [0, 100];
// RATE: number + bit|kbit|mbit|gbit|tbit|kibit|mibit|gibit|tibit|bps|kbps|mbps|gbps|tbps|kibps|
// mibps|gibps|tibps (case-insensitive; bps = bytes/s; no unit = bit/s).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "teleop/net/dist_table.hpp"
#include "teleop/net/trace.hpp"

namespace teleop::net {

enum class Distribution { Uniform, Normal, Pareto, ParetoNormal };
enum class LossModel { Random, FourState, GilbertElliott };

/// Data loaded from a file named in the spec (distribution table, trace). Compares equal
/// whatever it points to: what it was loaded from is part of the spec and compared there.
template <class T>
struct Loaded {
  std::shared_ptr<const T> ptr;
  bool operator==(const Loaded&) const noexcept { return true; }
};

/// Probabilities and correlations are fractions in [0, 1] (tc's PERCENT / 100).
struct NetemSpec {
  // delay / jitter
  std::int64_t delay_ns = 0;
  std::int64_t jitter_ns = 0;          ///< scale sigma of tabledist(); <= INT32_MAX ns as in the kernel
  double delay_corr = 0.0;
  Distribution distribution = Distribution::Uniform;
  bool distribution_given = false;     ///< `distribution uniform` written explicitly
  Loaded<DistTable> dist_table;        ///< null for uniform

  // loss
  LossModel loss_model = LossModel::Random;
  double loss = 0.0;                   ///< random: per-packet probability
  double loss_corr = 0.0;
  bool loss_random_word = false;       ///< `loss random P` (vs. the deprecated `loss P`)
  bool loss_given = false;             ///< any loss word (tc's `ecn` needs one)
  struct FourState {
    double p13 = 0, p31 = 1, p32 = 0, p23 = 1, p14 = 0;
    bool operator==(const FourState&) const = default;
  } state;
  struct GilbertElliott {
    double p = 0, r = 1, one_minus_h = 1, one_minus_k = 0;
    bool operator==(const GilbertElliott&) const = default;
  } ge;
  bool ecn = false;

  double duplicate = 0.0, duplicate_corr = 0.0;
  double reorder = 0.0, reorder_corr = 0.0;
  std::uint32_t gap = 0;               ///< as sent to the kernel: 1 when reorder is given without gap
  bool gap_given = false;
  double corrupt = 0.0, corrupt_corr = 0.0;

  // rate: bytes per second as the kernel holds it (tc divides bits by 8); 0 = no rate limit
  std::uint64_t rate_Bps = 0;
  std::int32_t packet_overhead = 0;
  std::uint32_t cell_size = 0;
  std::int32_t cell_overhead = 0;

  struct Slot {
    bool enabled = false;
    bool use_dist = false;
    std::int64_t min_delay_ns = 0, max_delay_ns = 0;
    Distribution dist = Distribution::Uniform;
    std::int64_t dist_delay_ns = 0, dist_jitter_ns = 0;
    std::int32_t max_packets = 0, max_bytes = 0;   ///< 0 = unlimited
    Loaded<DistTable> table;                       ///< `slot distribution NAME`'s table; null for uniform
    bool operator==(const Slot&) const = default;
  } slot;

  std::optional<std::uint32_t> limit;  ///< packets; tc's default 1000 is NOT applied (docs/netem.md)
  std::optional<std::uint64_t> seed;

  // extensions
  bool order_preserve = false;
  std::string trace_file;              ///< as written
  TraceEnd trace_end = TraceEnd::Cycle;
  Loaded<Trace> trace;

  /// Canonical netem words; parse_netem(to_string()) gives back an equal spec.
  std::string to_string() const;
  /// True for the empty spec (a perfect link).
  bool is_passthrough() const;

  bool operator==(const NetemSpec&) const = default;
};

struct ParseOptions {
  std::filesystem::path base_dir;      ///< relative trace paths are resolved against it (empty = cwd)
  std::filesystem::path dist_dir;      ///< if set, the only place *.dist tables are read from
};

/// Throws core::ConfigError naming the offending word, its position (word index and column), and
/// the allowed values or range. Loads distribution tables and trace files named in the words.
NetemSpec parse_netem(std::string_view words, const ParseOptions& opts = {});

std::string_view to_string(Distribution d) noexcept;

/// A netem spec that changes over time: entries[i].spec applies from t_s (seconds since the
/// channel's epoch) until the next entry; before the first entry the link is perfect.
struct ScheduleEntry {
  double t_s = 0.0;
  NetemSpec spec;
  bool operator==(const ScheduleEntry&) const = default;
};
struct Schedule {
  std::vector<ScheduleEntry> entries;
  static Schedule constant(NetemSpec spec) { return Schedule{{ScheduleEntry{0.0, std::move(spec)}}}; }
  bool operator==(const Schedule&) const = default;
};

/// Throws core::ConfigError unless the schedule is non-empty and its times are finite, >= 0 and
/// strictly increasing (the message names the entry index and both times).
void validate_schedule(const Schedule& s);
/// Builds and validates a schedule from (t_s, netem words) pairs, e.g. from YAML
/// `[{t_s: 0, netem: "delay 0ms"}, {t_s: 10, netem: "delay 500ms"}]`. Parse errors are prefixed
/// with "schedule[i]".
Schedule parse_schedule(const std::vector<std::pair<double, std::string>>& entries, const ParseOptions& opts = {});

// Unit parsers (tc's get_time64 / parse_percent / get_rate64), exposed for the config layer.
/// Nanoseconds; throws ConfigError on a bad unit or a negative value. `what` names the field.
std::int64_t parse_time_ns(std::string_view word, std::string_view what = "time");
/// Fraction in [0, 1].
double parse_percent(std::string_view word, std::string_view what = "percent");
/// Bytes per second.
std::uint64_t parse_rate_Bps(std::string_view word, std::string_view what = "rate");

}  // namespace teleop::net
