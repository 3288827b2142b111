#include "teleop/dds/endpoint.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <optional>
#include <thread>

#include "dds_test_util.hpp"
#include "teleop/core/error.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"

namespace teleop::dds {
namespace {

using namespace std::chrono_literals;

// Bounded poll for a behaviour (never a timing assertion): true once pred() holds.
template <class F>
bool eventually(F pred, std::chrono::milliseconds bound = 3000ms) {
  const auto end = std::chrono::steady_clock::now() + bound;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

class EndpointTest : public ::testing::Test {
 protected:
  Participant pp{test::private_domain(), localhost_config_xml()};
  Topic<teleop_msg_State> topic{pp};
};

teleop_msg_State state_with_seq(std::uint64_t seq) {
  core::StateMsg m;
  m.hdr.seq = seq;
  m.hdr.session_id = 77;
  m.position = {0.1 * static_cast<double>(seq), 2.0, 3.0};
  m.energy_J = -1.5;
  m.flags = core::kFlagEngaged;
  return to_dds(m);
}

TEST_F(EndpointTest, WriteThenTakeRoundTrips) {
  const std::string part = test::private_partition("rt");
  Writer<teleop_msg_State> w(pp, topic, parse_qos_profile("udp"), part);
  Reader<teleop_msg_State> r(pp, topic, parse_qos_profile("udp"), part);
  ASSERT_TRUE(w.wait_matched(1, 3s));
  ASSERT_TRUE(r.wait_matched(1, 3s));
  EXPECT_EQ(w.partition(), part);

  const core::StateMsg sent = from_dds(state_with_seq(9));
  ASSERT_TRUE(w.write(to_dds(sent)));
  ASSERT_TRUE(r.wait(3s));
  teleop_msg_State got{};
  ASSERT_TRUE(r.take_latest(got));
  const core::StateMsg m = from_dds(got);
  EXPECT_EQ(m.hdr.seq, 9u);
  EXPECT_EQ(m.hdr.session_id, 77u);
  EXPECT_EQ(m.position, sent.position);
  EXPECT_EQ(m.energy_J, -1.5);
  EXPECT_EQ(m.flags, sent.flags);
  EXPECT_FALSE(r.take_latest(got));  // taken: nothing left
}

TEST_F(EndpointTest, PartitionsIsolate) {
  const std::string a = test::private_partition("a");
  const std::string b = test::private_partition("b");
  Writer<teleop_msg_State> w(pp, topic, parse_qos_profile("reliable"), a);
  Reader<teleop_msg_State> ra(pp, topic, parse_qos_profile("reliable"), a);
  Reader<teleop_msg_State> rb(pp, topic, parse_qos_profile("reliable"), b);
  ASSERT_TRUE(w.wait_matched(1, 3s));
  ASSERT_TRUE(w.write(state_with_seq(1)));
  ASSERT_TRUE(ra.wait(3s));
  std::vector<teleop_msg_State> got;
  EXPECT_EQ(ra.take_all(got), 1u);
  // The same write reached ra; rb has had every chance and must have nothing, nor a match.
  EXPECT_FALSE(rb.wait(50ms));
  EXPECT_EQ(rb.take_all(got), 0u);
  EXPECT_EQ(w.matched_count(), 1u);
  EXPECT_EQ(rb.matched_count(), 0u);
}

TEST_F(EndpointTest, ReliableKeepsDepthInOrderUdpKeepsOnlyTheLatest) {
  const std::string pr = test::private_partition("rel");
  const std::string pu = test::private_partition("udp");
  Writer<teleop_msg_State> wr(pp, topic, make_qos_profile("reliable", 20, 50, 8), pr);
  Reader<teleop_msg_State> rr(pp, topic, make_qos_profile("reliable", 20, 50, 8), pr);
  Writer<teleop_msg_State> wu(pp, topic, parse_qos_profile("udp"), pu);
  Reader<teleop_msg_State> ru(pp, topic, parse_qos_profile("udp"), pu);
  ASSERT_TRUE(wr.wait_matched(1, 3s));
  ASSERT_TRUE(wu.wait_matched(1, 3s));
  for (std::uint64_t s = 1; s <= 5; ++s) {
    ASSERT_TRUE(wr.write(state_with_seq(s)));
    ASSERT_TRUE(wu.write(state_with_seq(s)));
  }
  std::vector<teleop_msg_State> got;
  got.reserve(16);
  ASSERT_TRUE(eventually([&] {
    rr.take_all(got);
    return got.size() >= 5;
  }));
  ASSERT_EQ(got.size(), 5u);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].hdr.seq, i + 1);

