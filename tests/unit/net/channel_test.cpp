#include "teleop/net/channel.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/net/delay_line.hpp"
#include "test_util.hpp"

namespace teleop::net {
namespace {

using ::testing::HasSubstr;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = kMs;  // a 1 kHz stream

Channel make(const std::string& words, std::uint64_t seed = 1) { return Channel(parse_netem(words), seed); }

struct Moments {
  double mean = 0, stddev = 0;
  std::int64_t min = 0, max = 0;
};
/// Statistics of (release - send) over n sends of one copy each.
Moments delay_moments(Channel& ch, int n) {
  double sum = 0, sum2 = 0;
  Moments m{0, 0, std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min()};
  for (int i = 0; i < n; ++i) {
    const std::int64_t t = i * kPeriod;
    const Decision d = ch.on_send(t, 100);
    const double x = static_cast<double>(d.release_ns[0] - t);
    sum += x;
    sum2 += x * x;
    m.min = std::min<std::int64_t>(m.min, d.release_ns[0] - t);
    m.max = std::max<std::int64_t>(m.max, d.release_ns[0] - t);
  }
  m.mean = sum / n;
  m.stddev = std::sqrt(std::max(0.0, sum2 / n - m.mean * m.mean));
  return m;
}

double realized_loss(Channel& ch, int n) {
  for (int i = 0; i < n; ++i) ch.on_send(i * kPeriod, 100);
  return ch.stats().loss_fraction();
}

TEST(Channel, PassthroughDeliversAtOnce) {
  Channel ch(NetemSpec{}, 1);
  for (int i = 0; i < 100; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 64);
    ASSERT_EQ(d.copies, 1);
    EXPECT_EQ(d.release_ns[0], i * kPeriod);
  }
  EXPECT_EQ(ch.stats().sent, 100U);
  EXPECT_EQ(ch.stats().delivered, 100U);
  EXPECT_EQ(ch.stats().dropped, 0U);
}

TEST(Channel, ConstantDelay) {
  auto ch = make("delay 1000ms");
  for (int i = 0; i < 2000; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 64);
    ASSERT_EQ(d.copies, 1);
    ASSERT_EQ(d.release_ns[0], i * kPeriod + 1000 * kMs);
  }
}

TEST(Channel, BernoulliLossMatchesProbability) {
  for (const double p : {0.01, 0.10, 0.5}) {
    auto ch = make("loss " + std::to_string(p * 100) + "%", 11);
    const double loss = realized_loss(ch, 1'000'000);
    EXPECT_NEAR(loss, p, 0.05 * p) << p;
  }
  auto all = make("loss 100%");
  EXPECT_EQ(realized_loss(all, 1000), 1.0);
  auto none = make("loss 0%");
  EXPECT_EQ(realized_loss(none, 1000), 0.0);
}

TEST(Channel, CorrelatedLossClusters) {
  // get_crandom(): the draw leans on the previous one, so losses follow losses more often.
  auto ch = make("loss 20% 75%", 3);
  int losses = 0, pairs = 0;
  bool prev = false;
  const int n = 200'000;
  for (int i = 0; i < n; ++i) {
    const bool lost = ch.on_send(i * kPeriod, 10).lost();
    losses += lost;
    pairs += lost && prev;
    prev = lost;
  }
  const double p = static_cast<double>(losses) / n;
  const double p_after_loss = static_cast<double>(pairs) / losses;
  EXPECT_GT(p_after_loss, 2.0 * p);
  // The kernel's correlated draw is not uniform any more: far fewer losses than nominal
  // (docs/netem.md); this pins that fidelity, it is not a feature.
  EXPECT_LT(p, 0.02);
}

