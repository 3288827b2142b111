#include "teleop/dds/waitset.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <thread>

#include "dds_test_util.hpp"
#include "teleop/dds/config_xml.hpp"

namespace teleop::dds {
namespace {

using namespace std::chrono_literals;

TEST(WaitSet, ReportsTheReaderWithDataAndWakesOnRequest) {
  Participant pp(test::private_domain(), localhost_config_xml());
  Topic<teleop_msg_State> topic(pp);
  const QosProfile q = parse_qos_profile("udp");
  const std::string p1 = test::private_partition("m2s"), p2 = test::private_partition("s2m");
  Reader<teleop_msg_State> r1(pp, topic, q, p1);
  Reader<teleop_msg_State> r2(pp, topic, q, p2);
  Writer<teleop_msg_State> w2(pp, topic, q, p2);
  ASSERT_TRUE(w2.wait_matched(1, 3s));

  WaitSet ws(pp);
  ws.attach(r1, 1);
  ws.attach(r2, 2);
  std::array<std::intptr_t, 4> tok{};
  EXPECT_EQ(ws.wait(10ms, tok), 0u);  // nothing yet: times out

  teleop_msg_State s{};
  s.hdr.seq = 1;
  ASSERT_TRUE(w2.write(s));
  ASSERT_EQ(ws.wait(3s, tok), 1u);
  EXPECT_EQ(tok[0], 2);
  ASSERT_TRUE(r2.take_latest(s));
  EXPECT_EQ(ws.wait(10ms, tok), 0u);  // taken: the condition is off again

  std::thread waker([&] {
    std::this_thread::sleep_for(20ms);
    ws.wake();
  });
  const std::size_t n = ws.wait(5s, tok);
  waker.join();
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(tok[0], WaitSet::kWakeToken);
  EXPECT_EQ(ws.wait(10ms, tok), 0u);  // the wake was consumed
}

}  // namespace
}  // namespace teleop::dds
