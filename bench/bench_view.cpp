// bench-view: does the live view slow the control loop? A 1 kHz loop that does a node's DDS work
// each cycle (take the peer's samples, write its own State; the peer is a second participant in a
// thread doing the same) is measured — PeriodicLoop wake-up lateness — with the view beside it (a
// ViewServer with its DDS feed joined to the pair's session, plus a browser-like client: the
// page's /api/samples every 50 ms and an /events stream) and without it (the baseline).
//
// Sound on a loaded, shared machine: the two kinds run in pairs of blocks, the order alternating
// (with/without, without/with, ...) so that drift in the machine's load hits both alike; each pair
// gives one ratio p99(with)/p99(without); the figure is the MEDIAN of the per-pair ratios, with
// their spread (quartiles, min, max) and the pooled p99s beside it. The view is created before
// and destroyed after each "with" block; every block, either kind, starts after the same idle
// --settle-ms (the view's start-up and discovery, the previous view's teardown, are not measured).
// --mode csv measures the log-following view instead (the testbed / DDS Security fallback): a
// writer thread appends node rows to a run directory in both kinds of blocks.
// Target (issue 15): |median ratio - 1| < 0.10. Exit 1 when missed or when the view saw no samples.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/node/node.hpp"
#include "teleop/runner/view.hpp"
#include "verdict.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace core = teleop::core;
namespace dds = teleop::dds;
namespace fs = std::filesystem;

