// The live view (`teleop run --view`), as a user's browser meets it: during a live run the JSON
// endpoint the page uses delivers master, slave, delay and state samples that advance at >= 10 Hz
// and equal the CSV rows of the same instants; headless Chromium (Debian `chromium`) renders the
// page with data, and its screenshot is kept (build/test-artifacts/view.png). Then `teleop view
// RUN_DIR` serves the recorded run (static).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>

#include "harness.hpp"
#include "teleop/metrics/metrics.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

using harness::bin;
using harness::src;
using nlohmann::json;
using testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

int port_from_log(const std::string& log_path, double timeout_s) {
  const std::regex re("(?:live view|teleop view): http://127\\.0\\.0\\.1:([0-9]+)/");
  for (int i = 0; i < static_cast<int>(timeout_s * 20); ++i) {
    std::smatch m;
    const std::string log = harness::slurp(log_path);
    if (std::regex_search(log, m, re)) return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return -1;
}

json get_json(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  if (!r || r->status != 200) return json();
  return json::parse(r->body, nullptr, false);
}

// Kills (by PID) and reaps a process the test started if an assertion ends the test early.
struct Reaper {
  pid_t pid;
  ~Reaper() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  int wait(double timeout_s) {
    const int rc = harness::wait_for(pid, timeout_s);
    pid = -1;
    return rc;
  }
};

std::string artifacts_dir() {
  const std::string d = std::string(TELEOP_BIN_DIR) + "/../test-artifacts";
  fs::create_directories(d);
  return d;
}

// What the page's polling saw: /api/samples every 20 ms for `seconds`, each request asking for
// the rows after the last index seen. An "advance" is a response whose node last_index moved on.
struct Polled {
  int adv_m = 0, adv_s = 0;           ///< responses with new master / slave rows
  long last_m = -1, last_s = -1;      ///< the last indices seen
  std::vector<json> mrows, srows;     ///< every row delivered
  json columns;
  double secs = 0;                    ///< the span polled
  int bad = 0;                        ///< responses that were not a JSON object
};

Polled poll_view(int port, double seconds) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(5, 0);
  Polled p;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    const json d =
        get_json(c, "/api/samples?since_master=" + std::to_string(p.last_m) + "&since_slave=" + std::to_string(p.last_s));
    auto take = [&d](const char* node, int& adv, long& last, std::vector<json>& rows) {
      if (d[node]["last_index"].get<long>() <= last) return;
      ++adv;
      last = d[node]["last_index"].get<long>();
      for (const auto& r : d[node]["rows"]) rows.push_back(r);
    };
    if (d.is_object()) {
      p.columns = d["columns"];
      take("master", p.adv_m, p.last_m, p.mrows);
      take("slave", p.adv_s, p.last_s, p.srows);
    } else {
      ++p.bad;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  p.secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return p;
}

// Both nodes' rows advanced at >= `hz` (the acceptance rate of the live view), every response valid.
void expect_updates_at_least(const Polled& p, double hz, const char* tag) {
  EXPECT_EQ(p.bad, 0) << "responses that were not JSON";
  EXPECT_GE(p.adv_m / p.secs, hz) << p.adv_m << " master updates in " << p.secs << " s";
  EXPECT_GE(p.adv_s / p.secs, hz) << p.adv_s << " slave updates in " << p.secs << " s";
  std::printf("[%s] updates master %.1f Hz, slave %.1f Hz over %.2f s (%zu / %zu rows)\n", tag, p.adv_m / p.secs,
              p.adv_s / p.secs, p.secs, p.mrows.size(), p.srows.size());
}

}  // namespace

