#pragma once
// The part every benchmark shares: its targets, the verdict, the exit code and the final --json
// line {"bench": NAME, "project": {...}, "baseline": {...}, "ratio": {...}}.
//
// Rules (docs/benchmarks.md):
//  - a ratio is project / baseline, lower is better, and is named so ("<metric>_project_over_<baseline>");
//    it is null in the JSON unless both sides were measured (never 0 for "no baseline");
//  - a baseline that could not run (or --skip-baseline) is an error: the reason is printed and the
//    exit code is 1, --report-only or not (a ratio that was not measured cannot be explored);
//  - a missed target exits 1; a target whose value was not measured counts as missed;
//  - --report-only prints the same table and verdict but exits 0 for missed targets (exploring
//    other settings); it does not hide a baseline or project failure.
//  Exit codes: 0 every target met (or --report-only), 1 a target missed, a baseline missing or the
//  project side failed, 2 bad usage (CLI11, before any of this).
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace teleop::bench {

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

enum class Cmp { AtMost, AtLeast };

struct Target {
  std::string name;  ///< the measured figure, as named in the JSON (a ratio or a project value)
  double value = kNotMeasured;
  double limit = 0;
  Cmp cmp = Cmp::AtMost;
  bool met() const {
    if (!std::isfinite(value)) return false;
    return cmp == Cmp::AtMost ? value <= limit : value >= limit;
  }
};

/// The common flags, read by Verdict.
struct CommonFlags {
  bool json = false;
  bool report_only = false;
  bool skip_baseline = false;

  void add_to(CLI::App& app) {
    app.add_flag("--json", json, "end with one JSON line {bench, project, baseline, ratio}");
    app.add_flag("--report-only", report_only,
                 "print the figures and the targets but exit 0 when a target is missed (a missing baseline still "
                 "exits 1)");
    app.add_flag("--skip-baseline", skip_baseline,
                 "do not measure the baseline (no ratio; the bench then exits 1, as for any missing baseline)");
  }
};

class Verdict {
 public:
  Verdict(std::string bench, const CommonFlags& flags) : bench_(std::move(bench)), flags_(flags) {}

  nlohmann::json project = nlohmann::json::object();
  nlohmann::json baseline = nlohmann::json::object();
  nlohmann::json ratios = nlohmann::json::object();

  /// A baseline (named `what`) could not be measured: the bench fails (exit 1) with `reason`.
  void baseline_missing(const std::string& what, const std::string& reason) {
    errors_.push_back("baseline " + what + " not measured: " + reason);
    baseline["error"] = baseline.contains("error") ? baseline["error"].get<std::string>() + "; " + what + ": " + reason
                                                   : what + ": " + reason;
  }
  /// The project side failed (too few samples, a child that did not start...): exit 1.
  void project_failed(const std::string& reason) {
    errors_.push_back("project: " + reason);
    project["error"] = project.contains("error") ? project["error"].get<std::string>() + "; " + reason : reason;
  }

  /// Records ratio `name` = project / baseline (null unless both are finite and baseline > 0) and
  /// returns it (NaN when not measured).
  double ratio(const std::string& name, double project_value, double baseline_value) {
    double r = kNotMeasured;
    if (std::isfinite(project_value) && std::isfinite(baseline_value) && baseline_value > 0) {
      r = project_value / baseline_value;
    }
    ratios[name] = std::isfinite(r) ? nlohmann::json(r) : nlohmann::json(nullptr);
    return r;
  }

  void target(const std::string& name, double value, Cmp cmp, double limit) {
    targets_.push_back({name, value, limit, cmp});
  }

  bool targets_met() const {
    for (const auto& t : targets_) {
      if (!t.met()) return false;
    }
    return true;
  }
  bool errors() const { return !errors_.empty(); }

  /// Prints the targets, the errors and the verdict, then (with --json) the JSON line; returns the
  /// exit code.
  int finish() {
    std::printf("targets:\n");
    if (targets_.empty()) std::printf("  (none for this mode)\n");
    for (const auto& t : targets_) {
      const char* op = t.cmp == Cmp::AtMost ? "<=" : ">=";
      if (std::isfinite(t.value)) {
        std::printf("  %-44s %12.4g %s %-10.4g %s\n", t.name.c_str(), t.value, op, t.limit, t.met() ? "met" : "MISSED");
      } else {
        std::printf("  %-44s %12s %s %-10.4g MISSED (not measured)\n", t.name.c_str(), "-", op, t.limit);
      }
    }
    for (const auto& e : errors_) std::printf("error: %s\n", e.c_str());
    const bool met = targets_met();
    int rc = 0;
    if (!errors_.empty()) {
      rc = 1;
    } else if (!met && !flags_.report_only) {
      rc = 1;
    }
    std::printf("verdict: %s%s\n",
                !errors_.empty() ? "FAILED (see the errors above)"
                : met            ? "all targets met"
                                 : "target(s) MISSED",
                flags_.report_only && errors_.empty() && !met ? " (--report-only: exit 0)" : "");
    std::fflush(stdout);
    if (flags_.json) {
      nlohmann::json tj = nlohmann::json::array();
      for (const auto& t : targets_) {
        tj.push_back({{"name", t.name},
                      {"value", std::isfinite(t.value) ? nlohmann::json(t.value) : nlohmann::json(nullptr)},
                      {t.cmp == Cmp::AtMost ? "at_most" : "at_least", t.limit},
                      {"met", t.met()}});
      }
      project["targets"] = tj;
      project["verdict"] = !errors_.empty() ? "failed" : met ? "met" : "missed";
      const nlohmann::json j{{"bench", bench_}, {"project", project}, {"baseline", baseline}, {"ratio", ratios}};
      std::cout << j.dump() << std::endl;
    }
    return rc;
  }

 private:
  std::string bench_;
  CommonFlags flags_;
  std::vector<Target> targets_;
  std::vector<std::string> errors_;
};

}  // namespace teleop::bench