namespace {

// Appends rows to DIR/master.csv and DIR/slave.csv at `rate_hz`, flushing every 20 ms (--mode csv).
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
    const auto due = static_cast<std::uint64_t>(static_cast<double>(core::mono_ns() - t0) * 1e-9 * rate_hz);
    for (; k < due; ++k) {
      const double t = static_cast<double>(k) / rate_hz;
      for (std::ofstream* f : {&m, &s}) {
        for (std::size_t i = 0; i < cols.size(); ++i) *f << (i ? "," : "") << (i <= 1 ? t : i == 2 ? 2.0 : i == 3 ? std::sin(t) : 0.0);
        *f << "\n";
      }
    }
    m.flush();
    s.flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// One side of the pair: its participant, writer and reader, and the echo fields a node keeps.
struct Side {
  dds::Participant pp;
  dds::Topic<teleop_msg_State> topic;
  dds::Writer<teleop_msg_State> w;
  dds::Reader<teleop_msg_State> r;
  std::vector<teleop_msg_State> in;
  core::StateMsg last_remote;
  std::int64_t last_recv_ns = 0;
  std::uint64_t seq = 0;
  Side(std::uint32_t domain, const std::string& xml, const dds::QosProfile& q, const std::string& tx, const std::string& rx)
      : pp(domain, xml), topic(pp, "teleop_state"), w(pp, topic, q, tx), r(pp, topic, q, rx) {
    in.reserve(256);
  }
  // A node's DDS work in one cycle: take what arrived, publish the own state with the echo.
  void cycle(std::int64_t now, std::uint64_t session) {
    in.clear();
    r.take_all(in);
    if (!in.empty()) {
      last_remote = dds::from_dds(in.back());
      last_recv_ns = now;
    }
    core::StateMsg m;
    m.hdr.seq = ++seq;
    m.hdr.session_id = session;
    m.hdr.t_mono_ns = now;
    m.hdr.echo_seq = last_remote.hdr.seq;
    m.hdr.echo_t_mono_ns = last_remote.hdr.t_mono_ns;
    m.hdr.echo_hold_ns = last_remote.hdr.seq ? now - last_recv_ns : 0;
    m.position[0] = std::sin(static_cast<double>(seq) * 1e-3);
    m.node_state = 2;
    w.write(dds::to_dds(m));
  }
};

// The browser beside the view: the page's polling and its event stream.
struct Client {
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> served{0};
  std::thread poll, sse;
  explicit Client(int port) {
    sse = std::thread([this, port] {
      httplib::Client es("127.0.0.1", port);
      es.Get("/events?step=10", [this](const char*, std::size_t) { return !stop.load(); });
    });
    poll = std::thread([this, port] {
      httplib::Client c("127.0.0.1", port);
      long since_m = -1, since_s = -1;
      while (!stop.load()) {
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
    });
  }
  ~Client() {
    stop.store(true);
    poll.join();
    sse.join();
  }
};

double quantile(std::vector<double> v, double q) { return v.empty() ? NAN : core::percentile(v, q); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-view: loop lateness with and without the live view (same run, interleaved pairs of blocks)"};
  int pairs = 12, block_ms = 1500, settle_ms = 400;
  std::string mode = "dds";
  bool no_rt = false;
  double target = 0.10;
  teleop::bench::CommonFlags flags;
  app.add_option("--pairs", pairs, "pairs of blocks (with / without the view)")->check(CLI::Range(2, 10000));
  app.add_option("--block-ms", block_ms, "length of one measured block")->check(CLI::Range(100, 600000));
  app.add_option("--settle-ms", settle_ms, "idle before each measured block (the view starts during its settle)")->check(CLI::Range(0, 60000));
  app.add_option("--mode", mode, "dds (the view's DDS feed, default) or csv (the log-following view)")
      ->check(CLI::IsMember({"dds", "csv"}));
  app.add_option("--target", target, "target: |median p99 ratio - 1| at most this");
  app.add_flag("--no-rt", no_rt, "SCHED_OTHER (no SCHED_FIFO / mlockall)");
  flags.add_to(app);
  CLI11_PARSE(app, argc, argv);

  core::RealtimeOptions rt;
  if (no_rt) {
    rt.fifo = false;
    rt.lock_memory = false;
  }
  const core::RealtimeReport rep = core::apply_realtime(rt);
  if (!rep.ok()) std::fprintf(stderr, "warning: %s\n", rep.warning.c_str());

  const bool dds_mode = mode == "dds";
  const std::uint64_t session = 1000003ull * static_cast<std::uint64_t>(getpid()) + 7;
  const auto domain = static_cast<std::uint32_t>(1 + session % 229);
  const std::string xml = dds::localhost_config_xml();
  const std::string base = "teleop/" + std::to_string(session) + "/";
  const dds::QosProfile qos = dds::make_qos_profile("udp", 500.0, 500.0, 1);
  std::optional<Side> a, b;
  std::atomic<bool> stop_peer{false};
  std::thread peer;
  char tmpl[] = "/tmp/bench-view-XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  const std::string dir = tmpl;
  std::atomic<bool> stop_writer{false};
  std::thread writer;
  teleop::bench::Verdict v("view", flags);
  if (dds_mode) {
    a.emplace(domain, xml, qos, base + "m2s", base + "s2m");
    b.emplace(domain, xml, qos, base + "s2m", base + "m2s");
    if (!a->w.wait_matched(1, std::chrono::seconds(10)) || !b->w.wait_matched(1, std::chrono::seconds(10))) {
      std::fprintf(stderr, "bench-view: the pair's participants did not match within 10 s\n");
      return 1;
    }
    peer = std::thread([&] {
      core::PeriodicLoop pl(1000.0, &stop_peer);
      pl.run([&](const core::Tick& t) {
        b->cycle(t.woke_ns, session);
        return true;
      });
    });
  } else {
    writer = std::thread(write_logs, dir, 1000.0, std::cref(stop_writer));
  }

  core::PeriodicLoop loop(1000.0);
  const auto n = static_cast<std::uint64_t>(block_ms);  // cycles at 1 kHz
  std::vector<double> pooled_with, pooled_base, ratios, r50s;
  std::uint64_t served = 0;
  long view_rows_min = -1;
  auto run_block = [&](std::vector<double>& lat) {
    lat.clear();
    lat.reserve(n);
    loop.run([&](const core::Tick& t) {
      lat.push_back(static_cast<double>(t.lateness_ns) * 1e-3);
      if (a) a->cycle(t.woke_ns, session);
      return t.cycle + 1 < n;
    });
  };
  std::vector<double> lw, lb;
  std::printf("bench-view: %s mode, 1000 Hz, %d pairs of %d ms blocks (order alternating), settle %d ms, policy %s\n",
              mode.c_str(), pairs, block_ms, settle_ms, rep.policy_string().c_str());
  std::printf("%-5s %-6s %10s %10s %10s %10s %9s\n", "pair", "order", "p99_with", "p99_base", "ratio", "p50_ratio", "view_rows");
  try {
    for (int p = 0; p < pairs; ++p) {
      const bool with_first = p % 2 == 0;
      long rows = 0;
      auto with_block = [&] {
        std::optional<teleop::runner::FeedOptions> feed;
        if (dds_mode) feed = teleop::runner::FeedOptions{domain, xml, session};
        teleop::runner::ViewServer view(dds_mode ? "" : dir, 0, feed);
        view.start();
        Client client(view.port());
        std::this_thread::sleep_for(std::chrono::milliseconds(settle_ms));
        run_block(lw);
        httplib::Client c("127.0.0.1", view.port());
        if (auto r = c.Get("/api/status"); r && r->status == 200) {
          const auto j = nlohmann::json::parse(r->body, nullptr, false);
          if (j.is_object()) rows = j["counts"]["master"].get<long>();
        }
        served += client.served.load();
      };
      // The same idle settle before either kind: the baseline block would otherwise start right
      // after the previous view's teardown (its participant leaving, threads joined) and pay for it.
      auto base_block = [&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(settle_ms));
        run_block(lb);
      };
      if (with_first) {
        with_block();
        base_block();
      } else {
        base_block();
        with_block();
      }
      view_rows_min = view_rows_min < 0 ? rows : std::min(view_rows_min, rows);
      const double w99 = core::percentile(lw, 0.99), b99 = core::percentile(lb, 0.99);
      const double w50 = core::percentile(lw, 0.5), b50 = core::percentile(lb, 0.5);
      ratios.push_back(b99 > 0 ? w99 / b99 : NAN);
      r50s.push_back(b50 > 0 ? w50 / b50 : NAN);
      pooled_with.insert(pooled_with.end(), lw.begin(), lw.end());
      pooled_base.insert(pooled_base.end(), lb.begin(), lb.end());
      std::printf("%-5d %-6s %10.2f %10.2f %10.3f %10.3f %9ld\n", p, with_first ? "AB" : "BA", w99, b99, ratios.back(),
                  r50s.back(), rows);
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    v.project_failed(e.what());
  }
  stop_peer.store(true);
  if (peer.joinable()) peer.join();
  stop_writer.store(true);
  if (writer.joinable()) writer.join();
  fs::remove_all(dir);

  const double med = quantile(ratios, 0.5), q25 = quantile(ratios, 0.25), q75 = quantile(ratios, 0.75);
  const double rmin = ratios.empty() ? NAN : *std::min_element(ratios.begin(), ratios.end());
  const double rmax = ratios.empty() ? NAN : *std::max_element(ratios.begin(), ratios.end());
  const double pw99 = quantile(pooled_with, 0.99), pb99 = quantile(pooled_base, 0.99);
  const double pw50 = quantile(pooled_with, 0.5), pb50 = quantile(pooled_base, 0.5);
  std::printf("%-44s %10.2f %10.2f\n", "pooled p99_us with / without the view", pw99, pb99);
  std::printf("%-44s %10.2f %10.2f\n", "pooled p50_us with / without the view", pw50, pb50);
  std::printf("per-pair p99 ratio with/without: median %.3f, quartiles %.3f..%.3f, min %.3f, max %.3f (%zu pairs)\n", med,
              q25, q75, rmin, rmax, ratios.size());
  if (served == 0) v.project_failed("the browser-like client was served no page request");
  if (view_rows_min <= 0) v.project_failed("the view received no samples in some block (rows " + std::to_string(view_rows_min) + ")");
  v.project = {{"mode", mode},        {"p99_us", pw99}, {"p50_us", pw50}, {"served", served}, {"pairs", ratios.size()},
               {"block_ms", block_ms}, {"view_rows_min", view_rows_min}, {"policy", rep.policy_string()}};
  v.baseline = {{"p99_us", pb99}, {"p50_us", pb50}};
  v.ratios["p99"] = std::isfinite(med) ? nlohmann::json(med) : nlohmann::json(nullptr);  // the median of the pairs
  v.ratios["p99_q25"] = q25;
  v.ratios["p99_q75"] = q75;
  v.ratios["p99_min"] = rmin;
  v.ratios["p99_max"] = rmax;
  v.ratio("p99_pooled", pw99, pb99);
  v.ratios["p50_median"] = quantile(r50s, 0.5);
  v.target("abs(median p99 ratio - 1)", std::isfinite(med) ? std::abs(med - 1.0) : NAN, teleop::bench::Cmp::AtMost, target);
  return v.finish();
}