TEST(Channel, GilbertElliottStationaryLoss) {
  // netem's gemodel P R 1-H 1-K: Good->Bad with p, Bad->Good with r; loss 1-k in Good, 1-h in Bad.
  // A packet is judged in the state it found, so the loss rate is the stationary mixture
  //   pi_B = p / (p + r),  loss = (1 - pi_B)(1 - k) + pi_B (1 - h).
  struct Case {
    const char* words;
    double p, r, one_minus_h, one_minus_k;
  };
  for (const Case& c : {Case{"loss gemodel 1% 10% 80% 0.5%", 0.01, 0.10, 0.80, 0.005},
                        Case{"loss gemodel 2%", 0.02, 0.98, 1.0, 0.0},        // Bernoulli-like (r = 1-p)
                        Case{"loss gemodel 1% 30%", 0.01, 0.30, 1.0, 0.0}}) {  // simple Gilbert
    const double pi_b = c.p / (c.p + c.r);
    const double expected = (1 - pi_b) * c.one_minus_k + pi_b * c.one_minus_h;
    auto ch = make(c.words, 5);
    EXPECT_NEAR(realized_loss(ch, 1'000'000), expected, 0.05 * expected) << c.words;
  }
}

TEST(Channel, FourStateStationaryLoss) {
  // loss_4state(): states 1 = tx in gap, 2 = tx in burst, 3 = lost in burst, 4 = lost in gap.
  const double p13 = 0.01, p31 = 0.30, p32 = 0.05, p23 = 0.40, p14 = 0.005;
  const double P[4][4] = {{1 - p13 - p14, 0, p13, p14},
                          {0, 1 - p23, p23, 0},
                          {p31, p32, 1 - p31 - p32, 0},
                          {1, 0, 0, 0}};
  std::array<double, 4> pi{1, 0, 0, 0};
  for (int it = 0; it < 20000; ++it) {
    std::array<double, 4> nx{};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) nx[j] += pi[i] * P[i][j];
    pi = nx;
  }
  const double expected = pi[2] + pi[3];
  auto ch = make("loss state 1% 30% 5% 40% 0.5%", 9);
  EXPECT_NEAR(realized_loss(ch, 1'000'000), expected, 0.05 * expected);
}