TEST(View, LiveRunServesSamplesAtTenHertzMatchingTheLogs) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const pid_t pid = harness::start({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration", "10",
                                    "--view", "0", "--set", "dds.profile=localhost", "--set", "master.stale_timeout_ms=500",
                                    "--set", "slave.stale_timeout_ms=500", "--set", "dds.deadline_ms=500", "--set",
                                    "dds.lease_ms=500"},
                                   tmp.str("log"));
  ASSERT_GT(pid, 0);
  Reaper run_guard{pid};
  const int port = port_from_log(tmp.str("log"), 30);
  ASSERT_GT(port, 0) << harness::slurp(tmp.str("log"));
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(5, 0);

  // The page and its charting library are served.
  auto page = c.Get("/");
  ASSERT_TRUE(page && page->status == 200);
  EXPECT_THAT(page->body, HasSubstr("/dygraphs/dygraph.min.js"));
  auto lib = c.Get("/dygraphs/dygraph.min.js");
  ASSERT_TRUE(lib && lib->status == 200);
  EXPECT_GT(lib->body.size(), 10000u);

  // Wait for the loop, then poll the page's endpoint every 20 ms for 3 s: count index advances.
  for (int i = 0; i < 600; ++i) {
    const json s = get_json(c, "/api/status");
    if (s.is_object() && s["counts"]["master"].get<long>() > 500 && s["counts"]["slave"].get<long>() > 500) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Headless Chromium opens the page while the run goes on (both started now, read after the polling).
  const std::string shot = artifacts_dir() + "/view.png";
  fs::remove(shot);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  // Own profile directories: a second chromium on the default one hands its URL to the first and exits.
  const pid_t cr = harness::start({"/usr/bin/chromium", "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                                   "--user-data-dir=" + tmp.str("chromium-1"),
                                   "--window-size=1400,1500", "--virtual-time-budget=5000", "--screenshot=" + shot, url + "?frames=10"},
                                  tmp.str("chromium.log"));
  const pid_t dom = harness::start({"/usr/bin/chromium", "--headless", "--no-sandbox", "--disable-gpu",
                                    "--user-data-dir=" + tmp.str("chromium-2"),
                                    "--virtual-time-budget=5000", "--dump-dom", url + "?frames=10"},
                                   tmp.str("dom.html"));
  Reaper cr_guard{cr}, dom_guard{dom};
  const Polled polled = poll_view(port, 3.0);
  expect_updates_at_least(polled, 10.0, "view");
  const json& columns = polled.columns;
  const long last_m = polled.last_m, last_s = polled.last_s;

  // The page's live channel: server-sent events, each with new rows, at >= 10 Hz.
  {
    httplib::Client es("127.0.0.1", port);
    int events = 0;
    long rows = 0;
    std::string buf;
    const auto e0 = std::chrono::steady_clock::now();
    es.Get("/events?step=10&since_master=" + std::to_string(last_m) + "&since_slave=" + std::to_string(last_s),
           [&](const char* data, std::size_t n) {
             buf.append(data, n);
             for (std::size_t p; (p = buf.find("\n\n")) != std::string::npos; buf.erase(0, p + 2)) {
               const json e = json::parse(buf.substr(6, p - 6), nullptr, false);  // "data: {...}"
               if (e.is_object() && !e["samples"]["master"]["rows"].empty() && !e["samples"]["slave"]["rows"].empty()) {
                 ++events;
                 rows += static_cast<long>(e["samples"]["slave"]["rows"].size());
               }
             }
             return std::chrono::steady_clock::now() - e0 < std::chrono::seconds(2);
           });
    const double es_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
    std::printf("[view] server-sent events with new master and slave rows: %.1f Hz (%ld slave rows in %.2f s)\n",
                events / es_s, rows, es_s);
    EXPECT_GE(events / es_s, 10.0) << events << " events in " << es_s << " s";  // 20 Hz nominal, 50 ms apart
  }
  ASSERT_GT(cr, 0);
  EXPECT_EQ(cr_guard.wait(90), 0) << harness::slurp(tmp.str("chromium.log"));
  EXPECT_TRUE(fs::exists(shot) && fs::file_size(shot) > 10000) << harness::slurp(tmp.str("chromium.log"));
  ASSERT_GT(dom, 0);
  EXPECT_EQ(dom_guard.wait(90), 0);
  const std::string html = harness::slurp(tmp.str("dom.html"));
  std::smatch mm;
  ASSERT_TRUE(std::regex_search(html, mm, std::regex("id=\"count-master\">([0-9]+)<"))) << html.substr(0, 2000);
  EXPECT_GT(std::stol(mm[1]), 100) << "the page shows master samples";
  ASSERT_TRUE(std::regex_search(html, mm, std::regex("id=\"count-slave\">([0-9]+)<")));
  EXPECT_GT(std::stol(mm[1]), 100) << "the page shows slave samples";
  EXPECT_THAT(html, HasSubstr("dygraph")) << "the plots were drawn";
  if (std::regex_search(html, mm, std::regex("id=\"events\">([0-9]+)<"))) {
    std::printf("[view] server-sent events the page had applied when chromium captured it: %s\n", mm.str(1).c_str());
  }
  EXPECT_THAT(html, HasSubstr("id=\"errors\" style=\"color:#b00\"></pre>")) << "no script error";

  EXPECT_EQ(run_guard.wait(120), 0) << harness::slurp(tmp.str("log"));

  // Every polled slave row equals the CSV row of the same instant (delay, state, position).
  const auto csv = teleop::metrics::read_csv(out + "/slave.csv");
  std::map<double, const std::vector<double>*> by_t;
  const int ct = csv.col("t_mono_s");
  for (const auto& r : csv.rows) by_t[r[ct]] = &r;
  auto col = [&](const std::string& n) {
    for (std::size_t i = 0; i < columns.size(); ++i) if (columns[i] == n) return static_cast<int>(i);
    return -1;
  };
  ASSERT_GT(polled.srows.size(), 1000u);
  std::size_t matched = 0, with_delay = 0;
  const double cycle_s = 1e-3;
  for (const auto& r : polled.srows) {
    const double t = r[col("t_mono_s")].get<double>();
    // The nearest logged instant (a late wake-up can put two rows closer than half a cycle).
    auto it = by_t.lower_bound(t);
    if (it == by_t.end() || (it != by_t.begin() && std::abs(std::prev(it)->first - t) < std::abs(it->first - t))) --it;
    ASSERT_LE(std::abs(it->first - t), cycle_s) << "a row within one cycle";
    const auto& row = *it->second;
    EXPECT_DOUBLE_EQ(r[col("x0")].get<double>(), row[csv.col("x0")]);
    EXPECT_DOUBLE_EQ(r[col("state")].get<double>(), row[csv.col("state")]);
    if (r[col("one_way_ms")].is_number()) {
      ++with_delay;
      EXPECT_DOUBLE_EQ(r[col("one_way_ms")].get<double>(), row[csv.col("one_way_ms")]);
    }
    ++matched;
  }
  EXPECT_GT(with_delay, matched / 2) << "delay samples present";
}

