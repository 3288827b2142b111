// bench-virtual: how much faster than real time the virtual-time runner is, and how long a big
// delay sweep takes.
//  (a) The SCARA experiment (examples/scara_pid.yaml, 1 kHz both nodes) for --sim-s simulated
//      seconds in virtual time, in this process, the way `teleop run --virtual` does it (logs and
//      metrics.json included); speed = simulated s / wall s. Baseline, same run: the same config
//      live (`teleop run` next to this binary: three processes over DDS) for --live-s seconds;
//      its speed = live-s / wall s (below 1: start-up, discovery and the stop handshake).
//      ratio.virtual_over_live = virtual speed / live speed. Target >= 200.
//  (b) A --points-point delay sweep (one-way delay 0 ... 1.5 s both directions) of --sweep-s runs
//      with --jobs jobs, wall time. Baseline, same run: the serial estimate points x (wall of one
//      such run, measured here). Target < 60 s for 100 points of 30 s on 2 cores.
// --quick: 10 s simulated, 2 s live, 10 points of 10 s.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "teleop/core/time.hpp"
#include "teleop/runner/run.hpp"
#include "teleop/runner/sweep.hpp"

namespace fs = std::filesystem;
namespace runner = teleop::runner;
namespace setup = teleop::setup;
namespace core = teleop::core;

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

double cpu_now_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

/// Wall and CPU seconds (this process, all threads) of f: on a shared machine the wall time also
/// counts waiting for a core, the CPU time does not.
struct Timing {
  double wall_s = 0, cpu_s = 0;
};
Timing time_of(const std::function<void()>& f) {
  const double c0 = cpu_now_s();
  const std::int64_t t0 = core::mono_ns();
  f();
  return {core::ns_to_s(core::mono_ns() - t0), cpu_now_s() - c0};
}

