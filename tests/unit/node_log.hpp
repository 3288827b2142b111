#pragma once
// A node's CSV log as the runners write it (header = node::Node::columns(), one row a cycle), for
// the tests that feed hand-made run directories to metrics/: rows filled by column name.
#include <cstddef>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "teleop/node/node.hpp"

namespace teleop::test_support {

/// set(column, value): one cell of the row being written (columns not set stay 0).
using CellSetter = std::function<void(const std::string&, double)>;

/// Writes `rows` rows to `path`; fill(k, set) sets row k's cells. Round-trip exact (17 digits).
inline void write_node_log(const std::string& path, int rows, const std::function<void(int, const CellSetter&)>& fill) {
  const auto& cols = node::Node::columns();
  std::ofstream f(path);
  f.precision(17);
  for (std::size_t i = 0; i < cols.size(); ++i) f << (i ? "," : "") << cols[i];
  f << "\n";
  std::vector<double> r(cols.size());
  const CellSetter set = [&](const std::string& c, double v) {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (cols[i] == c) r[i] = v;
    }
  };
  for (int k = 0; k < rows; ++k) {
    r.assign(cols.size(), 0.0);
    fill(k, set);
    for (std::size_t i = 0; i < r.size(); ++i) f << (i ? "," : "") << r[i];
    f << "\n";
  }
}

}  // namespace teleop::test_support
