#include "teleop/metrics/csv_tail.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <string_view>

namespace teleop::metrics {

int CsvTail::col(const std::string& name) const {
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (columns_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

bool CsvTail::poll(std::vector<std::vector<double>>& rows) {
  std::ifstream in(path_, std::ios::binary);
  if (!in) return false;
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::uint64_t>(std::max<std::streamoff>(in.tellg(), 0));
  if (size < offset_) {  // rewritten (a new run into the same directory): start over
    offset_ = 0;
    partial_.clear();
    columns_.clear();
  }
  if (size > offset_) {
    in.seekg(static_cast<std::streamoff>(offset_));
    std::string chunk(size - offset_, '\0');
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    chunk.resize(static_cast<std::size_t>(in.gcount()));
    offset_ += chunk.size();
    partial_ += chunk;
  }
  std::size_t start = 0;
  for (;;) {
    const std::size_t nl = partial_.find('\n', start);
    if (nl == std::string::npos) break;
    std::string_view line(partial_.data() + start, nl - start);
    start = nl + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (columns_.empty()) {
      for (std::size_t s0 = 0;;) {
        const std::size_t c = line.find(',', s0);
        columns_.emplace_back(line.substr(s0, c == std::string_view::npos ? std::string_view::npos : c - s0));
        if (c == std::string_view::npos) break;
        s0 = c + 1;
      }
      continue;
    }
    std::vector<double> row;
    row.reserve(columns_.size());
    bool ok = true;
    for (std::size_t s0 = 0;;) {
      const std::size_t c = line.find(',', s0);
      const std::string_view cell = line.substr(s0, c == std::string_view::npos ? std::string_view::npos : c - s0);
      double v = NAN;
      if (cell != "nan" && cell != "-nan") {
        const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
        if (r.ec != std::errc() || r.ptr != cell.data() + cell.size()) {
          if (cell == "inf" || cell == "-inf") {
            v = cell[0] == '-' ? -INFINITY : INFINITY;
          } else {
            ok = false;
          }
        }
      }
      row.push_back(v);
      if (c == std::string_view::npos) break;
      s0 = c + 1;
    }
    if (ok && row.size() == columns_.size()) rows.push_back(std::move(row));
  }
  partial_.erase(0, start);
  return !columns_.empty();
}

}  // namespace teleop::metrics
