#include "teleop/hw/can/transport.hpp"

#include <gtest/gtest.h>

using namespace teleop::hw::can;

TEST(LoopbackBus, BroadcastsToEveryOtherEndpoint) {
  LoopbackBus bus;
  auto a = bus.endpoint(), b = bus.endpoint(), c = bus.endpoint();
  ASSERT_EQ(a->send(make_frame(0x080, {})), IoStatus::Ok);
  Frame f;
  EXPECT_EQ(a->receive(f), IoStatus::WouldBlock);  // a sender does not read its own frame
  ASSERT_EQ(b->receive(f), IoStatus::Ok);
  EXPECT_EQ(f.id, 0x080u);
  ASSERT_EQ(c->receive(f), IoStatus::Ok);
  EXPECT_EQ(b->receive(f), IoStatus::WouldBlock);
  bus.inject(make_frame(0x701, {5}));
  EXPECT_EQ(a->receive(f), IoStatus::Ok);
  EXPECT_EQ(bus.log().size(), 2u);
  bus.set_cut(true);
  a->send(make_frame(0x081, {}));
  EXPECT_EQ(b->receive(f), IoStatus::Ok);  // the injected heartbeat
  EXPECT_EQ(b->receive(f), IoStatus::WouldBlock);  // the cut frame never arrived
}

TEST(LoopbackBus, EndpointsMayOutliveTheBus) {
  std::unique_ptr<Transport> a, b;
  {
    LoopbackBus bus;
    a = bus.endpoint();
    b = bus.endpoint();
  }
  a->send(make_frame(0x1, {}));
  Frame f;
  EXPECT_EQ(b->receive(f), IoStatus::Ok);
  b.reset();
  EXPECT_EQ(a->send(make_frame(0x2, {})), IoStatus::Ok);
}
