// bench-view: does the web view (runner/view.hpp) slow the control loop? PeriodicLoop wake-up
// lateness at 1 kHz in alternating blocks: with a ViewServer following a run directory that a
// writer thread appends node rows to (as a node's CsvLogger does), plus a browser-like client
// (the page's /api/samples every 50 ms and an /events stream), against the same loop with the same
// writer and no view (the baseline, measured in the same run). Target (issue 15): the view changes
// the loop's p99 lateness by less than 10 %.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/node/node.hpp"
#include "teleop/runner/view.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace core = teleop::core;
namespace fs = std::filesystem;

namespace {

// Appends rows to DIR/master.csv and DIR/slave.csv at `rate_hz`, flushing every 20 ms.
void write_logs(const std::string& dir, double rate_hz, const std::atomic<bool>& stop) {
  std::ofstream m(dir + "/master.csv"), s(dir + "/slave.csv");
  const auto& cols = teleop::node::Node::columns();
  for (std::size_t i = 0; i < cols.size(); ++i) {
    m << (i ? "," : "") << cols[i];
    s << (i ? "," : "") << cols[i];
  }
  m << "\n";
  s << "\n";
  const std::int64_t t0 = core::mono_ns();
  std::uint64_t k = 0;
  while (!stop.load()) {
    const std::int64_t now = core::mono_ns();
    const auto due = static_cast<std::uint64_t>(static_cast<double>(now - t0) * 1e-9 * rate_hz);
    for (; k < due; ++k) {
      const double t = static_cast<double>(k) / rate_hz;
      for (std::ofstream* f : {&m, &s}) {
        for (std::size_t i = 0; i < cols.size(); ++i) {
          double v = 0;
          if (i <= 1) v = t;
          if (i == 2) v = 2;
          if (i == 3) v = std::sin(t);
          *f << (i ? "," : "") << v;
        }
        *f << "\n";
      }
    }
    m.flush();
    s.flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-view: loop lateness with and without the web view (same run, alternating blocks)"};
  double seconds = 10.0;
  int block_ms = 1000;
  bool json = false, no_rt = false;
  app.add_option("--seconds", seconds, "measured time per kind (total twice this)")->check(CLI::PositiveNumber);
  app.add_option("--block-ms", block_ms, "length of one alternation block")->check(CLI::Range(100, 600000));
  app.add_flag("--no-rt", no_rt, "SCHED_OTHER (no SCHED_FIFO / mlockall)");
  app.add_flag("--json", json, "end with one JSON line");
  CLI11_PARSE(app, argc, argv);

  core::RealtimeOptions rt;
  if (no_rt) {
    rt.fifo = false;
    rt.lock_memory = false;
  }
  const core::RealtimeReport rep = core::apply_realtime(rt);
  if (!rep.ok()) std::fprintf(stderr, "warning: %s\n", rep.warning.c_str());

  char tmpl[] = "/tmp/bench-view-XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  const std::string dir = tmpl;
  std::atomic<bool> stop_writer{false};
  std::thread writer(write_logs, dir, 1000.0, std::cref(stop_writer));

  const double rate_hz = 1000.0;
  core::PeriodicLoop loop(rate_hz);
  const auto total = static_cast<std::uint64_t>(seconds * rate_hz);
  const auto block = static_cast<std::uint64_t>(block_ms * 1e-3 * rate_hz);
  std::vector<double> lat_view, lat_base;
  lat_view.reserve(total);
  lat_base.reserve(total);
  volatile std::uint64_t sink = 0;
  std::uint64_t served = 0;
  auto run_block = [&](std::vector<double>& into, std::uint64_t n) {
    loop.run([&](const core::Tick& t) {
      into.push_back(static_cast<double>(t.lateness_ns) * 1e-3);
      sink = sink + t.cycle * 2654435761u;
      return t.cycle + 1 < n;
    });
  };
  int rc = 0;
  try {
    for (std::uint64_t done = 0; done < total;) {
      const std::uint64_t n = std::min(block, total - done);
      {
        teleop::runner::ViewServer view(dir, 0);
        view.start();
        std::atomic<bool> stop_client{false};
        std::thread client([&, port = view.port()] {
          httplib::Client c("127.0.0.1", port);
          httplib::Client es("127.0.0.1", port);
          std::thread sse([&] {
            es.Get("/events?step=10", [&](const char*, std::size_t) { return !stop_client.load(); });
          });
          long since_m = -1, since_s = -1;
          while (!stop_client.load()) {
            auto r = c.Get(("/api/samples?step=10&since_master=" + std::to_string(since_m) + "&since_slave=" +
                            std::to_string(since_s)).c_str());
            if (r && r->status == 200) {
              ++served;
              const auto j = nlohmann::json::parse(r->body, nullptr, false);
              if (j.is_object()) {
                since_m = j["master"]["last_index"].get<long>();
                since_s = j["slave"]["last_index"].get<long>();
              }
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
          }
          sse.join();
        });
        // Measure the view following a run, not its start (reading the log so far, binding): in
        // use it starts once, before the nodes.
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        run_block(lat_view, n);
        stop_client.store(true);
        view.stop();
        client.join();
      }
      run_block(lat_base, n);
      done += n;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-view: %s\n", e.what());
    rc = 1;
  }
  stop_writer.store(true);
  writer.join();
  fs::remove_all(dir);
  if (rc) return rc;

  const std::vector<double> qs{0.5, 0.99, 1.0};
  const auto pv = core::percentiles(lat_view, qs);
  const auto pb = core::percentiles(lat_base, qs);
  const double r99 = pb[1] > 0 ? pv[1] / pb[1] : NAN;
  const bool met = std::isfinite(r99) && std::abs(r99 - 1.0) < 0.10;
  std::printf("bench-view: 1000 Hz, %.1f s per kind, alternating %d ms blocks, policy %s, %llu page requests served\n",
              seconds, block_ms, rep.policy_string().c_str(), static_cast<unsigned long long>(served));
  std::printf("%-22s %8s %10s %10s %10s\n", "loop", "cycles", "p50_us", "p99_us", "max_us");
  std::printf("%-22s %8zu %10.2f %10.2f %10.2f\n", "with the view", lat_view.size(), pv[0], pv[1], pv[2]);
  std::printf("%-22s %8zu %10.2f %10.2f %10.2f\n", "baseline (no view)", lat_base.size(), pb[0], pb[1], pb[2]);
  std::printf("%-22s %8s %10.3f %10.3f\n", "ratio view/base", "", pb[0] > 0 ? pv[0] / pb[0] : NAN, r99);
  std::printf("target |p99 ratio - 1| < 0.10: %s\n", met ? "met" : "NOT met");
  if (json) {
    std::printf("{\"bench\":\"view\",\"project\":{\"p50_us\":%.3f,\"p99_us\":%.3f,\"max_us\":%.3f,\"served\":%llu},"
                "\"baseline\":{\"p50_us\":%.3f,\"p99_us\":%.3f,\"max_us\":%.3f},\"ratio\":{\"p99\":%.4f}}\n",
                pv[0], pv[1], pv[2], static_cast<unsigned long long>(served), pb[0], pb[1], pb[2], r99);
  }
  return met && served > 0 ? 0 : 1;
}
