#pragma once
// The terminal status line of a live run: time, each node's state, RTT p50 (last 0.5 s), the share
// of sequence numbers the receivers never saw ("seq gaps": lost, or superseded within one cycle),
// and faults so far (entries into safe/fault). Read from the CSV logs as they are flushed, so it
// cannot slow the loops. On a TTY one line rewritten in place; otherwise a plain line every
// `plain_period_s`.
#include <cstdio>
#include <string>
#include <vector>

#include "teleop/metrics/csv_tail.hpp"

namespace teleop::runner {

struct NodeStatus {
  double t_s = 0;
  int state = -1;
  std::uint64_t faults = 0;
  double seq_first = -1, seq_last = -1;
  std::uint64_t seq_seen = 0;         ///< distinct remote sequence numbers acted on
  std::vector<double> rtt_ms;         ///< last values, newest at the back
};

/// Where add_rows finds its inputs in a row (-1 = absent).
struct RowColumns {
  int t_s = -1, state = -1, rtt_ms = -1, r_seq = -1;
};

class StatusLine {
 public:
  StatusLine(const std::string& run_dir, double duration_s, bool tty, std::FILE* out = stderr,
             double plain_period_s = 2.0);
  /// Reads what the logs gained; prints when due. `elapsed_s` since the run started.
  void update(double elapsed_s);
  /// Reads what the logs gained without printing (the web view's status text).
  void poll();
  /// Rows from elsewhere (the view's DDS feed) instead of the logs.
  void add_rows(bool master, const std::vector<std::vector<double>>& rows, const RowColumns& cols);
  /// Ends the rewritten line on a TTY.
  void finish();
  /// The line as it would be printed now (tests).
  std::string text() const;
  const NodeStatus& master() const { return m_; }
  const NodeStatus& slave() const { return s_; }

 private:
  void absorb(metrics::CsvTail& tail, NodeStatus& st);
  static void add_rows(NodeStatus& st, const std::vector<std::vector<double>>& rows, const RowColumns& cols);
  metrics::CsvTail mt_, st_;
  NodeStatus m_, s_;
  double duration_s_;
  bool tty_;
  std::FILE* out_;
  double period_s_;
  double last_print_s_ = -1e9;
  bool printed_ = false;
};

/// The status line of `teleop sweep`: points done/total, running, failed, elapsed time and ETA
/// (elapsed / points finished x points left, so parallel workers are accounted for). On a TTY one
/// line rewritten in place every 0.25 s; otherwise a plain "[sweep] ..." line every
/// `plain_period_s` (--status-every); `teleop sweep --quiet` creates none.
struct SweepCounts {
  std::size_t done = 0;     ///< finished in this invocation (ok or failed)
  std::size_t running = 0;
  std::size_t failed = 0;
};

class SweepStatus {
 public:
  /// `planned` points of this sweep (or shard), `already` finished before, `to_run` now.
  SweepStatus(std::size_t planned, std::size_t already, std::size_t to_run, bool tty, std::FILE* out = stdout,
              double plain_period_s = 10.0);
  /// Prints when due (or now, with `force`).
  void update(double elapsed_s, const SweepCounts& c, bool force = false);
  /// Ends the rewritten line on a TTY.
  void finish();
  std::string text(double elapsed_s, const SweepCounts& c) const;

 private:
  std::size_t planned_, already_, to_run_;
  bool tty_;
  std::FILE* out_;
  double period_s_;
  double last_print_s_ = -1e9;
  bool printed_ = false;
};

/// "mm:ss" or "h:mm:ss"; "--:--" for a negative or non-finite time.
std::string hms(double s);

}  // namespace teleop::runner
