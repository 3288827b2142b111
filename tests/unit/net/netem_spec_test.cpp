#include "teleop/net/netem_spec.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "teleop/core/error.hpp"
#include "test_util.hpp"

namespace teleop::net {
namespace {

using ::testing::HasSubstr;

constexpr double kEps = 1e-12;

TEST(ParseNetem, EmptyIsPassthrough) {
  EXPECT_TRUE(parse_netem("").is_passthrough());
  EXPECT_TRUE(parse_netem("   ").is_passthrough());
  EXPECT_FALSE(parse_netem("delay 1ms").is_passthrough());
}

TEST(ParseNetem, DelayJitterCorrelation) {
  const auto s = parse_netem("delay 100ms 10ms 25%");
  EXPECT_EQ(s.delay_ns, 100'000'000);
  EXPECT_EQ(s.jitter_ns, 10'000'000);
  EXPECT_NEAR(s.delay_corr, 0.25, kEps);
  EXPECT_EQ(parse_netem("latency 1s").delay_ns, 1'000'000'000);
}

TEST(ParseNetem, TimeUnitsAsTc) {
  EXPECT_EQ(parse_time_ns("1s"), 1'000'000'000);
  EXPECT_EQ(parse_time_ns("2sec"), 2'000'000'000);
  EXPECT_EQ(parse_time_ns("1.5ms"), 1'500'000);
  EXPECT_EQ(parse_time_ns("3msec"), 3'000'000);
  EXPECT_EQ(parse_time_ns("500us"), 500'000);
  EXPECT_EQ(parse_time_ns("500usec"), 500'000);
  EXPECT_EQ(parse_time_ns("0"), 0);  // a bare zero is unambiguous
  EXPECT_EQ(parse_time_ns("7ns"), 7);
  EXPECT_EQ(parse_time_ns("1MS"), 1'000'000);  // units are case-insensitive
}

// Deviation from tc (which reads "delay 100" as 100 us): a time without a unit is refused with a
// hint, so "delay {}" in a sweep cannot silently run at microseconds.
TEST(ParseNetem, TimeWithoutUnitRefusedWithHint) {
  for (const char* w : {"100", "1.5", "+3"}) {
    try {
      (void)parse_time_ns(w, "delay");
      ADD_FAILURE() << w << " was accepted";
    } catch (const teleop::core::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("write 100ms or 100us"), std::string::npos) << e.what();
    }
  }
  try {
    (void)parse_netem("delay 100ms 10");
    ADD_FAILURE() << "a jitter without a unit was accepted";
  } catch (const teleop::core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("write 100ms or 100us"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("jitter"), std::string::npos) << e.what();
  }
}

TEST(ParseNetem, RatesAsTc) {
  EXPECT_EQ(parse_rate_Bps("1mbit"), 125'000U);
  EXPECT_EQ(parse_rate_Bps("1Mbit"), 125'000U);
  EXPECT_EQ(parse_rate_Bps("8kbit"), 1'000U);
  EXPECT_EQ(parse_rate_Bps("1kibit"), 128U);
  EXPECT_EQ(parse_rate_Bps("1gbit"), 125'000'000U);
  EXPECT_EQ(parse_rate_Bps("100bps"), 100U);  // bps = bytes per second
  EXPECT_EQ(parse_rate_Bps("2kbps"), 2'000U);
  EXPECT_EQ(parse_rate_Bps("800"), 100U);     // no unit = bit/s
}

TEST(ParseNetem, PercentWithOrWithoutSign) {
  EXPECT_NEAR(parse_percent("1%"), 0.01, kEps);
  EXPECT_NEAR(parse_percent("1"), 0.01, kEps);
  EXPECT_NEAR(parse_percent("0.5%"), 0.005, kEps);
  EXPECT_NEAR(parse_percent("100%"), 1.0, kEps);
}

TEST(ParseNetem, LossModels) {
  auto s = parse_netem("loss 1%");
  EXPECT_EQ(s.loss_model, LossModel::Random);
  EXPECT_NEAR(s.loss, 0.01, kEps);
  s = parse_netem("loss random 2% 25%");
  EXPECT_NEAR(s.loss, 0.02, kEps);
  EXPECT_NEAR(s.loss_corr, 0.25, kEps);
  EXPECT_TRUE(s.loss_random_word);
  s = parse_netem("drop 3%");
  EXPECT_NEAR(s.loss, 0.03, kEps);

  s = parse_netem("loss state 1%");  // tc defaults: p31 = 1 - p13, p32 = 0, p23 = 1, p14 = 0
  EXPECT_EQ(s.loss_model, LossModel::FourState);
  EXPECT_NEAR(s.state.p13, 0.01, kEps);
  EXPECT_NEAR(s.state.p31, 0.99, kEps);
  EXPECT_NEAR(s.state.p32, 0.0, kEps);
  EXPECT_NEAR(s.state.p23, 1.0, kEps);
  EXPECT_NEAR(s.state.p14, 0.0, kEps);
  s = parse_netem("loss state 1% 30% 5% 40% 0.5%");
  EXPECT_NEAR(s.state.p31, 0.30, kEps);
  EXPECT_NEAR(s.state.p32, 0.05, kEps);
  EXPECT_NEAR(s.state.p23, 0.40, kEps);
  EXPECT_NEAR(s.state.p14, 0.005, kEps);

  s = parse_netem("loss gemodel 1%");  // tc defaults: r = 1 - p, 1-h = 100%, 1-k = 0%
  EXPECT_EQ(s.loss_model, LossModel::GilbertElliott);
  EXPECT_NEAR(s.ge.r, 0.99, kEps);
  EXPECT_NEAR(s.ge.one_minus_h, 1.0, kEps);
  EXPECT_NEAR(s.ge.one_minus_k, 0.0, kEps);
  s = parse_netem("loss gemodel 1% 10% 80% 0.5%");
  EXPECT_NEAR(s.ge.p, 0.01, kEps);
  EXPECT_NEAR(s.ge.r, 0.10, kEps);
  EXPECT_NEAR(s.ge.one_minus_h, 0.80, kEps);
  EXPECT_NEAR(s.ge.one_minus_k, 0.005, kEps);
}

TEST(ParseNetem, DuplicateReorderCorruptRate) {
  const auto s = parse_netem("delay 10ms duplicate 2% 10% reorder 5% 50% gap 3 corrupt 0.1% rate 1mbit 20 48 5");
  EXPECT_NEAR(s.duplicate, 0.02, kEps);
  EXPECT_NEAR(s.duplicate_corr, 0.10, kEps);
  EXPECT_NEAR(s.reorder, 0.05, kEps);
  EXPECT_NEAR(s.reorder_corr, 0.50, kEps);
  EXPECT_EQ(s.gap, 3U);
  EXPECT_NEAR(s.corrupt, 0.001, kEps);
  EXPECT_EQ(s.rate_Bps, 125'000U);
  EXPECT_EQ(s.packet_overhead, 20);
  EXPECT_EQ(s.cell_size, 48U);
  EXPECT_EQ(s.cell_overhead, 5);
  EXPECT_EQ(parse_netem("delay 10ms reorder 25%").gap, 1U);  // tc: gap defaults to 1
  EXPECT_EQ(parse_netem("rate 1mbit -4").packet_overhead, -4);
}

TEST(ParseNetem, SlotLimitSeedEcn) {
  auto s = parse_netem("slot 1ms 5ms packets 10 bytes 2k limit 500 seed 99 loss 1% ecn");
  EXPECT_TRUE(s.slot.enabled);
  EXPECT_EQ(s.slot.min_delay_ns, 1'000'000);
  EXPECT_EQ(s.slot.max_delay_ns, 5'000'000);
  EXPECT_EQ(s.slot.max_packets, 10);
  EXPECT_EQ(s.slot.max_bytes, 2048);
  EXPECT_EQ(s.limit, 500U);
  EXPECT_EQ(s.seed, 99U);
  EXPECT_TRUE(s.ecn);
  if (teleop::test_support::has_capability(testing::need_tc_tables())) {
    s = parse_netem("slot distribution pareto 10ms 2ms");
    EXPECT_TRUE(s.slot.use_dist);
    EXPECT_EQ(s.slot.dist, Distribution::Pareto);
    ASSERT_NE(s.slot.table.ptr, nullptr);  // loaded like the delay table (tc's TCA_NETEM_SLOT_DIST)
    EXPECT_EQ(s.slot.table.ptr->name, "pareto");
  }
}

TEST(ParseNetem, KeywordsMayBeAbbreviatedAsInTc) {
  const auto s = parse_netem("del 10ms lo 1% dup 2%");
  EXPECT_EQ(s.delay_ns, 10'000'000);
  EXPECT_NEAR(s.loss, 0.01, kEps);
  EXPECT_NEAR(s.duplicate, 0.02, kEps);
}

TEST(ParseNetem, Distributions) {
  TELEOP_REQUIRE_CAPABILITY(testing::need_tc_tables());
  const auto s = parse_netem("delay 100ms 10ms distribution paretonormal");
  EXPECT_EQ(s.distribution, Distribution::ParetoNormal);
  ASSERT_NE(s.dist_table.ptr, nullptr);
  EXPECT_EQ(s.dist_table.ptr->table.size(), 4096U);
  EXPECT_EQ(parse_netem("delay 100ms 10ms distribution uniform").dist_table.ptr, nullptr);
}

TEST(ParseNetem, Extensions) {
  EXPECT_TRUE(parse_netem("delay 10ms 5ms order preserve").order_preserve);
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
  testing::write_file(dir / "t.csv", "delay_ms,lost\n1,0\n2,1\n");
  const auto s = parse_netem("trace t.csv hold", ParseOptions{dir, {}});
  EXPECT_EQ(s.trace_file, "t.csv");
  EXPECT_EQ(s.trace_end, TraceEnd::Hold);
  ASSERT_NE(s.trace.ptr, nullptr);
  EXPECT_EQ(s.trace.ptr->rows.size(), 2U);
  // A trace without a lost column leaves loss to the loss model.
  testing::write_file(dir / "d.csv", "delay_ms\n1\n");
  EXPECT_NEAR(parse_netem("trace d.csv loss 1%", ParseOptions{dir, {}}).loss, 0.01, kEps);
}

TEST(ParseNetem, PrintsBackToEquivalentWords) {
  std::vector<std::string> cases = {
      "delay 100ms 10ms 25%",
      "delay 1s loss random 1% 30%",
      "loss 0.3%",
      "delay 10ms duplicate 2% 10% reorder 5% 50% gap 3 corrupt 0.1% rate 1mbit 20 48 5",
      "loss state 1% 30% 5% 40% 0.5%",
      "loss gemodel 7% 10% 80% 0.5%",
      "limit 2000 seed 7 delay 1500us order preserve",
      "rate 12345bit",
      "slot 1ms 5ms packets 10 bytes 2048",
      "delay 33333ns 7us 7%",
  };
  if (teleop::test_support::has_capability(testing::need_tc_tables())) cases.emplace_back("delay 100ms 20ms distribution normal");
  for (const auto& w : cases) {
    const auto s = parse_netem(w);
    const auto again = parse_netem(s.to_string());
    EXPECT_EQ(again, s) << w << " -> " << s.to_string();
    EXPECT_EQ(again.to_string(), s.to_string()) << w;
  }
  EXPECT_EQ(parse_netem("delay 100ms 10ms").to_string(), "delay 100ms 10ms");
  EXPECT_EQ(parse_netem("lo 1%").to_string(), "loss 1%");
}

// ---- bad input: every message names the word, where it is, and what is allowed ----

std::string error_of(const std::string& words, const ParseOptions& o = {}) {
  try {
    parse_netem(words, o);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for: " << words;
  return {};
}

TEST(ParseNetemErrors, NegativeDelay) {
  const auto m = error_of("delay -5ms");
  EXPECT_THAT(m, HasSubstr("'-5ms'"));
  EXPECT_THAT(m, HasSubstr("negative"));
  EXPECT_THAT(m, HasSubstr("word 2"));
  EXPECT_THAT(m, HasSubstr("column 7"));
  EXPECT_THAT(m, HasSubstr("TIME >= 0"));
  EXPECT_THAT(error_of("delay 10ms -2ms"), HasSubstr("'-2ms'"));
  EXPECT_THAT(error_of("delay 10ms -2ms"), HasSubstr("jitter"));
}

TEST(ParseNetemErrors, ProbabilityOutOfRange) {
  for (const char* w : {"loss 101%", "loss random -1%", "duplicate 150", "delay 1ms 1ms 200%", "loss gemodel 1% 120%"}) {
    const auto m = error_of(w);
    EXPECT_THAT(m, HasSubstr("[0, 100]")) << w;
    EXPECT_THAT(m, HasSubstr("[0, 1]")) << w;
  }
  EXPECT_THAT(error_of("loss 101%"), HasSubstr("'101%'"));
  EXPECT_THAT(error_of("duplicate 150"), HasSubstr("'150'"));
  EXPECT_THAT(error_of("loss 5%x"), HasSubstr("'5%x'"));
}

TEST(ParseNetemErrors, UnknownDistribution) {
  const auto m = error_of("delay 10ms 5ms distribution gaussian");
  EXPECT_THAT(m, HasSubstr("'gaussian'"));
  EXPECT_THAT(m, HasSubstr("uniform, normal, pareto, paretonormal"));
  EXPECT_THAT(m, HasSubstr("word 5"));
}

TEST(ParseNetemErrors, MissingTable) {
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
  const auto m = error_of("delay 10ms 5ms distribution pareto", ParseOptions{{}, dir});
  EXPECT_THAT(m, HasSubstr("pareto.dist"));
  EXPECT_THAT(m, HasSubstr(dir.string()));
}

TEST(ParseNetemErrors, UnknownLossModel) {
  const auto m = error_of("loss bursty 1%");
  EXPECT_THAT(m, HasSubstr("'bursty'"));
  EXPECT_THAT(m, HasSubstr("random, state, gemodel"));
  EXPECT_THAT(error_of("loss state 60% 50% 60%"), HasSubstr("p31 + p32"));
  EXPECT_THAT(error_of("loss 1% loss 2%"), HasSubstr("twice"));
}

TEST(ParseNetemErrors, UnknownWordAndMissingArgument) {
  auto m = error_of("delay 10ms frobnicate");
  EXPECT_THAT(m, HasSubstr("'frobnicate'"));
  EXPECT_THAT(m, HasSubstr("word 3"));
  EXPECT_THAT(m, HasSubstr("delay (latency)"));
  m = error_of("delay");
  EXPECT_THAT(m, HasSubstr("needs an argument"));
  EXPECT_THAT(error_of("delay 10mss"), HasSubstr("unknown time unit 'mss'"));
  EXPECT_THAT(error_of("rate 1mbyte"), HasSubstr("unknown rate unit 'mbyte'"));
  EXPECT_THAT(error_of("rate 10%"), HasSubstr("not supported"));
  EXPECT_THAT(error_of("rate 4bit"), HasSubstr("8bit"));
  EXPECT_THAT(error_of("order keep"), HasSubstr("'keep'"));
  EXPECT_THAT(error_of("order keep"), HasSubstr("preserve"));
  EXPECT_THAT(error_of("delay 1ms delay 2ms"), HasSubstr("first at word 1"));
  EXPECT_THAT(error_of("delay 1ms 3s"), HasSubstr("2147483647ns"));
}

TEST(ParseNetemErrors, TcConsistencyRules) {
  EXPECT_THAT(error_of("reorder 10%"), HasSubstr("reordering not possible without specifying some delay"));
  EXPECT_THAT(error_of("delay 10ms gap 5"), HasSubstr("gap specified without reorder"));
  EXPECT_THAT(error_of("delay 10ms distribution normal"), HasSubstr("no latency and jitter"));
  EXPECT_THAT(error_of("delay 10ms ecn"), HasSubstr("ecn requested without loss model"));
  EXPECT_THAT(error_of("delay 10ms reorder 5% order preserve"), HasSubstr("contradicts"));
}

TEST(ParseNetemErrors, MalformedTraceLineNamesFileAndLine) {
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
  testing::write_file(dir / "bad.csv", "delay_ms,lost\n1,0\n2,0\nzz,0\n");
  const auto m = error_of("trace bad.csv", ParseOptions{dir, {}});
  EXPECT_THAT(m, HasSubstr((dir / "bad.csv").string() + ":4"));
  EXPECT_THAT(m, HasSubstr("'zz'"));
  EXPECT_THAT(error_of("trace missing.csv", ParseOptions{dir, {}}), HasSubstr("missing.csv"));
  testing::write_file(dir / "ok.csv", "delay_ms,lost\n1,0\n");
  EXPECT_THAT(error_of("delay 5ms trace ok.csv", ParseOptions{dir, {}}), HasSubstr("conflicts"));
  EXPECT_THAT(error_of("trace ok.csv loss 1%", ParseOptions{dir, {}}), HasSubstr("lost"));
}

TEST(Schedule, ParsesAndValidates) {
  const auto s = parse_schedule({{0.0, "delay 0ms"}, {10.0, "delay 500ms"}});
  ASSERT_EQ(s.entries.size(), 2U);
  EXPECT_EQ(s.entries[1].spec.delay_ns, 500'000'000);
  EXPECT_NO_THROW(validate_schedule(Schedule::constant(parse_netem("loss 1%"))));
}

TEST(Schedule, OutOfOrderTimesAreRejectedWithBothTimes) {
  try {
    parse_schedule({{0.0, ""}, {10.0, "delay 1ms"}, {5.0, "delay 2ms"}});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("schedule[2].t_s = 5"));
    EXPECT_THAT(e.what(), HasSubstr("schedule[1].t_s = 10"));
    EXPECT_THAT(e.what(), HasSubstr("strictly increasing"));
  }
  EXPECT_THROW(parse_schedule({{1.0, ""}, {1.0, ""}}), core::ConfigError);
  EXPECT_THROW(parse_schedule({{-1.0, ""}}), core::ConfigError);
  EXPECT_THROW(parse_schedule({}), core::ConfigError);
  try {
    parse_schedule({{0.0, ""}, {1.0, "delay -1ms"}});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("schedule[1]"));
    EXPECT_THAT(e.what(), HasSubstr("'-1ms'"));
  }
}

}  // namespace
}  // namespace teleop::net
