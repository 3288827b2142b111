#include "teleop/net/inline_link.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "teleop/core/time.hpp"

namespace teleop::net::inline_link_test {  // this file's helpers: unity builds batch test files
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::size_t kBytes = kStateWireBytes;

InlineLink make(const std::string& words, std::uint64_t seed = 7) {
  return InlineLink(Schedule::constant(parse_netem(words)), seed, 0, kBytes);
}

core::StateMsg sample(std::uint64_t seq, std::int64_t stamp_ns) {
  core::StateMsg m{};
  m.hdr.seq = seq;
  m.hdr.t_mono_ns = stamp_ns;
  return m;
}

TEST(InlineLink, DelayCountsFromTheSenderStampOnThisClock) {
  InlineLink l = make("delay 10ms");
  l.arrive(sample(1, 1000 * kMs), 1000 * kMs + 60'000);  // a 60 us hop: absorbed
  EXPECT_EQ(l.next_release_ns(), 1010 * kMs);
  std::vector<core::StateMsg> out;
  EXPECT_EQ(l.take_due(1010 * kMs - 1, out), 0U);
  ASSERT_EQ(l.take_due(1010 * kMs, out), 1U);
  EXPECT_EQ(out[0].hdr.seq, 1U);
  EXPECT_EQ(l.stats().stamp_anchored, 1U);
  EXPECT_EQ(l.stats().released, 1U);
}

TEST(InlineLink, AStampFromAnotherClockCountsFromTheArrival) {
  InlineLink l = make("delay 10ms");
  l.arrive(sample(1, 5000 * kMs), 1000 * kMs);            // in the future: another host
  l.arrive(sample(2, 1 * kMs), 20'000 * kMs);             // 20 s old: another host
  std::vector<core::StateMsg> out;
  EXPECT_EQ(l.next_release_ns(), 1010 * kMs);
  EXPECT_EQ(l.take_due(1010 * kMs, out), 1U);
  EXPECT_EQ(l.next_release_ns(), 20'010 * kMs);
  EXPECT_EQ(l.stats().stamp_anchored, 0U);
}

TEST(InlineLink, ZeroDelayIsDueAtOnce) {
  InlineLink l = make("delay 0ms");
  l.arrive(sample(1, 100 * kMs), 100 * kMs + 50'000);
  std::vector<core::StateMsg> out;
  EXPECT_EQ(l.take_due(100 * kMs + 50'000, out), 1U);
}

TEST(InlineLink, SameFatesAndReleasesAsAChannelWithTheSameSeed) {
  // The inline mode must realise what the virtual runner and the relay realise for a direction.
  const std::string words = "delay 20ms 5ms loss 10% duplicate 2%";
  InlineLink l = make(words, 42);
  Channel c(Schedule::constant(parse_netem(words)), 42, 0);
  DelayLine<std::uint64_t> expected;
  for (std::uint64_t i = 1; i <= 5000; ++i) {
    const std::int64_t t = static_cast<std::int64_t>(i) * kMs;
    l.arrive(sample(i, t), t + 30'000);
    const Decision d = c.on_send(t, kBytes);
    for (const std::int64_t r : d.releases()) expected.push(r, i);
  }
  std::vector<core::StateMsg> out;
  l.take_due(std::numeric_limits<std::int64_t>::max() - 1, out);
  ASSERT_EQ(out.size(), expected.size());
  for (const auto& m : out) {
    std::uint64_t seq = 0;
    ASSERT_TRUE(expected.pop_due(std::numeric_limits<std::int64_t>::max() - 1, seq));
    EXPECT_EQ(m.hdr.seq, seq);
  }
  const InlineStats st = l.stats();
  EXPECT_EQ(st.channel.sent, 5000U);
  EXPECT_EQ(st.channel.dropped, c.stats().dropped);
  EXPECT_GT(st.channel.dropped, 400U);  // 10 % of 5000, loosely
  EXPECT_LT(st.channel.dropped, 600U);
}

TEST(InlineLink, AnOvertakenStampCountsFromTheLastOne) {
  InlineLink l = make("delay 1ms");
  l.arrive(sample(2, 200 * kMs), 200 * kMs);
  l.arrive(sample(1, 150 * kMs), 200 * kMs);  // older stamp: the channel's send times never go back
  std::vector<core::StateMsg> out;
  EXPECT_EQ(l.take_due(201 * kMs, out), 2U);
}

TEST(InlineLink, WaitDueWakesForACopyThatBecomesDueAndTimesOutWithout) {
  InlineLink l = make("delay 2ms");
  const std::int64_t t0 = core::mono_ns();
  EXPECT_FALSE(l.wait_due(t0 + 3 * kMs, 100'000));  // nothing held: the deadline
  EXPECT_GE(core::mono_ns(), t0 + 3 * kMs);
  const std::int64_t t1 = core::mono_ns();
  std::thread producer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    l.arrive(sample(1, core::mono_ns()), core::mono_ns());
  });
  EXPECT_TRUE(l.wait_due(t1 + 5000 * kMs, 100'000));
  producer.join();
  std::vector<core::StateMsg> out;
  const std::int64_t woke = core::mono_ns();
  ASSERT_EQ(l.take_due(woke, out), 1U);
  EXPECT_GE(woke, out[0].hdr.t_mono_ns + 2 * kMs);  // not before its release
  EXPECT_LT(woke, t1 + 4000 * kMs);                 // woken by the arrival, not by the deadline
}

}  // namespace
}  // namespace teleop::net::inline_link_test