TEST(View, RecordedRunIsServedStatically) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  ASSERT_EQ(harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--virtual", "--duration", "1",
                          "--quiet"},
                         60)
                .exit_code,
            0);
  const pid_t pid = harness::start({bin("teleop"), "view", out, "--port", "0"}, tmp.str("log"));
  ASSERT_GT(pid, 0);
  Reaper guard{pid};
  const int port = port_from_log(tmp.str("log"), 20);
  ASSERT_GT(port, 0) << harness::slurp(tmp.str("log"));
  httplib::Client c("127.0.0.1", port);
  json s;
  for (int i = 0; i < 100; ++i) {
    s = get_json(c, "/api/status");
    if (s.is_object() && s["counts"]["slave"].get<long>() >= 999) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(s["counts"]["master"], 1000);
  EXPECT_GE(s["counts"]["slave"].get<long>(), 999);
  EXPECT_EQ(s["finished"], true);
  EXPECT_EQ(s["traits"]["scheme"], "pid_coupling");
  const json d = get_json(c, "/api/samples?step=100");
  EXPECT_EQ(d["master"]["rows"].size(), 10u);
  kill(pid, SIGINT);
  EXPECT_EQ(guard.wait(10), 0);
}

// `teleop view --domain N` joins a running pair as a separate DDS participant (here through the
// relay, with loss): its JSON endpoint delivers master, slave, delay and state samples updating at
// >= 10 Hz whose values are the CSV rows of the same cycles (the delays reconstructed from the
// echo fields as the nodes compute them), and the emulator's live statistics.
TEST(View, DdsViewJoinsARunningPairAndMatchesItsLogs) {
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const pid_t pid = harness::start({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration", "10",
                                    "--netem-m2s", "delay 3ms loss 2%", "--netem-s2m", "delay 2ms", "--set",
                                    "dds.profile=localhost", "--set", "master.stale_timeout_ms=500", "--set",
                                    "slave.stale_timeout_ms=500", "--set", "dds.deadline_ms=500", "--set", "dds.lease_ms=500"},
                                   tmp.str("log"));
  ASSERT_GT(pid, 0);
  Reaper run_guard{pid};
  // What `teleop run` tells the user: the session and its domain.
  std::smatch sm;
  std::string log;
  for (int i = 0; i < 400 && !std::regex_search(log, sm, std::regex("session ([0-9]+) on DDS domain ([0-9]+)")); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    log = harness::slurp(tmp.str("log"));
  }
  ASSERT_FALSE(sm.empty()) << log;
  const std::string session = sm[1], domain = sm[2];
  // No --session: the view follows the newest session it sees on the domain (wildcard partitions).
  const pid_t vp = harness::start({bin("teleop"), "view", "--domain", domain, "--port", "0"}, tmp.str("view.log"));
  ASSERT_GT(vp, 0);
  Reaper view_guard{vp};
  const int port = port_from_log(tmp.str("view.log"), 30);
  ASSERT_GT(port, 0) << harness::slurp(tmp.str("view.log"));
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(5, 0);
  json st;
  for (int i = 0; i < 600; ++i) {
    st = get_json(c, "/api/status");
    if (st.is_object() && st["counts"]["master"].get<long>() > 500 && st["counts"]["slave"].get<long>() > 500) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(st.is_object());
  EXPECT_EQ(st["mode"], "dds");
  EXPECT_EQ(st["dds"]["followed"], session);

  const Polled polled = poll_view(port, 3.0);
  expect_updates_at_least(polled, 10.0, "view dds");
  const json& columns = polled.columns;
  const auto& mrows = polled.mrows;
  const auto& srows = polled.srows;
  // The relay's live statistics (teleop_netem_stats, 10 Hz) reach the view.
  st = get_json(c, "/api/status");
  ASSERT_TRUE(st["netem_live"].contains("m2s")) << st.dump();
  EXPECT_GT(st["netem_live"]["m2s"]["received"].get<long>(), 1000);
  EXPECT_GT(st["netem_live"]["m2s"]["dropped"].get<long>(), 0) << "2 % loss m2s";
  EXPECT_NEAR(st["netem_live"]["s2m"]["delay_mean_ms"].get<double>(), 2.0, 0.5);
  EXPECT_THAT(st["line"].get<std::string>(), HasSubstr("master engaged"));

  EXPECT_EQ(run_guard.wait(120), 0) << harness::slurp(tmp.str("log"));
  kill(vp, SIGINT);
  EXPECT_EQ(view_guard.wait(10), 0);

  auto col = [&](const std::string& n) {
    for (std::size_t i = 0; i < columns.size(); ++i) if (columns[i] == n) return static_cast<int>(i);
    return -1;
  };
  // Each row a sample of one cycle: the CSV row with the same t_mono_s (within one cycle), same
  // state, position, delays.
  for (const char* node : {"master", "slave"}) {
    SCOPED_TRACE(node);
    const auto& rows = std::string(node) == "master" ? mrows : srows;
    const auto csv = teleop::metrics::read_csv(out + "/" + node + ".csv");
    std::map<double, const std::vector<double>*> by_t;
    const int ct = csv.col("t_mono_s");
    for (const auto& r : csv.rows) by_t[r[ct]] = &r;
    ASSERT_GT(rows.size(), 1000u);
    std::size_t with_delay = 0, with_rtt = 0, far = 0;
    double worst_dt = 0;
    for (const auto& r : rows) {
      const double t = r[col("t_mono_s")].get<double>();
      auto it = by_t.lower_bound(t);
      if (it == by_t.end() || (it != by_t.begin() && std::abs(std::prev(it)->first - t) < std::abs(it->first - t))) --it;
      worst_dt = std::max(worst_dt, std::abs(it->first - t));
      if (std::abs(it->first - t) > 1e-3) {
        ++far;
        continue;
      }
      const auto& row = *it->second;
      EXPECT_EQ(r[col("state")].get<double>(), row[csv.col("state")]);
      EXPECT_NEAR(r[col("x0")].get<double>(), row[csv.col("x0")], 1e-9);
      if (r[col("one_way_ms")].is_number()) {
        ++with_delay;
        EXPECT_NEAR(r[col("one_way_ms")].get<double>(), row[csv.col("one_way_ms")], 1e-6);
      }
      if (r[col("rtt_ms")].is_number()) {
        ++with_rtt;
        EXPECT_NEAR(r[col("rtt_ms")].get<double>(), row[csv.col("rtt_ms")], 1e-6);
      }
    }
    std::printf("[view dds] %s: %zu rows, %zu with one-way delay, %zu with RTT, worst |dt| to the CSV row %.3g s\n", node,
                rows.size(), with_delay, with_rtt, worst_dt);
    EXPECT_EQ(far, 0u) << "every view row is a logged cycle";
    EXPECT_GT(with_delay, rows.size() / 2) << "delay samples present";
    EXPECT_GT(with_rtt, rows.size() / 2) << "RTT samples present";
  }
}
