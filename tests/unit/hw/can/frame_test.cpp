#include "teleop/hw/can/frame.hpp"

#include <gtest/gtest.h>

using namespace teleop::hw::can;

TEST(CanFrame, CandumpTextRoundTrips) {
  const Frame f = make_frame(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(to_candump(f), "601#4000100000000000");
  Frame g;
  ASSERT_TRUE(parse_candump("601#4000100000000000", g));
  EXPECT_EQ(g.id, 0x601u);
  EXPECT_EQ(g.len, 8);
  EXPECT_EQ(g.data, f.data);
  ASSERT_TRUE(parse_candump("080#", g));
  EXPECT_EQ(g.id, 0x080u);
  EXPECT_EQ(g.len, 0);
  ASSERT_TRUE(parse_candump("701#R", g));
  EXPECT_TRUE(g.rtr);
  ASSERT_TRUE(parse_candump("12345678#11.22", g));
  EXPECT_TRUE(g.extended);
  EXPECT_EQ(g.len, 2);
  ASSERT_TRUE(parse_candump("20000040#0000000000000000", g));
  EXPECT_TRUE(g.error);
  EXPECT_EQ(g.id, 0x40u);
}

TEST(CanFrame, ParseRefusesMalformedText) {
  Frame g;
  EXPECT_FALSE(parse_candump("", g));
  EXPECT_FALSE(parse_candump("#00", g));
  EXPECT_FALSE(parse_candump("60#00", g));             // 2 hex digits: neither 11 nor 29 bit syntax
  EXPECT_FALSE(parse_candump("800#00", g));            // > 0x7FF with 3 digits
  EXPECT_FALSE(parse_candump("601#0", g));             // odd nibble
  EXPECT_FALSE(parse_candump("601#GG", g));
  EXPECT_FALSE(parse_candump("601#001122334455667788", g));  // 9 bytes
  EXPECT_FALSE(parse_candump("601", g));
}

TEST(CanFrame, MakeFrameKeepsAtMostEightBytes) {
  const Frame f = make_frame(0x1, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[7], 8);
}
