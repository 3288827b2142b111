#pragma once
// `teleop report DIR`: PNG plots and report.md for a run or a sweep directory, drawn by
// tools/teleop_report.py (matplotlib), which the build copies next to the binaries.
#include <string>

namespace teleop::metrics {

/// Runs the plotting script; returns its exit code (0 ok, 1 malformed input, 2 bad directory).
int make_report(const std::string& dir, const std::string& bin_dir = {});

}  // namespace teleop::metrics
