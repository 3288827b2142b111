#pragma once
// `teleop report DIR...`: PNG plots and report.md for a run or a sweep directory, drawn by
// tools/teleop_report.py (matplotlib), which the build copies next to the binaries. Several run
// directories: compare.png, compare.md and compare.csv (side by side). A master directory and a
// slave directory from two machines (each node's own --out): merged into one run directory with
// the full metrics.json, then drawn.
#include <string>
#include <vector>

namespace teleop::metrics {

/// Runs the plotting script; returns its exit code (0 ok, 1 malformed input, 2 bad directory).
int make_report(const std::string& dir, const std::string& bin_dir = {});

/// `teleop report DIR... [--out OUT]`. Throws core::ConfigError (exit 2) for a missing directory.
int make_report(const std::vector<std::string>& dirs, const std::string& out, const std::string& bin_dir = {});

/// True when `a` holds only a master's files (master.csv, no slave.csv) and `b` only a slave's,
/// or the other way round: the two-machine case.
bool is_node_pair(const std::string& a, const std::string& b);

/// Copies the node files of the pair into `out` (made; default: "<master dir>-with-<slave dir>"
/// beside the master dir), computes metrics.json from them with the master's config.yaml (or the
/// slave's) and prints the summary. Returns the run directory written.
std::string merge_node_pair(const std::string& a, const std::string& b, const std::string& out, bool quiet = false);

}  // namespace teleop::metrics
