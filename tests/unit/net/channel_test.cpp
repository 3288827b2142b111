#include "teleop/net/channel.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/net/delay_line.hpp"
#include "teleop/net/rng.hpp"
#include "test_util.hpp"

namespace teleop::net {
namespace {

using ::testing::HasSubstr;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = kMs;  // a 1 kHz stream
__extension__ typedef unsigned __int128 U128;  // the kernel's widening u64 x u32 product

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
  TELEOP_REQUIRE_CAPABILITY(testing::need_tc_tables());
  auto ch = make("delay 100ms 10ms distribution normal", 22);
  const auto m = delay_moments(ch, 200'000);
  const double sigma = 10.0 * kMs;
  EXPECT_NEAR(m.mean - 100.0 * kMs, 0.0, 0.05 * sigma);
  EXPECT_NEAR(m.stddev, sigma, 0.05 * sigma);
}

TEST(Channel, ParetoJitterIsSkewedWithSaneMean) {
  TELEOP_REQUIRE_CAPABILITY(testing::need_tc_tables());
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
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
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

TEST(Channel, RejectsWhatItCannotBuild) {
  // Specs not made by parse_netem can lack the table their distribution needs.
  NetemSpec no_table;
  no_table.delay_ns = 10 * kMs;
  no_table.jitter_ns = kMs;
  no_table.distribution = Distribution::Normal;
  EXPECT_THROW(Channel::validate(no_table), core::ConfigError);
  EXPECT_THROW(Channel(no_table, 1), core::ConfigError);
  NetemSpec no_slot_table;
  no_slot_table.slot.enabled = no_slot_table.slot.use_dist = true;
  no_slot_table.slot.dist = Distribution::Pareto;
  no_slot_table.slot.dist_delay_ns = 2 * kMs;
  no_slot_table.slot.dist_jitter_ns = kMs;
  try {
    Channel::validate(Schedule{{ScheduleEntry{0.0, {}}, ScheduleEntry{1.0, no_slot_table}}});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("schedule[1]"));
    EXPECT_THAT(e.what(), HasSubstr("slot distribution pareto"));
  }
  Schedule bad{{ScheduleEntry{5.0, {}}, ScheduleEntry{1.0, {}}}};
  EXPECT_THROW(Channel::validate(bad), core::ConfigError);
  EXPECT_THROW(Channel(bad, 1), core::ConfigError);
  // Everything parse_netem accepts builds, slot included.
  EXPECT_NO_THROW(Channel::validate(parse_netem("delay 10ms 2ms slot 1ms 2ms packets 3 bytes 1500 limit 4294967295")));
  EXPECT_NO_THROW(Channel::validate(parse_schedule({{0.0, "delay 1ms"}, {2.0, "slot distribution uniform 2ms 1ms"}})));
}

// ---- slot (sch_netem.c get_slot_next() / netem_dequeue()) ----

/// Slot starts as the kernel draws them for `slot MIN MAX` on a backlogged link whose first packet
/// is sent at 0: S_k = S_{k-1} + MIN + (U * (MAX - MIN) >> 32), S_{-1} = 0, U from the channel's
/// stream after apply()'s five init_crandom() draws.
std::vector<std::int64_t> expected_slot_starts(std::uint64_t seed, std::int64_t min_ns, std::int64_t max_ns,
                                               std::size_t n) {
  Rng r(seed);
  for (int i = 0; i < 5; ++i) r.next_u32();
  std::vector<std::int64_t> out;
  std::int64_t t = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const auto span = static_cast<std::uint64_t>(max_ns - min_ns);
    t += min_ns + static_cast<std::int64_t>((static_cast<U128>(span) * r.next_u32()) >> 32);
    out.push_back(t);
  }
  return out;
}

TEST(ChannelSlot, ReleasesOnlyAtSlotStartsWithExactPacketBudget) {
  // Backlogged: a packet every 100 us, 4 per slot of 1..3 ms, so every slot leaves full.
  constexpr std::uint64_t kSeed = 9;
  constexpr std::size_t kSlots = 100'000, kPerSlot = 4;
  auto ch = make("slot 1ms 3ms packets 4", kSeed);
  const auto starts = expected_slot_starts(kSeed, kMs, 3 * kMs, kSlots);
  std::vector<std::int64_t> rel;
  rel.reserve(kSlots * kPerSlot);
  for (std::size_t i = 0; i < kSlots * kPerSlot; ++i) {
    const auto t = static_cast<std::int64_t>(i) * 100'000;
    const Decision d = ch.on_send(t, 100);
    ASSERT_EQ(d.copies, 1);
    ASSERT_GE(d.release_ns[0], t);
    rel.push_back(d.release_ns[0]);
  }
  for (std::size_t i = 0; i < rel.size(); ++i) ASSERT_EQ(rel[i], starts[i / kPerSlot]) << "packet " << i;
  // The same from the releases alone: groups of exactly 4, spaced (min + max) / 2 on average.
  double gap_sum = 0;
  std::int64_t gap_min = std::numeric_limits<std::int64_t>::max(), gap_max = 0;
  for (std::size_t k = 0; k < kSlots; ++k) {
    for (std::size_t j = 1; j < kPerSlot; ++j) ASSERT_EQ(rel[k * kPerSlot + j], rel[k * kPerSlot]);
    if (k > 0) {
      const std::int64_t gap = rel[k * kPerSlot] - rel[(k - 1) * kPerSlot];
      gap_sum += static_cast<double>(gap);
      gap_min = std::min(gap_min, gap);
      gap_max = std::max(gap_max, gap);
    }
  }
  const double mean = gap_sum / static_cast<double>(kSlots - 1);
  EXPECT_NEAR(mean, 2.0 * kMs, 0.05 * 2.0 * kMs);
  EXPECT_GE(gap_min, kMs);
  EXPECT_LT(gap_max, 3 * kMs);
}

/// Packets per slot for `words` with a 10 us stream of packets of `sizes[i % sizes.size()]` bytes.
std::vector<std::vector<std::size_t>> slot_groups(const std::string& words, const std::vector<std::size_t>& sizes,
                                                  int n) {
  auto ch = make(words, 3);
  std::vector<std::vector<std::size_t>> groups;
  std::int64_t last = -1;
  for (int i = 0; i < n; ++i) {
    const std::size_t b = sizes[static_cast<std::size_t>(i) % sizes.size()];
    const Decision d = ch.on_send(i * std::int64_t{10'000}, b);
    if (d.release_ns[0] != last) groups.emplace_back();
    last = d.release_ns[0];
    groups.back().push_back(b);
  }
  groups.pop_back();  // the last slot may be cut short by the end of the stream
  return groups;
}

TEST(ChannelSlot, ByteBudgetClosesTheSlotOnceReached) {
  // netem_dequeue() lets a packet out while bytes_left > 0 and closes the slot when it drops to
  // <= 0, so the last packet may overshoot the budget (never by more than itself).
  for (const auto& g : slot_groups("slot 2ms bytes 1000", {300}, 20'000)) ASSERT_EQ(g.size(), 4U);  // 1200 B
  for (const auto& g : slot_groups("slot 2ms bytes 1000", {250}, 20'000)) ASSERT_EQ(g.size(), 4U);  // 1000 B
  const auto mixed = slot_groups("slot 2ms bytes 1000", {90, 700, 310, 64, 1400, 5, 512}, 50'000);
  ASSERT_GT(mixed.size(), 1000U);
  for (const auto& g : mixed) {
    std::size_t before_last = 0;
    for (std::size_t j = 0; j + 1 < g.size(); ++j) before_last += g[j];
    ASSERT_LT(before_last, 1000U);
    ASSERT_GE(before_last + g.back(), 1000U);
  }
  // Both budgets: whichever runs out first closes the slot.
  for (const auto& g : slot_groups("slot 2ms packets 3 bytes 1000", {300}, 20'000)) ASSERT_EQ(g.size(), 3U);
  for (const auto& g : slot_groups("slot 2ms packets 3 bytes 1000", {600}, 20'000)) ASSERT_EQ(g.size(), 2U);
}

TEST(ChannelSlot, IdleLinkWaitsAFreshSlotAfterThePacketIsDue) {
  // slot 5ms, delay 10ms, one packet: drawn at the send (5 ms), stale when the packet is due
  // (10 ms), redrawn by the watchdog: leaves at 15 ms. A slot longer than the delay is not stale.
  auto a = make("delay 10ms slot 5ms");
  EXPECT_EQ(a.on_send(0, 100).release_ns[0], 15 * kMs);
  EXPECT_EQ(a.on_send(100 * kMs, 100).release_ns[0], 115 * kMs);  // idle again: the same story
  auto b = make("delay 10ms slot 20ms");
  EXPECT_EQ(b.on_send(0, 100).release_ns[0], 20 * kMs);
}

TEST(ChannelSlot, ReleaseIsTheFirstSlotStartAfterTheDueTime) {
  // A 1 kHz stream, delay 10 ms, slots of exactly 5 ms: the first packet leaves at 15 ms (above)
  // with those due by then, each later slot starts when the previous one ends.
  auto ch = make("delay 10ms slot 5ms");
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t t = i * kPeriod;
    const std::int64_t r = ch.on_send(t, 100).release_ns[0];
    ASSERT_EQ(r % (5 * kMs), 0) << "packet " << i;
    ASSERT_GE(r, t + 10 * kMs);
    ASSERT_LT(r, std::max<std::int64_t>(t + 15 * kMs, 15 * kMs + 1));
  }
}

TEST(ChannelSlot, ZeroSlotIsNoSlot) {
  // get_slot(): min = max = 0 leaves slot_next = 0, i.e. slotting off.
  auto ch = make("delay 3ms slot 0ms");
  for (int i = 0; i < 100; ++i) ASSERT_EQ(ch.on_send(i * kPeriod, 100).release_ns[0], i * kPeriod + 3 * kMs);
}

TEST(ChannelSlot, DistributionSpacing) {
  // slot distribution uniform D J: no table, tabledist() uniform on [D - J, D + J).
  auto ch = make("slot distribution uniform 2ms 1ms packets 1", 5);
  std::int64_t prev = ch.on_send(0, 100).release_ns[0];
  double sum = 0;
  const int n = 100'000;
  for (int i = 1; i <= n; ++i) {
    const std::int64_t r = ch.on_send(i * std::int64_t{100'000}, 100).release_ns[0];  // backlogged
    ASSERT_GE(r - prev, kMs);
    ASSERT_LT(r - prev, 3 * kMs);
    sum += static_cast<double>(r - prev);
    prev = r;
  }
  EXPECT_NEAR(sum / n, 2.0 * kMs, 0.05 * 2.0 * kMs);
  TELEOP_REQUIRE_CAPABILITY(testing::need_tc_tables());
  auto nd = make("slot distribution normal 2ms 200us packets 1", 5);
  prev = nd.on_send(0, 100).release_ns[0];
  sum = 0;
  for (int i = 1; i <= n; ++i) {
    const std::int64_t r = nd.on_send(i * std::int64_t{100'000}, 100).release_ns[0];
    sum += static_cast<double>(r - prev);
    prev = r;
  }
  EXPECT_NEAR(sum / n, 2.0 * kMs, 0.05 * 2.0 * kMs);
}

TEST(ChannelSlot, ReorderedPacketsBypassTheSlots) {
  // The reorder path queues at the head of the qdisc, which netem_dequeue() serves first.
  auto ch = make("delay 10ms reorder 100% gap 5 slot 3ms");
  int reordered = 0;
  for (int i = 0; i < 1000; ++i) {
    const Decision d = ch.on_send(i * kPeriod, 100);
    if (d.reordered) {
      ++reordered;
      ASSERT_EQ(d.release_ns[0], i * kPeriod);
    } else {
      ASSERT_GE(d.release_ns[0], i * kPeriod + 10 * kMs);
    }
  }
  EXPECT_EQ(reordered, 200);
}

TEST(ChannelSlot, ScheduleTurnsSlottingOnAndOff) {
  Channel ch(parse_schedule({{0.0, "delay 1ms"}, {1.0, "delay 1ms slot 10ms"}, {2.0, "delay 1ms"}}), 1);
  for (int i = 0; i < 3000; ++i) {
    const std::int64_t t = i * kPeriod;
    const std::int64_t r = ch.on_send(t, 100).release_ns[0];
    if (i < 1000 || i >= 2000) {
      ASSERT_EQ(r, t + kMs) << "packet " << i;
    } else {
      // configured at 1 s: the slot grid starts there (the first slot is stale, redrawn at 1 s)
      ASSERT_EQ((r - 1000 * kMs) % (10 * kMs), 0) << "packet " << i;
      ASSERT_GE(r, t + kMs);
      ASSERT_LT(r, t + 11 * kMs);
    }
  }
}

TEST(ChannelSlot, SameSeedSameReleases) {
  const std::string words = "delay 20ms 5ms slot 1ms 4ms packets 3 bytes 3000 loss 1% duplicate 1%";
  auto a = make(words, 77), b = make(words, 77), c = make(words, 78);
  int differ = 0;
  for (int i = 0; i < 20'000; ++i) {
    const std::int64_t t = i * kPeriod;
    const std::size_t bytes = 100 + static_cast<std::size_t>(i % 7) * 200;
    const Decision da = a.on_send(t, bytes), db = b.on_send(t, bytes), dc = c.on_send(t, bytes);
    ASSERT_EQ(da.copies, db.copies);
    for (std::size_t k = 0; k < da.copies; ++k) ASSERT_EQ(da.release_ns[k], db.release_ns[k]);
    differ += da.copies != dc.copies || (da.copies > 0 && da.release_ns[0] != dc.release_ns[0]);
  }
  EXPECT_GT(differ, 1000);
}

}  // namespace
}  // namespace teleop::net