  teleop_msg_State last{};
  ASSERT_TRUE(eventually([&] { return ru.take_latest(last) && last.hdr.seq == 5; }));
  EXPECT_EQ(last.hdr.seq, 5u);
}

TEST_F(EndpointTest, DeadlineMissedCountsWhenTheWriterStops) {
  const std::string part = test::private_partition("dl");
  const QosProfile q = make_qos_profile("udp", /*deadline_ms=*/20.0, /*lease_ms=*/200.0);
  Writer<teleop_msg_State> w(pp, topic, q, part);
  Reader<teleop_msg_State> r(pp, topic, q, part);
  ASSERT_TRUE(w.wait_matched(1, 3s));
  for (std::uint64_t s = 1; s <= 5; ++s) {
    ASSERT_TRUE(w.write(state_with_seq(s)));
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_TRUE(r.wait(3s));
  teleop_msg_State got{};
  ASSERT_TRUE(r.take_latest(got));
  const std::uint64_t before = r.deadline_missed_total();
  // Writer silent now: within a bounded wait (many deadline periods) the reader must count.
  EXPECT_TRUE(eventually([&] { return r.deadline_missed_total() > before; }, 500ms * 4));
  EXPECT_TRUE(eventually([&] { return w.offered_deadline_missed_total() > 0; }, 500ms * 4));
}

TEST_F(EndpointTest, LivelinessSeesTheWriterComeAndGo) {
  const std::string part = test::private_partition("lv");
  const QosProfile q = make_qos_profile("udp", 20.0, 50.0);
  Reader<teleop_msg_State> r(pp, topic, q, part);
  EXPECT_EQ(r.liveliness().alive, 0u);
  {
    Writer<teleop_msg_State> w(pp, topic, q, part);
    ASSERT_TRUE(w.wait_matched(1, 3s));
    ASSERT_TRUE(w.write(state_with_seq(1)));
    EXPECT_TRUE(eventually([&] { return r.liveliness().alive == 1; }));
    EXPECT_EQ(w.liveliness_lost_total(), 0u);
  }
  EXPECT_TRUE(eventually([&] { return r.liveliness().alive == 0; }));
  EXPECT_TRUE(eventually([&] { return r.matched_count() == 0; }));
}

TEST_F(EndpointTest, OnDataRunsTheCallbackWhichMayTakeAndWrite) {
  // The echo pattern of bench-rtt: a listener takes on one partition and answers on another.
  const std::string p_in = test::private_partition("in"), p_out = test::private_partition("out");
  const QosProfile q = parse_qos_profile("reliable");
  Writer<teleop_msg_State> w_in(pp, topic, q, p_in);
  Reader<teleop_msg_State> r_in(pp, topic, q, p_in);
  Writer<teleop_msg_State> w_out(pp, topic, q, p_out);
  Reader<teleop_msg_State> r_out(pp, topic, q, p_out);
  std::atomic<int> calls{0};
  r_in.on_data([&] {
    teleop_msg_State s{};
    if (r_in.take_latest(s)) {
      s.hdr.echo_seq = s.hdr.seq;
      (void)w_out.write(s);
    }
    calls.fetch_add(1);
  });
  ASSERT_TRUE(w_in.wait_matched(1, 3s));
  ASSERT_TRUE(w_out.wait_matched(1, 3s));
  ASSERT_TRUE(w_in.write(state_with_seq(42)));
  ASSERT_TRUE(r_out.wait(3s));
  teleop_msg_State got{};
  ASSERT_TRUE(r_out.take_latest(got));
  EXPECT_EQ(got.hdr.echo_seq, 42u);
  EXPECT_GE(calls.load(), 1);
}

TEST_F(EndpointTest, LivelinessLostWhenThePeerProcessDies) {
  // What the watchdog relies on: a peer killed without a goodbye becomes not-alive after its
  // lease, with no callback involved.
  const std::string part = test::private_partition("kill");
  Reader<teleop_msg_State> r(pp, topic, test::peer_qos(), part);
  test::Peer peer(pp.domain_id(), part);
  ASSERT_GT(peer.pid, 0);
  teleop_msg_State got{};
  ASSERT_TRUE(eventually([&] { return r.take_latest(got); }, 8000ms));  // data flows
  EXPECT_EQ(got.hdr.session_id, test::kPeerSession);
  ASSERT_TRUE(eventually([&] { return r.liveliness().alive == 1; }));
  const std::uint64_t missed_before = r.deadline_missed_total();
  peer.kill_now();
  EXPECT_TRUE(eventually([&] {
    const LivelinessCounts c = r.liveliness();
    return c.alive == 0 && c.lost_total >= 1;
  }, 5000ms));
  // The samples stopped too, so deadline periods go by empty.
  EXPECT_TRUE(eventually([&] { return r.deadline_missed_total() > missed_before; }));
}

TEST_F(EndpointTest, WaitTimesOutWithoutData) {
  Reader<teleop_msg_State> r(pp, topic, parse_qos_profile("udp"), test::private_partition("none"));
  EXPECT_FALSE(r.wait(10ms));
  EXPECT_FALSE(r.wait_matched(1, 10ms));
}

TEST_F(EndpointTest, BadProfileThrowsBeforeCreatingAnything) {
  QosProfile bad = parse_qos_profile("udp");
  bad.lease_ms = 0.0;
  EXPECT_THROW(Writer<teleop_msg_State>(pp, topic, bad, "x"), core::ParamError);
  EXPECT_THROW(Reader<teleop_msg_State>(pp, topic, bad, "x"), core::ParamError);
}

TEST_F(EndpointTest, OtherTopicsWork) {
  Topic<teleop_msg_Control> ct(pp);
  Topic<teleop_msg_NetemStats> nt(pp);
  EXPECT_EQ(ct.name(), "teleop_Control");
  const std::string part = test::private_partition("ctl");
  Writer<teleop_msg_Control> w(pp, ct, parse_qos_profile("reliable"), part);
  Reader<teleop_msg_Control> r(pp, ct, parse_qos_profile("reliable"), part);
  ASSERT_TRUE(w.wait_matched(1, 3s));
  core::ControlMsg m;
  m.seq = 3;
  m.command = core::ControlCommand::Estop;
  ASSERT_TRUE(w.write(to_dds(m)));
  ASSERT_TRUE(r.wait(3s));
  teleop_msg_Control got{};
  ASSERT_TRUE(r.take_latest(got));
  EXPECT_EQ(from_dds(got).command, core::ControlCommand::Estop);
  Writer<teleop_msg_NetemStats> wn(pp, nt, parse_qos_profile("udp"), part);
  EXPECT_GT(wn.handle(), 0);
}

}  // namespace
}  // namespace teleop::dds
