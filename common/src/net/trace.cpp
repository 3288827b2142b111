#include "teleop/net/trace.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "teleop/core/error.hpp"

namespace teleop::net {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_csv(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t c = line.find(',', pos);
    out.push_back(trim(line.substr(pos, c == std::string_view::npos ? std::string_view::npos : c - pos)));
    if (c == std::string_view::npos) break;
    pos = c + 1;
  }
  return out;
}

[[noreturn]] void fail(const std::filesystem::path& file, std::size_t line, const std::string& what) {
  throw core::ConfigError(file.string() + ":" + std::to_string(line) + ": trace: " + what);
}

}  // namespace

Trace parse_trace(std::string_view text, const std::filesystem::path& file) {
  Trace tr;
  tr.file = file;
  std::size_t line_no = 0, pos = 0;
  int delay_col = -1, lost_col = -1;
  std::size_t ncols = 0;
  bool have_header = false;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = trim(text.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    const auto cells = split_csv(line);
    if (!have_header) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (cells[i] == "delay_ms") delay_col = static_cast<int>(i);
        if (cells[i] == "lost") lost_col = static_cast<int>(i);
      }
      if (delay_col < 0) {
        fail(file, line_no, "header '" + std::string(line) + "' has no 'delay_ms' column; expected a header "
                                                            "naming delay_ms and optionally lost");
      }
      tr.has_lost = lost_col >= 0;
      ncols = cells.size();
      have_header = true;
      continue;
    }
    if (cells.size() != ncols) {
      fail(file, line_no, "'" + std::string(line) + "' has " + std::to_string(cells.size()) + " fields, header has " +
                              std::to_string(ncols));
    }
    TraceRow row;
    const std::string_view d = cells[static_cast<std::size_t>(delay_col)];
    double ms = 0.0;
    const auto [p, ec] = std::from_chars(d.data(), d.data() + d.size(), ms);
    if (ec != std::errc() || p != d.data() + d.size() || d.empty()) {
      fail(file, line_no, "delay_ms '" + std::string(d) + "' is not a number");
    }
    if (!std::isfinite(ms) || ms < 0.0 || ms > 86'400'000.0) {
      fail(file, line_no, "delay_ms " + std::string(d) + " outside the allowed range [0, 86400000] ms");
    }
    row.delay_ns = static_cast<std::int64_t>(std::llround(ms * 1e6));
    if (lost_col >= 0) {
      const std::string_view l = cells[static_cast<std::size_t>(lost_col)];
      if (l == "1" || l == "true") {
        row.lost = true;
      } else if (l == "0" || l == "false") {
        row.lost = false;
      } else {
        fail(file, line_no, "lost '" + std::string(l) + "' is not one of 0, 1, true, false");
      }
    }
    tr.rows.push_back(row);
  }
  if (!have_header) fail(file, line_no, "empty file; expected a header naming delay_ms (and optionally lost)");
  if (tr.rows.empty()) fail(file, line_no, "no data rows after the header");
  return tr;
}

Trace load_trace(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw core::ConfigError(file.string() + ": trace file cannot be opened");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_trace(ss.str(), file);
}

}  // namespace teleop::net
