#pragma once
// Follows a CSV log while its node writes it (core::CsvLogger flushes every log.flush_ms): each
// poll() returns the complete rows added since the last one. Reads the file only (never the node's
// memory or its DDS traffic), so a watcher cannot slow the control loop. Used by the terminal status
// line and the web view (live and recorded).
#include <cstdint>
#include <string>
#include <vector>

namespace teleop::metrics {

class CsvTail {
 public:
  explicit CsvTail(std::string path) : path_(std::move(path)) {}
  /// Appends the complete rows written since the last call to `rows`; false while the file does not
  /// exist or has no header yet. A row that does not parse as numbers is skipped.
  bool poll(std::vector<std::vector<double>>& rows);
  const std::vector<std::string>& columns() const { return columns_; }
  int col(const std::string& name) const;  ///< -1 when absent (or no header yet)
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::uint64_t offset_ = 0;
  std::string partial_;
  std::vector<std::string> columns_;
};

}  // namespace teleop::metrics
