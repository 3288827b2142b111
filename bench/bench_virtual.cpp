// bench-virtual: how much faster than real time the virtual-time runner is, and how long a big
// delay sweep takes.
//  (a) Wall time per simulated second of the SCARA experiment (examples/scara_pid.yaml, 1 kHz both
//      nodes), project = `teleop run --virtual` (one process, virtual time), baseline = the same
//      config live (`teleop run`: three processes over DDS). Both sides are measured the same way:
//      the same command line but for --virtual, each run a child process timed from start to
//      exit, --reps runs at duration D and --reps at D/5 (D = --sim-s virtual, --live-s live),
//      the median of each, and the slope (median(D) - median(D/5)) / (D - D/5): start-up
//      (process start, config, discovery, stop handshake) cancels out on both sides alike, and is
//      printed as the intercept. ratio wall_per_sim_s_project_over_live = virtual slope / live
//      slope (lower is better); target <= 1/200 (virtual at least 200x faster).
//  (b) A --points-point delay sweep (one-way delay 0 ... 1.5 s both directions) of --sweep-s runs
//      with --jobs jobs (in this process, as `teleop sweep` does), wall time. Baseline, same run:
//      the same sweep with one job. Target: 100 points of 30 s within 60 s on 2 cores (scaled by the
//      simulated seconds for other sizes); ratio sweep_wall_project_over_serial.
// --quick: 10 s simulated, 2 s live, 10 points of 10 s. Targets, verdict and exit code:
// bench/verdict.hpp (docs/benchmarks.md).
#include <CLI/CLI.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "teleop/core/time.hpp"
#include "teleop/runner/sweep.hpp"
#include "verdict.hpp"

namespace fs = std::filesystem;
namespace runner = teleop::runner;
namespace core = teleop::core;
namespace tb = teleop::bench;