TEST(Channel, UniformJitterMoments) {
  // tabledist() without a table: uniform on [mu - sigma, mu + sigma), stddev sigma / sqrt(3).
  auto ch = make("delay 100ms 10ms", 21);
  const auto m = delay_moments(ch, 200'000);
  const double sigma = 10.0 * kMs;
  EXPECT_NEAR(m.mean - 100.0 * kMs, 0.0, 0.05 * sigma);
  EXPECT_NEAR(m.stddev, sigma / std::sqrt(3.0), 0.05 * sigma / std::sqrt(3.0));
  EXPECT_GE(m.min, 90 * kMs);
  EXPECT_LT(m.max, 110 * kMs);
}

TEST(Channel, NormalJitterMoments) {
  if (!testing::have_tc_tables()) GTEST_SKIP() << "iproute2 tc tables not installed";
  auto ch = make("delay 100ms 10ms distribution normal", 22);
  const auto m = delay_moments(ch, 200'000);
  const double sigma = 10.0 * kMs;
  EXPECT_NEAR(m.mean - 100.0 * kMs, 0.0, 0.05 * sigma);
  EXPECT_NEAR(m.stddev, sigma, 0.05 * sigma);
}

TEST(Channel, ParetoJitterIsSkewedWithSaneMean) {
  if (!testing::have_tc_tables()) GTEST_SKIP() << "iproute2 tc tables not installed";
  for (const char* d : {"pareto", "paretonormal"}) {
    auto ch = make(std::string("delay 100ms 10ms distribution ") + d, 23);
    const auto m = delay_moments(ch, 200'000);
    const double sigma = 10.0 * kMs;
    // The shipped tables have mean ~ -0.03 and stddev ~ 0.8 (in units of sigma), a long right tail.
    EXPECT_NEAR(m.mean - 100.0 * kMs, 0.0, 0.1 * sigma) << d;
    EXPECT_GT(m.stddev, 0.6 * sigma) << d;
    EXPECT_LT(m.stddev, 1.0 * sigma) << d;
    EXPECT_GT(static_cast<double>(m.max) - 100.0 * kMs, 3.0 * sigma) << d;     // long right tail
    EXPECT_GT(static_cast<double>(m.min) - 100.0 * kMs, -1.6 * sigma) << d;    // short left one
  }
}

TEST(Channel, FullDelayCorrelationFreezesTheDelay) {
  // get_crandom() with rho = 100%: the answer is the previous one forever.
  auto ch = make("delay 100ms 10ms 100%", 4);
  const auto m = delay_moments(ch, 1000);
  EXPECT_EQ(m.min, m.max);
}

TEST(Channel, NoReorderingWhenOrderPreserved) {
  auto ch = make("delay 50ms 40ms order preserve", 8);
  std::int64_t last = 0;
  for (int i = 0; i < 100'000; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 100);
    ASSERT_EQ(d.copies, 1);
    ASSERT_GE(d.release_ns[0], last);
    ASSERT_GE(d.release_ns[0], i * kPeriod);
    last = d.release_ns[0];
  }
  // ...whereas plain netem jitter larger than the send period does reorder.
  auto plain = make("delay 50ms 40ms", 8);
  int inversions = 0;
  last = 0;
  for (int i = 0; i < 10'000; ++i) {
    const Decision d = plain.on_send(i * kPeriod, 100);
    inversions += d.release_ns[0] < last;
    last = std::max(last, d.release_ns[0]);
  }
  EXPECT_GT(inversions, 100);
}

TEST(Channel, DuplicatesAreCountedExactly) {
  auto ch = make("delay 10ms duplicate 10%", 12);
  std::uint64_t twos = 0, copies = 0;
  const int n = 200'000;
  for (int i = 0; i < n; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 100);
    ASSERT_GE(d.copies, 1);
    twos += d.duplicated();
    copies += d.copies;
    for (const auto r : d.releases()) ASSERT_EQ(r, i * kPeriod + 10 * kMs);
  }
  EXPECT_EQ(ch.stats().duplicated, twos);
  EXPECT_EQ(ch.stats().delivered, copies);
  EXPECT_EQ(ch.stats().delivered, n + twos);
  EXPECT_NEAR(static_cast<double>(twos) / n, 0.10, 0.005);
}

TEST(Channel, DuplicateCopyHasItsOwnLossDraw) {
  // netem re-enqueues the clone at the root: it can be lost while the original is not.
  auto ch = make("loss 50% duplicate 100%", 2);
  int one = 0, two = 0;
  for (int i = 0; i < 10'000; ++i) {
    const auto d = ch.on_send(i * kPeriod, 10);
    one += d.copies == 1;
    two += d.copies == 2;
  }
  EXPECT_GT(one, 1000);
  EXPECT_GT(two, 1000);
  EXPECT_EQ(ch.stats().dropped, 0U);  // count = 2 - 1 >= 1: the original always goes
}

TEST(Channel, ReorderSendsSomePacketsAtOnce) {
  auto ch = make("delay 100ms reorder 25% 0%", 13);
  int immediate = 0;
  const int n = 100'000;
  for (int i = 0; i < n; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 10);
    if (d.reordered) {
      ++immediate;
      ASSERT_EQ(d.release_ns[0], i * kPeriod);
    } else {
      ASSERT_EQ(d.release_ns[0], i * kPeriod + 100 * kMs);
    }
  }
  EXPECT_EQ(ch.stats().reordered, static_cast<std::uint64_t>(immediate));
  EXPECT_NEAR(static_cast<double>(immediate) / n, 0.25, 0.0125);
}

TEST(Channel, ReorderGapEveryNth) {
  // `reorder 100% gap 5`: every 5th packet is sent at once (tc-netem(8)).
  auto ch = make("delay 10ms reorder 100% gap 5");
  std::vector<int> idx;
  for (int i = 0; i < 20; ++i) {
    if (ch.on_send(i * kPeriod, 10).reordered) idx.push_back(i);
  }
  EXPECT_EQ(idx, (std::vector<int>{4, 9, 14, 19}));
}

TEST(Channel, RateGivesSerializationDelay) {
  // 1 mbit/s = 125000 B/s: a 1250-byte packet takes 10 ms; back-to-back packets queue.
  auto ch = make("rate 1mbit");
  EXPECT_EQ(ch.on_send(0, 1250).release_ns[0], 10 * kMs);
  EXPECT_EQ(ch.on_send(0, 1250).release_ns[0], 20 * kMs);            // behind the first
  EXPECT_EQ(ch.on_send(5 * kMs, 1250).release_ns[0], 30 * kMs);      // still queued behind
  EXPECT_EQ(ch.on_send(100 * kMs, 125).release_ns[0], 101 * kMs);    // queue drained: 1 ms
  // Delay and rate: the queued time counts toward the delay (sch_netem.c "time bonus").
  auto dr = make("delay 50ms rate 1mbit");
  EXPECT_EQ(dr.on_send(0, 1250).release_ns[0], 60 * kMs);
  EXPECT_EQ(dr.on_send(0, 1250).release_ns[0], 70 * kMs);
  EXPECT_EQ(dr.on_send(1 * kMs, 1250).release_ns[0], 80 * kMs);
}

TEST(Channel, RateOverheadAndCells) {
  // packet_time_ns(): len + overhead, rounded up to whole cells each costing size + overhead.
  auto ch = make("rate 8000bit 20 48 5");  // 1000 B/s -> 1 ms per byte
  // (100 + 20) = 120 -> 3 cells of 48 -> 3 * (48 + 5) = 159 bytes -> 159 ms
  EXPECT_EQ(ch.on_send(0, 100).release_ns[0], 159 * kMs);
  auto po = make("rate 8000bit 20");
  EXPECT_EQ(po.on_send(0, 100).release_ns[0], 120 * kMs);
}

TEST(Channel, LimitDropsWhenQueueFull) {
  auto ch = make("delay 1s limit 100");
  for (int i = 0; i < 1000; ++i) ch.on_send(i * kPeriod, 10);
  EXPECT_EQ(ch.stats().delivered, 100U);
  EXPECT_EQ(ch.stats().overlimit, 900U);
  // Once released, the queue has room again.
  EXPECT_EQ(ch.on_send(2000 * kMs, 10).copies, 1);
  // Without `limit` nothing is dropped, unlike the kernel's implicit 1000 (docs/netem.md).
  auto nolimit = make("delay 1s");
  for (int i = 0; i < 5000; ++i) nolimit.on_send(i * kPeriod, 10);
  EXPECT_EQ(nolimit.stats().dropped, 0U);
}

TEST(Channel, TraceReplaysExactly) {
  const auto dir = testing::scratch_dir();
  testing::write_file(dir / "t.csv", "t_s,delay_ms,lost\n0,10,0\n0,20.5,0\n0,0,1\n0,3,0\n");
  auto ch = Channel(parse_netem("trace t.csv", ParseOptions{dir, {}}), 1);
  const std::array<std::int64_t, 4> delays{10 * kMs, 20'500'000, -1, 3 * kMs};
  for (int i = 0; i < 12; ++i) {  // three cycles
    const std::int64_t t = i * kPeriod;
    const Decision d = ch.on_send(t, 100);
    const auto expect = delays[static_cast<std::size_t>(i % 4)];
    if (expect < 0) {
      EXPECT_TRUE(d.lost()) << i;
    } else {
      ASSERT_EQ(d.copies, 1) << i;
      EXPECT_EQ(d.release_ns[0], t + expect) << i;
    }
  }
  auto hold = Channel(parse_netem("trace t.csv hold", ParseOptions{dir, {}}), 1);
  for (int i = 0; i < 4; ++i) hold.on_send(i * kPeriod, 100);
  for (int i = 4; i < 10; ++i) EXPECT_EQ(hold.on_send(i * kPeriod, 100).release_ns[0], i * kPeriod + 3 * kMs);
}

std::vector<Decision> run(const std::string& words, std::uint64_t seed, int n) {
  auto ch = make(words, seed);
  std::vector<Decision> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out.push_back(ch.on_send(i * kPeriod, 200));
  return out;
}
bool same(const std::vector<Decision>& a, const std::vector<Decision>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].copies != b[i].copies || a[i].reordered != b[i].reordered || a[i].corrupted_mask != b[i].corrupted_mask)
      return false;
    for (int k = 0; k < a[i].copies; ++k) {
      if (a[i].release_ns[static_cast<std::size_t>(k)] != b[i].release_ns[static_cast<std::size_t>(k)]) return false;
    }
  }
  return true;
}

