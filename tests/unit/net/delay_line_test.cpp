#include "teleop/net/delay_line.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <string>

#include "teleop/net/rng.hpp"

namespace teleop::net {
namespace {

TEST(DelayLine, EmptyHasNoDueItem) {
  DelayLine<int> dl;
  int v = 0;
  EXPECT_FALSE(dl.pop_due(1'000'000, v));
  EXPECT_EQ(dl.next_release_ns(), std::numeric_limits<std::int64_t>::max());
  EXPECT_TRUE(dl.empty());
}

TEST(DelayLine, ReleasesInTimeOrderOnlyWhenDue) {
  DelayLine<std::string> dl;
  dl.push(300, "c");
  dl.push(100, "a");
  dl.push(200, "b");
  EXPECT_EQ(dl.size(), 3U);
  EXPECT_EQ(dl.next_release_ns(), 100);
  std::string s;
  EXPECT_FALSE(dl.pop_due(99, s));
  ASSERT_TRUE(dl.pop_due(100, s));
  EXPECT_EQ(s, "a");
  ASSERT_TRUE(dl.pop_due(1000, s));
  EXPECT_EQ(s, "b");
  ASSERT_TRUE(dl.pop_due(1000, s));
  EXPECT_EQ(s, "c");
  EXPECT_FALSE(dl.pop_due(1000, s));
}

TEST(DelayLine, EqualTimesComeOutInPushOrder) {
  DelayLine<int> dl;
  Rng r(9);
  // Many equal times interleaved with others: a plain heap would scramble equal keys.
  for (int i = 0; i < 1000; ++i) dl.push(static_cast<std::int64_t>(r.next_u32() % 4) * 10, i);
  std::int64_t last_t = -1;
  int last_i[4] = {-1, -1, -1, -1};
  int v = 0;
  while (dl.next_release_ns() != std::numeric_limits<std::int64_t>::max()) {
    const std::int64_t t = dl.next_release_ns();
    ASSERT_TRUE(dl.pop_due(t, v));
    ASSERT_GE(t, last_t);
    ASSERT_GT(v, last_i[t / 10]);
    last_i[t / 10] = v;
    last_t = t;
  }
}

TEST(DelayLine, MoveOnlyItems) {
  DelayLine<std::unique_ptr<int>> dl;
  dl.push(5, std::make_unique<int>(7));
  std::unique_ptr<int> out;
  ASSERT_TRUE(dl.pop_due(5, out));
  EXPECT_EQ(*out, 7);
}

}  // namespace
}  // namespace teleop::net
