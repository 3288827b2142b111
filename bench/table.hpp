#pragma once
// The benches' per-pass tables: a label column, then fixed-width numeric columns, one header line
// and one line per row. NaN (a figure that was not measured) prints as "-", not "nan".
//
//   const tb::Table t("path", -22, {{"n", 8, 0}, {"rtt_p50_us", 10}, {"rtt_p99_us", 10}});
//   t.header();
//   t.row("relay (delay 0ms)", {n, p50, p99});
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace teleop::bench {

struct Column {
  std::string name;
  int width = 10;
  int decimals = 1;  ///< 0 for counts
};

class Table {
 public:
  /// `label_width` < 0: the label is left-aligned in -label_width characters, > 0: right-aligned.
  Table(std::string label, int label_width, std::vector<Column> columns)
      : label_(std::move(label)), label_width_(label_width), columns_(std::move(columns)) {}

  void header() const {
    std::printf("%*s", label_width_, label_.c_str());
    for (const auto& c : columns_) std::printf(" %*s", c.width, c.name.c_str());
    std::printf("\n");
  }

  /// One line: `values` fill the first columns in order (fewer values than columns: the line ends
  /// there, e.g. a row without the optional last columns).
  void row(const std::string& label, std::initializer_list<double> values) const {
    std::printf("%*s", label_width_, label.c_str());
    std::size_t i = 0;
    for (const double x : values) {
      if (i >= columns_.size()) break;
      const Column& c = columns_[i++];
      if (std::isfinite(x)) {
        std::printf(" %*.*f", c.width, c.decimals, x);
      } else {
        std::printf(" %*s", c.width, "-");
      }
    }
    std::printf("\n");
  }

 private:
  std::string label_;
  int label_width_;
  std::vector<Column> columns_;
};

}  // namespace teleop::bench
