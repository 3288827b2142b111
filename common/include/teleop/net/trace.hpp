#pragma once
// Trace-driven delay/loss (project extension `trace FILE.csv [cycle|hold]` of the netem words).
//
// CSV, one row per packet that enters the channel's queue (a duplicate copy takes its own row):
//   - first non-comment line is a header naming the columns; `delay_ms` is required, `lost`
//     (0/1, true/false) is optional (absent = never lost); other columns (e.g. t_s) are ignored;
//   - lines that are empty or start with '#' are skipped;
//   - delay_ms is a finite number >= 0 (fractions allowed, resolution 1 ns).
// Replay: `cycle` (default) starts again at the first row after the last; `hold` repeats the
// last row forever.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace teleop::net {

enum class TraceEnd { Cycle, Hold };

struct TraceRow {
  std::int64_t delay_ns = 0;
  bool lost = false;
};

struct Trace {
  std::filesystem::path file;
  std::vector<TraceRow> rows;
  bool has_lost = false;   ///< the file has a `lost` column
};

/// Throws core::ConfigError with "FILE:LINE: ..." for a malformed line, a missing column, a
/// negative or non-finite delay, a `lost` value other than 0/1/true/false, or no data rows.
Trace load_trace(const std::filesystem::path& file);
/// Same, from text; `file` only names the source in error messages.
Trace parse_trace(std::string_view text, const std::filesystem::path& file);

/// Replay position over a Trace (the Channel owns one per active spec).
class TraceCursor {
 public:
  TraceCursor() = default;
  TraceCursor(const Trace* trace, TraceEnd end) : trace_(trace), end_(end) {}
  /// The row for the next packet. Requires a non-empty trace.
  const TraceRow& next() noexcept {
    const auto& rows = trace_->rows;
    const TraceRow& r = rows[idx_];
    if (idx_ + 1 < rows.size()) {
      ++idx_;
    } else if (end_ == TraceEnd::Cycle) {
      idx_ = 0;
    }
    return r;
  }
  bool active() const noexcept { return trace_ != nullptr; }

 private:
  const Trace* trace_ = nullptr;
  TraceEnd end_ = TraceEnd::Cycle;
  std::size_t idx_ = 0;
};

}  // namespace teleop::net
