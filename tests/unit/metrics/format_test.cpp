// format_summary: the summary says how the run ended, its real duration, the netem words, the
// rejected share with its cause, every fault with time and cause, and whether DDS Security was on.
#include "teleop/metrics/format.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace teleop::metrics {
namespace {

using nlohmann::json;
using testing::HasSubstr;

json sample() {
  return json::parse(R"({
    "scheme": "pid_coupling", "virtual": false, "duration_s": 10, "run_s": 2.461,
    "cycles": {"master": 2461, "slave": 2460},
    "tracking": {"rms": 0.1, "max": 0.2, "unit": "rad"},
    "rtt_ms": {"p50": 1, "p99": 2, "max": 3},
    "one_way_ms": {"m2s": {"p50": 87.33, "p99": 99}, "s2m": {"p50": 0.5, "p99": 1}},
    "one_way_ms_all": {"m2s": {"p50": 100.1, "p99": 120}, "s2m": {"p50": 0.5, "p99": 1}},
    "arrivals": {"m2s": {"arrivals": 5000, "accepted": 902, "rejected": 4098, "rejected_share": 0.8196,
                          "rejected_by_cause": {"old_sequence": 4098}}, "s2m": null},
    "loss": {"m2s": 0, "s2m": 0}, "overruns": {"master": 0, "slave": 0},
    "faults": [{"t_s": 2.1, "node": "master", "cause": "engaged->safe: stale_timeout"}],
    "netem_words": {"m2s": "delay 100ms 10ms 25% distribution normal", "s2m": ""},
    "security": true,
    "completed": false, "ended": {"how": "interrupted", "detail": "run interrupted by the user (signal) at 2.50 s of 10 s"},
    "stable": true, "stability_reason": "bounded"})");
}

TEST(FormatSummary, ExplainsTheRun) {
  const std::string s = format_summary(sample(), "/tmp/x");
  EXPECT_THAT(s, HasSubstr("2.461 s of 10 s"));
  EXPECT_THAT(s, HasSubstr("INTERRUPTED by the user"));
  EXPECT_THAT(s, HasSubstr("m2s \"delay 100ms 10ms 25% distribution normal\", s2m \"none\""));
  EXPECT_THAT(s, HasSubstr("DDS Security on"));
  EXPECT_THAT(s, HasSubstr("rejected  m2s 82 % of 5000 arrivals: old_sequence 4098 (arrived after a newer sample"));
  EXPECT_THAT(s, HasSubstr("m2s p50 100.1 ms"));
  EXPECT_THAT(s, HasSubstr("(all arrivals)"));
  EXPECT_THAT(s, HasSubstr("2.1 s master engaged->safe: stale_timeout"));
}

TEST(FormatSummary, CompletedRunKeepsPlannedDuration) {
  json m = sample();
  m["run_s"] = 10.0;
  m["ended"] = {{"how", "completed"}};
  const std::string s = format_summary(m, "/tmp/x");
  EXPECT_THAT(s, HasSubstr(", 10 s, "));
  EXPECT_THAT(s, HasSubstr("ended     completed"));
}

}  // namespace
}  // namespace teleop::metrics
