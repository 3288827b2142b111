// CsvTail: only complete rows, each once, across flushes that cut a line in half; a rewritten file
// starts over.
#include "teleop/metrics/csv_tail.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "temp_dir.hpp"

namespace teleop::metrics {
namespace {

TEST(CsvTail, CompleteRowsOnceAcrossPartialFlushes) {
  teleop::test_support::TempDir d("tail");
  const std::string p = d.str("a.csv");
  CsvTail tail(p);
  std::vector<std::vector<double>> rows;
  EXPECT_FALSE(tail.poll(rows)) << "no file yet";
  { std::ofstream(p) << "t_s,x0\n0,1\n0.001,2\n0.00"; }
  EXPECT_TRUE(tail.poll(rows));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(tail.col("x0"), 1);
  EXPECT_EQ(rows[1][1], 2.0);
  { std::ofstream(p, std::ios::app) << "2,nan\n"; }
  rows.clear();
  tail.poll(rows);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_DOUBLE_EQ(rows[0][0], 0.002);
  EXPECT_TRUE(std::isnan(rows[0][1]));
  rows.clear();
  tail.poll(rows);
  EXPECT_TRUE(rows.empty()) << "nothing new";
  { std::ofstream(p) << "t_s,x0\n5,6\n"; }  // rewritten, shorter
  tail.poll(rows);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0][0], 5.0);
}

}  // namespace
}  // namespace teleop::metrics
