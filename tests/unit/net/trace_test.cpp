#include "teleop/net/trace.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "teleop/core/error.hpp"
#include "test_util.hpp"

namespace teleop::net {
namespace {

using ::testing::HasSubstr;

TEST(Trace, ParsesHeaderRowsAndComments) {
  const auto t = parse_trace("# recorded\nt_s,delay_ms,lost\n0.0, 10, 0\n0.001,12.5,1\n\n0.002,0,false\n", "x.csv");
  ASSERT_EQ(t.rows.size(), 3U);
  EXPECT_TRUE(t.has_lost);
  EXPECT_EQ(t.rows[0].delay_ns, 10'000'000);
  EXPECT_EQ(t.rows[1].delay_ns, 12'500'000);
  EXPECT_TRUE(t.rows[1].lost);
  EXPECT_FALSE(t.rows[2].lost);
}

TEST(Trace, LostColumnIsOptional) {
  const auto t = parse_trace("delay_ms\n1\n2\n", "x.csv");
  EXPECT_FALSE(t.has_lost);
  EXPECT_EQ(t.rows.size(), 2U);
}

TEST(Trace, CursorCyclesOrHolds) {
  const auto t = parse_trace("delay_ms\n1\n2\n3\n", "x.csv");
  TraceCursor cyc(&t, TraceEnd::Cycle), hold(&t, TraceEnd::Hold);
  std::vector<std::int64_t> c, h;
  for (int i = 0; i < 7; ++i) {
    c.push_back(cyc.next().delay_ns / 1'000'000);
    h.push_back(hold.next().delay_ns / 1'000'000);
  }
  EXPECT_EQ(c, (std::vector<std::int64_t>{1, 2, 3, 1, 2, 3, 1}));
  EXPECT_EQ(h, (std::vector<std::int64_t>{1, 2, 3, 3, 3, 3, 3}));
}

void expect_error(const std::string& text, const std::string& where, const std::string& what) {
  try {
    parse_trace(text, "/data/link.csv");
    ADD_FAILURE() << "no throw for: " << text;
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/data/link.csv:" + where)) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what)) << e.what();
  }
}

TEST(Trace, BadInputNamesFileAndLine) {
  expect_error("t_s,lost\n0,1\n", "1:", "delay_ms");
  expect_error("delay_ms,lost\n1,0\n2,0\nabc,0\n", "4:", "abc");
  expect_error("delay_ms\n1\n-5\n", "3:", "-5");
  expect_error("delay_ms,lost\n1,2\n", "2:", "lost '2'");
  expect_error("delay_ms,lost\n1\n", "2:", "fields");
  expect_error("delay_ms\n", "1:", "no data rows");
  expect_error("", "0:", "empty");
  expect_error("delay_ms\nnan\n", "2:", "nan");
}

TEST(Trace, MissingFileNamesIt) {
  try {
    load_trace("/nonexistent/dir/x.csv");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/dir/x.csv"));
  }
}

TEST(Trace, LoadsFromFile) {
  const test_support::TempDir scratch("net");
  const auto p = testing::write_file(scratch.path / "t.csv", "delay_ms,lost\n5,0\n6,1\n");
  const auto t = load_trace(p);
  EXPECT_EQ(t.rows.size(), 2U);
  EXPECT_EQ(t.file, p);
}

}  // namespace
}  // namespace teleop::net
