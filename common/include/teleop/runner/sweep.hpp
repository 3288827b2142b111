#pragma once
// `teleop sweep SWEEP.yaml --out DIR [--jobs N] [--live]`: a base experiment plus axes over any
// keys, as a full grid or a list of points. Points run in parallel; finished points (those with a
// metrics.json) are never redone, so an interrupted sweep resumes; a failing point is recorded
// with its cause and the sweep goes on. DIR/summary.csv has one row per point.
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
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace teleop::runner {

struct SweepRequest {
  std::string sweep_path;
  std::string out_dir;
  int jobs = 0;        ///< 0 = number of cores
  bool live = false;
  bool quiet = false;
  std::string bin_dir; ///< for live points
};

struct SweepAxis {
  std::string name;                              ///< column name in summary.csv
  std::vector<YAML::Node> values;
  std::vector<std::pair<std::string, std::string>> templated;  ///< key -> template ("" = the key itself)
};

struct SweepPoint {
  std::size_t index = 0;
  std::string id;                                ///< p0003
  std::vector<std::string> values;               ///< per axis, as text
  std::vector<std::string> overrides;            ///< key=value
};

struct SweepPlan {
  std::string base_path;
  YAML::Node base;
  std::vector<std::string> common_overrides;
  std::vector<SweepAxis> axes;
  std::vector<SweepPoint> points;
};

/// Parses and validates the sweep (every point's config is validated up front: an axis naming an
/// unknown key, an empty axis or a non-numeric value for a numeric key -> ConfigError naming the axis).
SweepPlan plan_sweep(const std::string& sweep_path);

/// Runs the sweep; returns 0 if every point finished (stable or not), 1 if some failed, 2 for bad input.
int run_sweep(const SweepRequest& req, std::atomic<bool>* stop = nullptr);

}  // namespace teleop::runner
