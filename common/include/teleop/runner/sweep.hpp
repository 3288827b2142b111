#pragma once
// `teleop sweep SWEEP.yaml --out DIR [--jobs N] [--live] [--shard I/N] [--merge]`: a base
// experiment plus axes over any keys, as a full grid or a list of points. Points run in parallel;
// finished points (those with a metrics.json) are never redone, so an interrupted sweep resumes; a
// failing point is recorded with its cause and the sweep goes on. DIR/summary.csv has one row per
// point. A point runs in a hidden temporary directory that is renamed to DIR/pNNNN when it ends, so
// DIR only ever holds whole points (what lets several machines share DIR).
//
// On a cluster: `--shard I/N` runs only the points with index % N == I (every shard computes the
// same plan from the same file, so the shards partition it); shards do not write summary.csv.
// `--merge` afterwards checks every point, lists the missing and failed ones (exit 1 if any) and
// writes summary.csv exactly as one machine running the whole sweep would (docs/cluster.md).
//
// SWEEP.yaml:
//   base: scara_pid.yaml               # relative to the sweep file (or `base_config:` inline map)
//   set: {experiment.duration_s: 10}   # optional, applied to every point
//   mode: grid                         # grid (default) | list
//   axes:
//     - key: scheme.gains.link1.kp     # a config key ...
//       values: [2, 5, 8]
//     - name: one_way_delay_ms         # ... or a named axis writing templated keys ({} = value)
//       values: [0, 250, 1000]
//       set: {network.m2s: "delay {}ms", network.s2m: "delay {}ms"}
//   points:                            # mode: list — explicit points, each a map axis -> value
//     - {one_way_delay_ms: 0, scheme.gains.link1.kp: 5}
#include <atomic>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "teleop/setup/experiment.hpp"

namespace teleop::runner {

/// Shard `index` of `count` (0 <= index < count): the points whose index % count == index.
struct SweepShard {
  std::size_t index = 0;
  std::size_t count = 1;
};

/// Parses "I/N" (decimal, 0 <= I < N, N <= 100000). Throws ConfigError naming --shard, the value
/// and the allowed form otherwise ("0/0", "3/2", "two/4", "1/", "-1/4").
SweepShard parse_shard(const std::string& text);

struct SweepRequest {
  std::string sweep_path;
  std::string out_dir;
  int jobs = 0;        ///< 0 = number of cores
  bool live = false;
  bool quiet = false;  ///< --quiet: no status line, no progress lines (errors still go to stderr)
  double status_every_s = 10.0;  ///< --status-every: the plain status line's period when stdout is not a TTY
  std::string bin_dir; ///< for live points
  std::optional<SweepShard> shard;  ///< run only this shard's points; no summary.csv
  bool merge = false;               ///< run nothing: check every point, write summary.csv
};

struct SweepAxis {
  std::string name;                              ///< column name in summary.csv
  std::vector<std::string> values;               ///< as text (a list or map value in YAML flow style)
  std::vector<std::pair<std::string, std::string>> templated;  ///< key -> template ("" = the key itself)
};

struct SweepPoint {
  std::size_t index = 0;
  std::string id;                                ///< p0003
  std::vector<std::string> values;               ///< per axis, as text
  std::vector<std::string> overrides;            ///< key=value
};

/// The parsed sweep: no YAML past plan_sweep (a point's config is the base draft plus its overrides).
struct SweepPlan {
  std::string base_path;                         ///< the base experiment file ("" for base_config:)
  setup::ConfigDraft base;                       ///< the base config, paths made absolute
  std::vector<std::string> common_overrides;
  std::vector<SweepAxis> axes;
  std::vector<SweepPoint> points;
};

/// Parses and validates the sweep (every point's config is validated up front: an axis naming an
/// unknown key, an empty axis or a non-numeric value for a numeric key -> ConfigError naming the axis).
SweepPlan plan_sweep(const std::string& sweep_path);

/// The ids of the points that shard `sh` runs, in plan order (a stable partition of plan.points).
std::vector<std::string> shard_point_ids(const SweepPlan& plan, const SweepShard& sh);

/// Runs the sweep (or, with req.merge, only merges it: see merge_sweep); returns 0 if every point finished (stable or not), 1 if some failed, 2 for bad input.
int run_sweep(const SweepRequest& req, std::atomic<bool>* stop = nullptr);

/// What --merge found: each planned point is done (metrics.json), failed (FAILED) or missing.
struct MergeResult {
  std::vector<std::string> done, failed, missing;
};

/// `--merge`: reads every planned point's directory in req.out_dir, writes DIR/summary.csv (as a
/// one-machine sweep does) and DIR/sweep.yaml, prints the missing and failed points. Runs nothing.
MergeResult merge_sweep(const SweepRequest& req);

}  // namespace teleop::runner
