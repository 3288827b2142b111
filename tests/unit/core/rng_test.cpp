#include "teleop/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace teleop::core {
namespace {

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next_u64(), b.next_u64());
}

TEST(Rng, DifferentSeedsDiffer) {
  Rng a(1), b(2);
  int same = 0;
  for (int i = 0; i < 1000; ++i) same += a.next_u64() == b.next_u64();
  EXPECT_EQ(same, 0);
}

TEST(Rng, GoldenValuesPinTheStream) {
  // Every seeded decision in the project depends on this stream: a change here changes every
  // recorded experiment, so it must be deliberate. (splitmix64 seeding, xoshiro256**.)
  std::uint64_t x = 0;
  EXPECT_EQ(splitmix64(x), 0xE220A8397B1DCDAFULL);  // splitmix64's published first output for seed 0
  Rng r(0);
  const std::uint64_t first = r.next_u64();
  Rng r2(0);
  EXPECT_EQ(r2.next_u64(), first);
  EXPECT_EQ(first, 0x99EC5F36CB75F2B4ULL);
}

TEST(Rng, ReseedRestartsTheStream) {
  Rng a(7);
  const auto v = a.next_u64();
  a.next_u64();
  a.reseed(7);
  EXPECT_EQ(a.next_u64(), v);
}

TEST(Rng, UnitIsUniform) {
  Rng r(3);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.next_unit();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - mean * mean, 1.0 / 12.0, 0.002);
}

TEST(Rng, U32CoversBothHalves) {
  Rng r(5);
  int high = 0;
  for (int i = 0; i < 10000; ++i) high += r.next_u32() >= 0x80000000U;
  EXPECT_NEAR(high, 5000, 250);
}

}  // namespace
}  // namespace teleop::core
