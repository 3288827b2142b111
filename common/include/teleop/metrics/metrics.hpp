#pragma once
// metrics.json of a run (docs/architecture.md, Contracts), computed from the per-node CSV logs and summaries the
// run wrote, the same way for live and virtual runs.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "teleop/setup/experiment.hpp"

namespace teleop::metrics {

/// A numeric CSV as written by core::CsvLogger: header + rows. Throws ConfigError naming the file
/// and line for a malformed file; a truncated last line (crash) is ignored.
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  int col(const std::string& name) const;  ///< -1 when absent
};
CsvTable read_csv(const std::string& path);

/// Stability classification (docs/sweeps.md, "Stability"):
/// unstable if any logged position/force is non-finite, if |position| exceeds the setup's
/// divergence bound, if the master swings beyond kAmplification x the operator's reference (a limit
/// cycle), or if the tracking error keeps growing: the max error in the last quarter of the run
/// exceeds 2x the max in the second quarter plus an absolute floor (5 % of the motion
/// amplitude). For schemes that track channel energy, a channel that generated energy beyond a
/// tolerance is reported too (energy.channel_J < -tol).
struct StabilityInput {
  std::vector<double> t_s;
  std::vector<double> error_norm;
  double max_abs_position = 0;
  bool non_finite = false;
  double motion_amplitude = 0;
  double divergence_bound = 1e3;
  /// Limit cycles the drive limits cap early (so the error never "grows"): max |operator
  /// reference| over the run and max |master position| over its second half, both in master
  /// units. The run is unstable when the master swings beyond kAmplification x the reference.
  /// reference_amplitude <= 0: not judged (no reference logged, or the operator stands still).
  double reference_amplitude = 0;
  double master_late_amplitude = 0;
  /// The same for the slave, in master units (slave position / slave_per_master): a slave swinging
  /// beyond kAmplification x the operator's reference is a limit cycle on the slave side.
  double slave_late_amplitude = 0;
  /// Contact tasks: contact breaks after the first contact, the final release not counted
  /// (bounces); < 0 = not a contact task. kMaxBounces or more is a limit cycle on the slave side.
  int contact_bounces = -1;
};
inline constexpr double kAmplification = 3.0;
inline constexpr int kMaxBounces = 3;
struct StabilityVerdict {
  bool stable = true;
  std::string reason;
  std::string side = "none";  ///< master | slave | both | none (which node the rule saw)
  std::string rule = "bounded";  ///< non_finite | divergence | limit_cycle | contact_bounce | growth | energy | not_engaged | bounded | too_short
};
StabilityVerdict classify_stability(const StabilityInput& in);

/// Reads DIR/{master,slave}.csv, DIR/{master,slave}.json and DIR/netem.json (when present) and
/// returns the metrics object. `is_virtual` is recorded as given.
nlohmann::json compute_metrics(const std::string& dir, const setup::ExperimentConfig& cfg, bool is_virtual);

}  // namespace teleop::metrics