namespace {

fs::path exe_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

/// examples/scara_pid.yaml, found from the build tree (build*/bin/ -> source root).
std::string default_config() {
  for (const fs::path& p : {exe_dir() / "../../examples/scara_pid.yaml", exe_dir() / "../examples/scara_pid.yaml",
                            fs::path("examples/scara_pid.yaml")}) {
    if (fs::exists(p)) return fs::canonical(p).string();
  }
  return "examples/scara_pid.yaml";
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return tb::kNotMeasured;
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// One side of (a): the slope and intercept of wall time against the run's duration.
struct Side {
  double wall_long_s = tb::kNotMeasured, wall_short_s = tb::kNotMeasured;
  double per_sim_s = tb::kNotMeasured;  ///< wall s per simulated (or live) s
  double startup_s = tb::kNotMeasured;  ///< the intercept
  std::string error;
};

/// `teleop run CONFIG --out DIR --duration D [--virtual] [--set ...] --quiet`, timed, `reps` times
/// at `long_s` and at long_s / 5, alternately.
Side time_side(const std::string& config, bool is_virtual, double long_s, int reps,
               const std::vector<std::string>& sets, const fs::path& dir) {
  Side side;
  const double short_s = long_s / 5.0;
  std::vector<double> w_long, w_short;
  fs::create_directories(dir);
  for (int i = 0; i < reps; ++i) {
    for (const double d : {long_s, short_s}) {
      const fs::path out = dir / ("run" + std::to_string(i) + (d == long_s ? "_long" : "_short"));
      std::string cmd = quoted((exe_dir() / "teleop").string()) + " run " + quoted(config) + " --out " +
                        quoted(out.string()) + " --duration " + std::to_string(d) + " --quiet";
      if (is_virtual) cmd += " --virtual";
      for (const auto& s : sets) cmd += " --set " + quoted(s);
      cmd += " >" + quoted(out.string() + ".log") + " 2>&1";
      const std::int64_t t0 = core::mono_ns();
      const int st = std::system(cmd.c_str());
      const double wall = core::ns_to_s(core::mono_ns() - t0);
      if (!fs::exists(out / "metrics.json")) {
        std::ifstream in(out.string() + ".log");
        side.error = std::string(is_virtual ? "virtual" : "live") + " run failed (status " +
                     std::to_string(WIFEXITED(st) ? WEXITSTATUS(st) : -1) + "): " +
                     std::string(std::istreambuf_iterator<char>(in), {});
        return side;
      }
      (d == long_s ? w_long : w_short).push_back(wall);
      fs::remove_all(out);
    }
  }
  side.wall_long_s = median(w_long);
  side.wall_short_s = median(w_short);
  side.per_sim_s = (side.wall_long_s - side.wall_short_s) / (long_s - short_s);
  side.startup_s = side.wall_short_s - side.per_sim_s * short_s;
  if (!(side.per_sim_s > 0)) {
    side.error = std::string(is_virtual ? "virtual" : "live") +
                 ": the long runs were not slower than the short ones (start-up noise larger than the run); give a "
                 "longer --sim-s / --live-s";
  }
  return side;
}

nlohmann::json side_json(const Side& s, double long_s) {
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  return {{"duration_s", long_s},
          {"wall_s_at_duration", num(s.wall_long_s)},
          {"wall_s_at_duration_over_5", num(s.wall_short_s)},
          {"wall_per_sim_s", num(s.per_sim_s)},
          {"speed_x", num(1.0 / s.per_sim_s)},
          {"startup_s", num(s.startup_s)}};
}

void print_side(const char* label, const Side& s, double long_s) {
  std::printf("  %-34s %8.1f %12.3f %12.3f %14.5f %10.1f %10.3f\n", label, long_s, s.wall_long_s, s.wall_short_s,
              s.per_sim_s, 1.0 / s.per_sim_s, s.startup_s);
}

std::string write_sweep(const fs::path& dir, const std::string& config, int points, double sweep_s) {
  const std::string sweep = (dir / "sweep.yaml").string();
  std::ofstream f(sweep);
  f << "base: " << config << "\nset: {experiment.duration_s: " << sweep_s
    << ", master.stale_timeout_ms: 2000, slave.stale_timeout_ms: 2000}\naxes:\n  - name: one_way_delay_ms\n"
       "    values: [";
  for (int i = 0; i < points; ++i) f << (i ? ", " : "") << (points > 1 ? 1500.0 * i / (points - 1) : 0.0);
  f << "]\n    set: {network.m2s: \"delay {}ms\", network.s2m: \"delay {}ms\"}\n";
  return sweep;
}

/// Wall seconds of the sweep with `jobs` jobs (its exit code in rc).
double time_sweep(const std::string& sweep, const fs::path& out, int jobs, int& rc) {
  runner::SweepRequest sr;
  sr.sweep_path = sweep;
  sr.out_dir = out.string();
  sr.jobs = jobs;
  sr.quiet = true;
  std::atomic<bool> stop{false};
  const std::int64_t t0 = core::mono_ns();
  rc = runner::run_sweep(sr, &stop);
  return core::ns_to_s(core::mono_ns() - t0);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-virtual: virtual-time speed vs a live run, and the wall time of a delay sweep"};
  std::string config = default_config();
  double sim_s = 30, live_s = 5, sweep_s = 30;
  int points = 100, jobs = 2, reps = 3;
  double target_speed_x = 200, target_sweep_s = 60;
  bool quick = false;
  tb::CommonFlags flags;
  app.add_option("--config", config, "experiment file (default: examples/scara_pid.yaml)");
  app.add_option("--sim-s", sim_s, "longer duration of the virtual runs (a); the shorter is a fifth")
      ->check(CLI::PositiveNumber);
  app.add_option("--live-s", live_s, "longer duration of the live baseline runs (a); the shorter is a fifth")
      ->check(CLI::PositiveNumber);
  app.add_option("--points", points, "points of the sweep (b)")->check(CLI::Range(1, 100000));
  app.add_option("--sweep-s", sweep_s, "duration of each sweep point (b)")->check(CLI::PositiveNumber);
  app.add_option("--jobs", jobs, "sweep jobs (b)")->check(CLI::Range(1, 256));
  app.add_option("--reps", reps, "runs per duration and side in (a), median taken")->check(CLI::Range(1, 100));
  app.add_option("--target-speed-x", target_speed_x,
                 "target (a): virtual at least this many times faster than live (ratio <= 1/this)")
      ->check(CLI::PositiveNumber);
  app.add_option("--target-sweep-s", target_sweep_s,
                 "target (b): wall seconds for 100 points of 30 s (scaled by the simulated seconds)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--quick", quick, "small version: 10 s simulated, 2 s live, 10 points of 10 s");
  flags.add_to(app);
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    sim_s = 10;
    live_s = 2;
    points = 10;
    sweep_s = 10;
  }
  char tmpl[] = "/tmp/bench-virtual-XXXXXX";
  if (!mkdtemp(tmpl)) {
    std::fprintf(stderr, "bench-virtual: cannot create a temporary directory\n");
    return 1;
  }
  const fs::path tmp = tmpl;
  tb::Verdict v("virtual", flags);
  try {
    const std::vector<std::string> delay100 = {"network.m2s=delay 100ms", "network.s2m=delay 100ms",
                                               "master.stale_timeout_ms=1000", "slave.stale_timeout_ms=1000"};
    const Side virt = time_side(config, true, sim_s, reps, {}, tmp / "virtual");
    const Side virt_d = time_side(config, true, sim_s, reps, delay100, tmp / "virtual_delay");
    Side live;
    if (flags.skip_baseline) {
      v.baseline_missing("live run", "skipped (--skip-baseline)");
    } else {
      live = time_side(config, false, live_s, reps, {}, tmp / "live");
      if (!live.error.empty()) v.baseline_missing("live run", live.error);
    }
    if (!virt.error.empty()) v.project_failed(virt.error);
    if (!virt_d.error.empty()) v.project_failed("100 ms each way: " + virt_d.error);

    const std::string sweep = write_sweep(tmp, config, points, sweep_s);
    int s_rc = -1, b_rc = -1;
    const double s_wall = time_sweep(sweep, tmp / "sweep", jobs, s_rc);
    if (s_rc != 0) v.project_failed("sweep exited " + std::to_string(s_rc));
    double serial = tb::kNotMeasured;
    if (flags.skip_baseline) {
      v.baseline_missing("one-job sweep", "skipped (--skip-baseline)");
    } else {
      serial = time_sweep(sweep, tmp / "sweep_serial", 1, b_rc);
      if (b_rc != 0) v.baseline_missing("one-job sweep", "exited " + std::to_string(b_rc));
    }

    std::printf("bench-virtual (%s), %d run(s) per duration and side, median; slope = wall s per simulated s\n",
                config.c_str(), reps);
    std::printf("  %-34s %8s %12s %12s %14s %10s %10s\n", "(a)", "D s", "wall(D) s", "wall(D/5) s", "wall/sim s",
                "x real", "start-up s");
    print_side("virtual, direct", virt, sim_s);
    print_side("virtual, 100 ms each way", virt_d, sim_s);
    if (!flags.skip_baseline) print_side("live baseline (teleop run)", live, live_s);
    const double r_speed = v.ratio("wall_per_sim_s_project_over_live", virt.per_sim_s, live.per_sim_s);
    std::printf("  ratio virtual/live wall per simulated s: %.5f (%.0fx faster)\n", r_speed, 1.0 / r_speed);
    v.target("wall_per_sim_s_project_over_live", r_speed, tb::Cmp::AtMost, 1.0 / target_speed_x);

    const double sweep_limit = target_sweep_s * (points * sweep_s) / (100.0 * 30.0);
    std::printf("  (b) sweep %d x %g s, --jobs %d: %.3f s; baseline --jobs 1: %.3f s\n", points, sweep_s, jobs, s_wall,
                serial);
    const double r_sweep = v.ratio("sweep_wall_project_over_serial", s_wall, serial);
    std::printf("  ratio jobs %d / jobs 1: %.3f\n", jobs, r_sweep);
    v.target("sweep_wall_s", s_rc == 0 ? s_wall : tb::kNotMeasured, tb::Cmp::AtMost, sweep_limit);

    v.project = {{"virtual", side_json(virt, sim_s)},
                 {"virtual_delay100", side_json(virt_d, sim_s)},
                 {"reps", reps},
                 {"sweep_wall_s", s_wall},
                 {"sweep_points", points},
                 {"sweep_point_s", sweep_s},
                 {"sweep_jobs", jobs},
                 {"sweep_exit", s_rc}};
    nlohmann::json b = {{"live", side_json(live, live_s)},
                        {"sweep_serial_wall_s", std::isfinite(serial) ? nlohmann::json(serial) : nlohmann::json(nullptr)}};
    if (v.baseline.contains("error")) b["error"] = v.baseline["error"];
    v.baseline = b;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-virtual: %s\n", e.what());
    std::error_code ec;
    fs::remove_all(tmp, ec);
    return 2;
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  return v.finish();
}