TEST(Channel, SameSeedSameDecisionsDifferentSeedsDiffer) {
  const std::string w = "delay 20ms 5ms 25% loss gemodel 2% 20% 70% 1% duplicate 1% reorder 2% corrupt 1% rate 10mbit";
  const auto a = run(w, 77, 50'000);
  const auto b = run(w, 77, 50'000);
  const auto c = run(w, 78, 50'000);
  EXPECT_TRUE(same(a, b));
  EXPECT_FALSE(same(a, c));
  // The spec's own `seed` word wins over the constructor's seed (tc's seed option).
  EXPECT_TRUE(same(run(w + " seed 5", 1, 1000), run(w + " seed 5", 2, 1000)));
}

TEST(Channel, CorruptionIsFlaggedNotDropped) {
  auto ch = make("corrupt 10%", 6);
  int flagged = 0;
  for (int i = 0; i < 100'000; ++i) {
    const auto d = ch.on_send(i * kPeriod, 100);
    ASSERT_EQ(d.copies, 1);
    flagged += (d.corrupted_mask & 1) != 0;
  }
  EXPECT_EQ(ch.stats().corrupted, static_cast<std::uint64_t>(flagged));
  EXPECT_NEAR(flagged / 1e5, 0.10, 0.005);
}

TEST(Channel, ScheduleSwitchesAtTheGivenTime) {
  auto sched = parse_schedule({{0.0, "delay 0ms"}, {10.0, "delay 500ms"}, {20.0, "loss 100%"}});
  const std::int64_t epoch = 1'000 * kMs;  // any time base: the schedule is relative to the epoch
  Channel ch(sched, 3, epoch);
  EXPECT_EQ(ch.on_send(epoch - kMs, 10).release_ns[0], epoch - kMs);  // before the first entry: perfect link
  EXPECT_EQ(ch.on_send(epoch + 9'999 * kMs, 10).release_ns[0], epoch + 9'999 * kMs);
  EXPECT_EQ(ch.on_send(epoch + 10'000 * kMs, 10).release_ns[0], epoch + 10'500 * kMs);
  EXPECT_EQ(ch.active_spec().delay_ns, 500 * kMs);
  EXPECT_EQ(ch.on_send(epoch + 19'999 * kMs, 10).release_ns[0], epoch + 20'499 * kMs);
  EXPECT_TRUE(ch.on_send(epoch + 20'000 * kMs, 10).lost());
  EXPECT_EQ(ch.stats().sent, 5U);
  EXPECT_EQ(ch.stats().dropped, 1U);
}

TEST(Channel, ScheduleWithOrderPreserveKeepsOrderAcrossADrop) {
  // 500 ms -> 0 ms: without order preserve later samples overtake; with it they wait.
  auto sched = parse_schedule({{0.0, "delay 500ms order preserve"}, {1.0, "order preserve"}});
  Channel ch(sched, 3);
  const auto before = ch.on_send(999 * kMs, 10).release_ns[0];
  const auto after = ch.on_send(1000 * kMs, 10).release_ns[0];
  EXPECT_EQ(before, 1499 * kMs);
  EXPECT_EQ(after, 1499 * kMs);
}

TEST(Channel, WorksWithDelayLine) {
  auto ch = make("delay 30ms 20ms", 4);
  DelayLine<int> dl;
  dl.reserve(256);
  std::vector<int> got;
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t now = i * kPeriod;
    const Decision d = ch.on_send(now, 10);
    for (const auto r : d.releases()) dl.push(r, i);
    int v = 0;
    while (dl.pop_due(now, v)) got.push_back(v);
  }
  EXPECT_GT(got.size(), 900U);
}

TEST(Channel, RejectsWhatItCannotEmulate) {
  try {
    make("slot 1ms 2ms");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("slot"));
  }
  Schedule bad{{ScheduleEntry{5.0, {}}, ScheduleEntry{1.0, {}}}};
  EXPECT_THROW(Channel(bad, 1), core::ConfigError);
}

}  // namespace
}  // namespace teleop::net
