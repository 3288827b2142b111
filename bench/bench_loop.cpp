// bench-loop: wake-up lateness of core::PeriodicLoop against a bare clock_nanosleep(TIMER_ABSTIME)
// loop, both on the same thread with the same apply_realtime() settings (policy, priority, memory
// lock, timer slack, affinity). The two run in alternating blocks (--block-ms), so a burst of load
// from other users of the machine hits both alike. Lateness = wake time - deadline, both
// CLOCK_MONOTONIC; percentiles are computed exactly from every sample, with the same function for
// both. Target (issue "Foundation"): project p99 <= 1.2 x bare p99 (--target-p99-ratio).
// --skip-baseline runs the project loop only (and exits 1: no ratio).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <ctime>
#include <cstdio>
#include <string>
#include <vector>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "machine.hpp"
#include "verdict.hpp"

namespace core = teleop::core;

namespace {

struct Summary {
  double p50_us = 0, p99_us = 0, max_us = 0;
  std::size_t n = 0;
};

Summary summarize(const std::vector<double>& lat_us) {
  Summary s;
  s.n = lat_us.size();
  const std::vector<double> qs{0.5, 0.99, 1.0};
  const auto p = core::percentiles(lat_us, qs);
  s.p50_us = p[0];
  s.p99_us = p[1];
  s.max_us = p[2];
  return s;
}

// The "trivial body" both loops run: enough work that the compiler cannot remove it.
inline void trivial_work(std::uint64_t cycle, volatile std::uint64_t& sink) { sink = sink + cycle * 2654435761u; }

// The baseline: what a user would write by hand: no statistics, no stop flag, no Tick, no callable.
std::uint64_t bare_loop(std::int64_t period_ns, std::uint64_t cycles, std::vector<double>& lat_us,
                        volatile std::uint64_t& sink) {
  std::uint64_t overruns = 0;
  std::int64_t deadline = core::mono_ns() + period_ns;
  for (std::uint64_t i = 0; i < cycles; ++i) {
    const timespec ts = core::to_timespec(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t woke = core::mono_ns();
    lat_us.push_back(static_cast<double>(woke - deadline) * 1e-3);  // capacity reserved: no allocation
    trivial_work(i, sink);
    // Same skip-ahead as PeriodicLoop, so that after a stall neither loop scores a burst of
    // "late" catch-up cycles the other does not: the comparison measures overhead only.
    const std::int64_t done = core::mono_ns();
    deadline += period_ns;
    if (done > deadline) {
      deadline += ((done - deadline) / period_ns + 1) * period_ns;
      ++overruns;
    }
  }
  return overruns;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-loop: PeriodicLoop wake-up lateness vs a bare clock_nanosleep loop"};
  double seconds = 5.0;
  double rate_hz = 1000.0;
  int block_ms = 500;
  double target_p99_ratio = 1.2;
  teleop::bench::CommonFlags flags;
  teleop::bench::CpuLatencyFlag cpu_latency_flag;
  bool no_rt = false;
  core::RealtimeOptions rt;
  app.add_option("--seconds", seconds, "measured time per loop kind (total run is twice this)")->check(CLI::PositiveNumber);
  app.add_option("--rate-hz", rate_hz, "loop rate")->check(CLI::Range(1.0, 100000.0));
  app.add_option("--block-ms", block_ms, "length of one alternation block")->check(CLI::Range(1, 600000));
  app.add_option("--priority", rt.priority, "SCHED_FIFO priority")->check(CLI::Range(1, 99));
  app.add_option("--cpu", rt.cpu, "pin to this CPU (-1: no pinning)");
  app.add_option("--timer-slack-ns", rt.timer_slack_ns, "PR_SET_TIMERSLACK (<= 0: leave alone)");
  app.add_flag("--no-rt", no_rt, "do not request SCHED_FIFO / mlockall (both loops SCHED_OTHER)");
  app.add_option("--target-p99-ratio", target_p99_ratio, "target: lateness p99 project/bare at most this");
  flags.add_to(app);
  cpu_latency_flag.add_to(app);
  CLI11_PARSE(app, argc, argv);
  const core::CpuLatencyRequest cpu_latency = cpu_latency_flag.hold();

  if (no_rt) {
    rt.fifo = false;
    rt.lock_memory = false;
  }
  const core::RealtimeReport rep = core::apply_realtime(rt);
  if (!rep.ok()) std::fprintf(stderr, "warning: %s\n", rep.warning.c_str());

  core::PeriodicLoop loop(rate_hz);
  const auto total_cycles = static_cast<std::uint64_t>(seconds * rate_hz + 0.5);
  const auto block_cycles = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(block_ms * 1e-3 * rate_hz + 0.5));
  std::vector<double> lat_project, lat_base;
  lat_project.reserve(total_cycles);
  lat_base.reserve(total_cycles);
  volatile std::uint64_t sink = 0;
  std::uint64_t overruns = 0, base_overruns = 0;

  for (std::uint64_t done = 0; done < total_cycles;) {
    const std::uint64_t n = std::min(block_cycles, total_cycles - done);
    const auto st = loop.run([&](const core::Tick& t) {
      lat_project.push_back(static_cast<double>(t.lateness_ns) * 1e-3);
      trivial_work(t.cycle, sink);
      return t.cycle + 1 < n;
    });
    overruns += st.overruns;
    if (!flags.skip_baseline) base_overruns += bare_loop(loop.period_ns(), n, lat_base, sink);
    done += n;
  }

  const Summary p = summarize(lat_project);
  const Summary b = summarize(lat_base);
  teleop::bench::Verdict v("loop", flags);
  if (flags.skip_baseline) v.baseline_missing("bare clock_nanosleep loop", "skipped (--skip-baseline)");
  const double nan = teleop::bench::kNotMeasured;
  const double r50 = v.ratio("lateness_p50_project_over_bare", p.p50_us, b.n ? b.p50_us : nan);
  const double r99 = v.ratio("lateness_p99_project_over_bare", p.p99_us, b.n ? b.p99_us : nan);
  v.target("lateness_p99_project_over_bare", r99, teleop::bench::Cmp::AtMost, target_p99_ratio);
  const std::string policy = rep.policy_string() + (rep.memory_locked ? "+mlock" : "") +
                             (rep.affinity_applied ? "+cpu" + std::to_string(rep.cpu) : "");

  std::printf("bench-loop: %.0f Hz, %.1f s per loop kind, alternating %d ms blocks, policy %s, timer slack %ld ns, %s\n",
              rate_hz, seconds, block_ms, policy.c_str(), rep.timer_slack_ns, cpu_latency.describe().c_str());
  std::printf("%-22s %8s %10s %10s %10s %9s\n", "loop", "cycles", "p50_us", "p99_us", "max_us", "overruns");
  std::printf("%-22s %8zu %10.2f %10.2f %10.2f %9llu\n", "project PeriodicLoop", p.n, p.p50_us, p.p99_us, p.max_us,
              static_cast<unsigned long long>(overruns));
  if (b.n) {
    std::printf("%-22s %8zu %10.2f %10.2f %10.2f %9llu\n", "baseline bare sleep", b.n, b.p50_us, b.p99_us, b.max_us,
                static_cast<unsigned long long>(base_overruns));
    std::printf("%-22s %8s %10.3f %10.3f\n", "ratio project/bare", "", r50, r99);
  }
  v.project = {{"p50_us", p.p50_us}, {"p99_us", p.p99_us}, {"max_us", p.max_us}, {"cycles", p.n},
               {"overruns", overruns}, {"policy", policy}, {"rate_hz", rate_hz},
               {"cpu_latency", cpu_latency.describe()}};
  if (b.n) {
    v.baseline = {{"p50_us", b.p50_us}, {"p99_us", b.p99_us}, {"max_us", b.max_us}, {"cycles", b.n},
                  {"overruns", base_overruns}};
  }
  return v.finish();
}
