#include "teleop/core/ring_buffer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <thread>
#include <vector>

using teleop::core::ParamError;
using teleop::core::SpscRing;
using teleop::core::SpscRowRing;

TEST(SpscRing, ZeroCapacityIsRejectedByKey) {
  try {
    SpscRing<int> r(0);
    FAIL() << "expected ParamError";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "capacity");
  }
}

TEST(SpscRing, HoldsExactlyCapacityAndIsFifo) {
  SpscRing<int> r(3);
  EXPECT_EQ(r.capacity(), 3u);
  EXPECT_TRUE(r.empty());
  EXPECT_TRUE(r.try_push(1));
  EXPECT_TRUE(r.try_push(2));
  EXPECT_TRUE(r.try_push(3));
  EXPECT_FALSE(r.try_push(4));  // full: refused, nothing overwritten
  EXPECT_EQ(r.size(), 3u);
  int v = 0;
  ASSERT_TRUE(r.try_pop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(r.try_push(5));
  for (int want : {2, 3, 5}) {
    ASSERT_TRUE(r.try_pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(r.try_pop(v));
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint64_t> r(5);
  std::uint64_t next_in = 0, next_out = 0;
  for (int round = 0; round < 1000; ++round) {
    const int n = 1 + round % 5;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(r.try_push(next_in++));
    for (int i = 0; i < n; ++i) {
      std::uint64_t v = 0;
      ASSERT_TRUE(r.try_pop(v));
      ASSERT_EQ(v, next_out++);
    }
  }
  EXPECT_TRUE(r.empty());
}

TEST(SpscRing, TwoThreadsDeliverEveryElementOnceInOrder) {
  constexpr std::uint64_t kN = 300000;
  SpscRing<std::uint64_t> r(64);  // small, so the ring is full and empty many times
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      while (!r.try_push(i)) std::this_thread::yield();
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t mismatches = 0;
  while (expected < kN) {
    std::uint64_t v = 0;
    if (r.try_pop(v)) {
      if (v != expected) ++mismatches;
      expected = v + 1;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_EQ(mismatches, 0u);
  EXPECT_TRUE(r.empty());
}

TEST(SpscRowRing, RejectsWrongWidthAndZeroSizes) {
  EXPECT_THROW(SpscRowRing<double>(0, 3), ParamError);
  EXPECT_THROW(SpscRowRing<double>(4, 0), ParamError);
  SpscRowRing<double> r(2, 3);
  const std::array<double, 2> short_row{1, 2};
  EXPECT_FALSE(r.try_push(short_row));
  EXPECT_TRUE(r.front().empty());
}

TEST(SpscRowRing, RowsArriveIntactAcrossThreads) {
  constexpr std::uint64_t kN = 200000;
  SpscRowRing<double> r(16, 3);
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      const double x = static_cast<double>(i);
      const std::array<double, 3> row{x, 2 * x, -x};
      while (!r.try_push(row)) std::this_thread::yield();
    }
  });
  std::uint64_t got = 0, bad = 0;
  while (got < kN) {
    const auto row = r.front();
    if (row.empty()) {
      std::this_thread::yield();
      continue;
    }
    const double x = static_cast<double>(got);
    if (row.size() != 3 || row[0] != x || row[1] != 2 * x || row[2] != -x) ++bad;
    r.pop();
    ++got;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(r.size(), 0u);
}
