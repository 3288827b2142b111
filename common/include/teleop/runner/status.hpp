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

class StatusLine {
 public:
  StatusLine(const std::string& run_dir, double duration_s, bool tty, std::FILE* out = stderr,
             double plain_period_s = 2.0);
  /// Reads what the logs gained; prints when due. `elapsed_s` since the run started.
  void update(double elapsed_s);
  /// Reads what the logs gained without printing (the web view's status text).
  void poll();
  /// Ends the rewritten line on a TTY.
  void finish();
  /// The line as it would be printed now (tests).
  std::string text() const;
  const NodeStatus& master() const { return m_; }
  const NodeStatus& slave() const { return s_; }

 private:
  void absorb(metrics::CsvTail& tail, NodeStatus& st);
  metrics::CsvTail mt_, st_;
  NodeStatus m_, s_;
  double duration_s_;
  bool tty_;
  std::FILE* out_;
  double period_s_;
  double last_print_s_ = -1e9;
  bool printed_ = false;
};

}  // namespace teleop::runner