/// One virtual run as `teleop run --virtual` does it; the best wall and CPU time of `reps`.
Timing virtual_run_s(const std::string& config, double sim_s, const std::vector<std::string>& extra,
                     const std::string& dir, int reps) {
  std::vector<std::string> ov = {"experiment.duration_s=" + std::to_string(sim_s)};
  ov.insert(ov.end(), extra.begin(), extra.end());
  runner::RunRequest rr;
  rr.config_path = config;
  rr.overrides = ov;
  rr.out_dir = dir;
  rr.is_virtual = true;
  rr.quiet = true;
  const auto cfg = runner::load_for_run(rr);
  Timing best{1e300, 1e300};
  for (int i = 0; i < reps; ++i) {
    const Timing t = time_of([&] { (void)runner::run_experiment(rr, cfg); });
    best.wall_s = std::min(best.wall_s, t.wall_s);
    best.cpu_s = std::min(best.cpu_s, t.cpu_s);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-virtual: virtual-time speed vs a live run, and the wall time of a delay sweep"};
  std::string config = default_config();
  double sim_s = 30, live_s = 5, sweep_s = 30;
  int points = 100, jobs = 2, reps = 3;
  bool quick = false, json = false, no_live = false;
  app.add_option("--config", config, "experiment file (default: examples/scara_pid.yaml)");
  app.add_option("--sim-s", sim_s, "simulated seconds of the virtual run (a)")->check(CLI::PositiveNumber);
  app.add_option("--live-s", live_s, "seconds of the live baseline run (a)")->check(CLI::PositiveNumber);
  app.add_option("--points", points, "points of the sweep (b)")->check(CLI::Range(1, 100000));
  app.add_option("--sweep-s", sweep_s, "duration of each sweep point (b)")->check(CLI::PositiveNumber);
  app.add_option("--jobs", jobs, "sweep jobs (b)")->check(CLI::Range(1, 256));
  app.add_option("--reps", reps, "virtual runs in (a), best taken")->check(CLI::Range(1, 100));
  app.add_flag("--no-live", no_live, "skip the live baseline (no DDS available)");
  app.add_flag("--quick", quick, "small version: 10 s simulated, 2 s live, 10 points of 10 s");
  app.add_flag("--json", json, "end with one JSON line");
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    sim_s = 10;
    live_s = 2;
    points = 10;
    sweep_s = 10;
  }
  char tmpl[] = "/tmp/bench-virtual-XXXXXX";
  const fs::path tmp = mkdtemp(tmpl);

  try {
    // (a) virtual speed, direct link and 100 ms each way.
    const Timing vt = virtual_run_s(config, sim_s, {}, (tmp / "virtual").string(), reps);
    const double v_wall = vt.wall_s, v_cpu = vt.cpu_s;
    const double vd_wall = virtual_run_s(config, sim_s,
                                         {"network.m2s=delay 100ms", "network.s2m=delay 100ms",
                                          "master.stale_timeout_ms=1000", "slave.stale_timeout_ms=1000"},
                                         (tmp / "virtual_delay").string(), reps)
                               .wall_s;
    const double v_speed = sim_s / v_wall, vd_speed = sim_s / vd_wall;

    double l_wall = 0, l_speed = 0;
    int l_rc = -1;
    if (!no_live) {
      const std::string cmd = "'" + (exe_dir() / "teleop").string() + "' run '" + config + "' --out '" +
                              (tmp / "live").string() + "' --duration " + std::to_string(live_s) + " --quiet >'" +
                              (tmp / "live.log").string() + "' 2>&1";
      l_wall = time_of([&] { l_rc = std::system(cmd.c_str()); }).wall_s;
      l_speed = live_s / l_wall;
      if (!fs::exists(tmp / "live/metrics.json")) {
        std::fprintf(stderr, "bench-virtual: the live baseline run failed (status %d); see below, or use --no-live\n", l_rc);
        std::ifstream in(tmp / "live.log");
        std::fprintf(stderr, "%s\n", std::string(std::istreambuf_iterator<char>(in), {}).c_str());
        l_speed = 0;
      }
    }

    // (b) the sweep: one-way delay 0 ... 1.5 s, `points` values.
    const double one_s = virtual_run_s(config, sweep_s,
                                       {"network.m2s=delay 750ms", "network.s2m=delay 750ms",
                                        "master.stale_timeout_ms=2000", "slave.stale_timeout_ms=2000"},
                                       (tmp / "one").string(), 1)
                           .wall_s;
    const std::string sweep = (tmp / "sweep.yaml").string();
    {
      std::ofstream f(sweep);
      f << "base: " << config << "\nset: {experiment.duration_s: " << sweep_s
        << ", master.stale_timeout_ms: 2000, slave.stale_timeout_ms: 2000}\naxes:\n  - name: one_way_delay_ms\n"
           "    values: [";
      for (int i = 0; i < points; ++i) f << (i ? ", " : "") << (points > 1 ? 1500.0 * i / (points - 1) : 0.0);
      f << "]\n    set: {network.m2s: \"delay {}ms\", network.s2m: \"delay {}ms\"}\n";
    }
    runner::SweepRequest sr;
    sr.sweep_path = sweep;
    sr.out_dir = (tmp / "sweep").string();
    sr.jobs = jobs;
    sr.quiet = true;
    std::atomic<bool> stop{false};
    int s_rc = -1;
    const Timing st = time_of([&] { s_rc = runner::run_sweep(sr, &stop); });
    const double s_wall = st.wall_s, s_cpu = st.cpu_s;
    const double serial = one_s * points;

    std::printf("bench-virtual (%s)\n", config.c_str());
    std::printf("  %-44s %12s %12s\n", "", "wall s", "x real time");
    std::printf("  %-44s %12.3f %12.1f\n", ("(a) virtual, " + std::to_string(static_cast<int>(sim_s)) + " s, direct").c_str(),
                v_wall, v_speed);
    std::printf("  %-44s %12.3f %12.1f\n",
                ("(a) virtual, " + std::to_string(static_cast<int>(sim_s)) + " s, 100 ms each way").c_str(), vd_wall,
                vd_speed);
    std::printf("  %-44s %12.3f %12.1f   (CPU time of the run)\n", "(a) virtual, direct, CPU s", v_cpu, sim_s / v_cpu);
    if (!no_live) {
      std::printf("  %-44s %12.3f %12.3f\n",
                  ("(a) live baseline, " + std::to_string(static_cast<int>(live_s)) + " s (teleop run)").c_str(), l_wall,
                  l_speed);
      std::printf("  virtual / live speed: %.0fx (target >= 200x)\n", l_speed > 0 ? v_speed / l_speed : 0.0);
    }
    std::printf("  %-44s %12.3f\n",
                ("(b) sweep " + std::to_string(points) + " x " + std::to_string(static_cast<int>(sweep_s)) +
                 " s, --jobs " + std::to_string(jobs))
                    .c_str(),
                s_wall);
    std::printf("  %-44s %12.3f   (CPU s, all jobs)\n", "(b) sweep CPU", s_cpu);
    std::printf("  %-44s %12.3f   (parallel speed-up %.2f; exit %d)\n", "(b) baseline: points x one run, serial", serial,
                serial / s_wall, s_rc);
    if (points == 100 && sweep_s == 30) std::printf("  target: < 60 s on 2 cores\n");

    if (json) {
      nlohmann::json j;
      j["bench"] = "virtual";
      j["project"] = {{"virtual_wall_s", v_wall},
                      {"virtual_speed_x", v_speed},
                      {"virtual_cpu_s", v_cpu},
                      {"virtual_speed_cpu_x", sim_s / v_cpu},
                      {"virtual_delay100_wall_s", vd_wall},
                      {"virtual_delay100_speed_x", vd_speed},
                      {"simulated_s", sim_s},
                      {"sweep_wall_s", s_wall},
                      {"sweep_cpu_s", s_cpu},
                      {"sweep_points", points},
                      {"sweep_point_s", sweep_s},
                      {"sweep_jobs", jobs},
                      {"sweep_exit", s_rc}};
      j["baseline"] = {{"live_wall_s", no_live ? nlohmann::json(nullptr) : nlohmann::json(l_wall)},
                       {"live_s", live_s},
                       {"live_speed_x", l_speed > 0 ? nlohmann::json(l_speed) : nlohmann::json(nullptr)},
                       {"sweep_serial_estimate_s", serial},
                       {"one_point_wall_s", one_s}};
      j["ratio"] = {{"virtual_over_live", l_speed > 0 ? nlohmann::json(v_speed / l_speed) : nlohmann::json(nullptr)},
                  {"virtual_cpu_over_live", l_speed > 0 ? nlohmann::json(sim_s / v_cpu / l_speed) : nlohmann::json(nullptr)},
                    {"sweep_speedup", serial / s_wall}};
      std::printf("%s\n", j.dump().c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-virtual: %s\n", e.what());
    fs::remove_all(tmp);
    return 2;
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  return 0;
}
