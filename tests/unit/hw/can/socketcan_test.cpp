#include "teleop/hw/can/socketcan.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>

#include <string>

using namespace teleop::hw::can;

TEST(SocketCanErrors, DecodesBusOffPassiveAndControllerProblems) {
  Frame f;
  f.error = true;
  f.len = 8;
  f.id = CAN_ERR_BUSOFF;
  BusErrors e = decode_error_frame(f);
  EXPECT_TRUE(e.bus_off);
  EXPECT_EQ(e.text, "bus-off");

  f.id = CAN_ERR_CRTL;
  f.data[1] = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_WARNING;
  e = decode_error_frame(f);
  EXPECT_TRUE(e.error_passive);
  EXPECT_TRUE(e.error_warning);
  EXPECT_FALSE(e.bus_off);
  EXPECT_NE(e.text.find("rx error-passive"), std::string::npos) << e.text;

  f.id = CAN_ERR_CRTL | CAN_ERR_ACK;
  f.data[1] = CAN_ERR_CRTL_RX_OVERFLOW;
  e = decode_error_frame(f);
  EXPECT_TRUE(e.rx_overflow);
  EXPECT_TRUE(e.no_ack);

  f.id = CAN_ERR_RESTARTED;
  EXPECT_TRUE(decode_error_frame(f).restarted);

  Frame truncated;
  truncated.error = true;
  truncated.id = CAN_ERR_CRTL;
  truncated.len = 1;  // controller byte missing: read as 0, no out-of-range access
  truncated.data[1] = 0xFF;
  EXPECT_EQ(decode_error_frame(truncated).text, "controller: unspecified");
  EXPECT_EQ(decode_error_frame(Frame{}).text, "not an error frame");
}

TEST(SocketCanErrors, FiltersCoverTheNodesAndBroadcasts) {
  const auto f = filters_for_nodes({1, 2}, true);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0].id, 1u);
  EXPECT_EQ(f[0].mask, 0x07Fu);
  EXPECT_EQ(f[2].id, 0x000u);
  EXPECT_EQ(f[3].id, 0x080u);
  EXPECT_EQ(f[3].mask, 0x7FFu);
}

// On any kernel: a missing interface and a non-CAN interface are refused with a message naming
// the interface (a kernel without SocketCAN says so instead). The VM tests (tests/system) check
// the exact messages on a kernel with vcan.
TEST(SocketCan, RefusesMissingAndNonCanInterfaces) {
  for (const std::string name : {"nosuchcan7", "lo"}) {
    try {
      SocketCan s(name);
      FAIL() << name << " was accepted";
    } catch (const teleop::core::ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("'" + name + "'"), std::string::npos) << what;
      const bool expected = what.find("does not exist") != std::string::npos ||
                            what.find("is not a CAN interface") != std::string::npos ||
                            what.find("no SocketCAN") != std::string::npos;
      EXPECT_TRUE(expected) << what;
    }
  }
  EXPECT_THROW(SocketCan(""), teleop::core::ConfigError);
  EXPECT_THROW(SocketCan("an-interface-name-too-long"), teleop::core::ConfigError);
}
