#include "teleop/runner/view.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "teleop/core/error.hpp"
#include "teleop/metrics/csv_tail.hpp"
#include "teleop/runner/status.hpp"
#include "teleop/runner/view_feed.hpp"
#include "teleop/safety/types.hpp"
#include "teleop/setup/experiment.hpp"
#include "teleop/setup/factory.hpp"
#include "view_page.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace teleop::runner {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr const char* kDygraphsDir = "/usr/share/javascript/dygraphs";
// The columns the page plots (slave rows get "err" appended).
const std::vector<std::string>& kCols = view_columns();

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
}  // namespace

struct ViewServer::Impl {
  std::string dir;
  int want_port;
  int port = -1;
  httplib::Server svr;
  std::thread http_thread, poll_thread;
  std::atomic<bool> stopping{false};
  std::mutex mu;  // guards everything below
  metrics::CsvTail mt, st;
  std::vector<std::vector<double>> mrows, srows;  // the selected columns (+ err for the slave)
  std::size_t err_done = 0;                       // slave rows whose err is computed (served)
  std::vector<int> msel, ssel;                    // column indices in the logs
  setup::SetupTraits traits;
  bool have_traits = false;
  json events = json::array();
  int mstate = -1, sstate = -1;
  StatusLine line;
  std::optional<FeedOptions> feed_opt;
  std::unique_ptr<DdsFeed> feed;  // DDS mode (created in start(), polled by the poll thread)

  Impl(std::string d, int p, std::optional<FeedOptions> f)
      : dir(std::move(d)), want_port(p), mt(dir + "/master.csv"), st(dir + "/slave.csv"), line(dir, 0, false, nullptr),
        feed_opt(std::move(f)) {}

  void load_traits() {
    if (have_traits || dir.empty() || !fs::exists(dir + "/config.yaml")) return;
    try {
      const setup::ExperimentConfig cfg = setup::load_experiment(dir + "/config.yaml", {});
      traits = setup::setup_traits(cfg);
      line = StatusLine(dir, cfg.duration_s, false, nullptr);
      have_traits = true;
    } catch (const core::ConfigError& e) {
      spdlog::warn("view: {}/config.yaml: {} (positions shown unscaled)", dir, e.what());
      have_traits = true;
    }
  }

  static std::vector<int> select(const metrics::CsvTail& t) {
    std::vector<int> s;
    for (const auto& c : kCols) s.push_back(t.col(c));
    return s;
  }

  void absorb(metrics::CsvTail& tail, std::vector<int>& sel, std::vector<std::vector<double>>& into, int& state,
              const char* node, bool add_err) {
    std::vector<std::vector<double>> fresh, picked;
    if (!tail.poll(fresh)) return;
    if (sel.empty()) sel = select(tail);
    picked.reserve(fresh.size());
    for (const auto& r : fresh) {
      std::vector<double> row;
      row.reserve(kCols.size() + 1);
      for (int c : sel) row.push_back(c >= 0 ? r[static_cast<std::size_t>(c)] : NAN);
      picked.push_back(std::move(row));
    }
    absorb_rows(std::move(picked), into, state, node, add_err);
  }

  // Rows in kCols order (from the logs or the DDS feed): state changes become events.
  void absorb_rows(std::vector<std::vector<double>> fresh, std::vector<std::vector<double>>& into, int& state,
                   const char* node, bool add_err) {
    for (auto& row : fresh) {
      if (add_err) row.push_back(NAN);
      const int s = static_cast<int>(row[2]);
      if (s != state) {
        if (state >= 0 || s != 0) {
          const bool fault = s == static_cast<int>(safety::NodeState::Fault) || s == static_cast<int>(safety::NodeState::Safe);
          const char* from = state >= 0 ? safety::to_string(static_cast<safety::NodeState>(state)) : "start";
          const char* to = s >= 0 && s < static_cast<int>(safety::kNodeStateCount) ? safety::to_string(static_cast<safety::NodeState>(s)) : "?";
          if (events.size() < 500) {
            events.push_back(json{{"t_s", row[0]}, {"node", node}, {"change", std::string(from) + "->" + to}, {"fault", fault}});
          }
        }
        state = s;
      }
      into.push_back(std::move(row));
    }
  }

  // |e| = |slave x - k * master x(t)| over the setup's axes, master interpolated at the slave's
  // instant (the definition of metrics.json's tracking error); only once the master log covers t.
  void compute_err() {
    const int dof = std::clamp(traits.dof, 1, 3);
    while (err_done < srows.size() && !mrows.empty()) {
      auto& s = srows[err_done];
      const double t = s[1];
      if (!(t <= mrows.back()[1])) break;
      auto it = std::lower_bound(mrows.begin(), mrows.end(), t, [](const std::vector<double>& r, double v) { return r[1] < v; });
      double e2 = 0;
      for (int a = 0; a < dof; ++a) {
        double xm = 0;
        if (it == mrows.begin()) {
          xm = (*it)[3 + a];
        } else {
          const auto& hi = *it;
          const auto& lo = *(it - 1);
          const double f = hi[1] > lo[1] ? (t - lo[1]) / (hi[1] - lo[1]) : 0.0;
          xm = lo[3 + a] + f * (hi[3 + a] - lo[3 + a]);
        }
        const double e = s[3 + a] - traits.slave_per_master * xm;
        e2 += e * e;
      }
      s.back() = std::sqrt(e2);
      ++err_done;
    }
  }

  void poll_once() {
    std::lock_guard<std::mutex> lk(mu);
    load_traits();
    if (feed) {
      std::vector<std::vector<double>> fm, fs_;
      feed->poll(fm, fs_);
      const RowColumns rc{0, 2, 9, 10};  // t_s, state, rtt_ms, r_seq in kCols
      line.add_rows(true, fm, rc);
      line.add_rows(false, fs_, rc);
      absorb_rows(std::move(fm), mrows, mstate, "master", false);
      absorb_rows(std::move(fs_), srows, sstate, "slave", true);
    } else {
      absorb(mt, msel, mrows, mstate, "master", false);
      absorb(st, ssel, srows, sstate, "slave", true);
      line.poll();
    }
    compute_err();
  }

  json part(const std::vector<std::vector<double>>& rows, std::size_t avail, long since, long step) const {
    json out = json::array();
    const long first = since + 1;
    for (long i = std::max(first, 0L); i < static_cast<long>(avail); ++i) {
      if (step > 1 && i % step != 0) continue;
      json r = json::array();
      for (double v : rows[static_cast<std::size_t>(i)]) r.push_back(num(v));
      out.push_back(std::move(r));
    }
    return json{{"rows", out}, {"last_index", static_cast<long>(avail) - 1}};
  }

  json samples(long since_m, long since_s, long step) {
    std::lock_guard<std::mutex> lk(mu);
    json cols = kCols;
    cols.push_back("err");
    return json{{"columns", cols},
                {"master", part(mrows, mrows.size(), since_m, step)},
                {"slave", part(srows, err_done, since_s, step)}};
  }

  json status() {
    std::lock_guard<std::mutex> lk(mu);
    json j;
    j["name"] = fs::path(dir).filename().string();
    j["dir"] = dir;
    j["line"] = line.text();
    j["events"] = events;
    j["counts"] = {{"master", mrows.size()}, {"slave", err_done}};
    j["finished"] = !dir.empty() && (fs::exists(dir + "/metrics.json") || fs::exists(dir + "/FAILED"));
    j["mode"] = feed ? "dds" : "csv";
    if (feed) {
      j["dds"] = feed->sessions();
      j["netem_live"] = feed->netem();
    }
    j["traits"] = {{"scheme", traits.scheme}, {"position_unit", traits.position_unit},
                   {"slave_per_master", traits.slave_per_master}, {"has_force", traits.has_force},
                   {"master_force_column", traits.master_force_column}, {"dof", traits.dof}};
    if (!dir.empty()) {
      std::ifstream nj(dir + "/netem.json");
      if (nj) j["netem"] = json::parse(nj, nullptr, false);
      // The link-mode emulator's counters while it runs (emulator/link.cpp, every 0.5 s).
      std::ifstream lj(dir + "/netem_live.json");
      if (lj && !feed) j["netem_live"] = json::parse(lj, nullptr, false);
    }
    return j;
  }
};

ViewServer::ViewServer(std::string run_dir, int port, std::optional<FeedOptions> feed)
    : impl_(std::make_unique<Impl>(std::move(run_dir), port, std::move(feed))) {}
ViewServer::~ViewServer() { stop(); }

int ViewServer::port() const { return impl_->port; }
std::string ViewServer::url() const { return "http://127.0.0.1:" + std::to_string(impl_->port) + "/"; }

void ViewServer::start() {
  Impl& m = *impl_;
  if (!fs::is_directory(kDygraphsDir)) {
    throw core::ConfigError(std::string("view: ") + kDygraphsDir + " missing (install libjs-dygraphs: scripts/install-deps.sh)");
  }
  if (m.feed_opt) m.feed = std::make_unique<DdsFeed>(*m.feed_opt);
  // Every open connection holds a pool thread (an /events stream for its whole life, a browser's
  // idle keep-alive ones until the timeout): the default pool (8 on two cores) was used up by two
  // headless browsers and a client, and requests queued behind it.
  m.svr.new_task_queue = [] { return new httplib::ThreadPool(32); };
  m.svr.set_keep_alive_timeout(2);
  m.svr.set_mount_point("/dygraphs", kDygraphsDir);
  m.svr.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(kViewPage, "text/html"); });
  auto arg = [](const httplib::Request& req, const char* k, long dflt) {
    if (!req.has_param(k)) return dflt;
    try {
      return std::stol(req.get_param_value(k));
    } catch (const std::exception&) {
      return dflt;
    }
  };
  m.svr.Get("/api/samples", [&m, arg](const httplib::Request& req, httplib::Response& res) {
    res.set_content(m.samples(arg(req, "since_master", -1), arg(req, "since_slave", -1), std::max(1L, arg(req, "step", 1))).dump(),
                    "application/json");
  });
  m.svr.Get("/api/status", [&m](const httplib::Request&, httplib::Response& res) {
    res.set_content(m.status().dump(), "application/json");
  });
  m.svr.Get("/events", [&m, arg](const httplib::Request& req, httplib::Response& res) {
    struct Cursor {
      long m, s, step;
    };
    auto cur = std::make_shared<Cursor>(Cursor{arg(req, "since_master", -1), arg(req, "since_slave", -1), std::max(1L, arg(req, "step", 10))});
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider("text/event-stream", [&m, cur](std::size_t, httplib::DataSink& sink) {
      if (m.stopping.load()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // 20 events a second
      json s = m.samples(cur->m, cur->s, cur->step);
      cur->m = s["master"]["last_index"].get<long>();
      cur->s = s["slave"]["last_index"].get<long>();
      const std::string msg = "data: " + json{{"samples", s}, {"status", m.status()}}.dump() + "\n\n";
      return sink.write(msg.data(), msg.size());
    });
  });
  m.port = m.want_port == 0 ? m.svr.bind_to_any_port("127.0.0.1") : (m.svr.bind_to_port("127.0.0.1", m.want_port) ? m.want_port : -1);
  if (m.port <= 0) {
    throw core::ConfigError("view: cannot listen on 127.0.0.1:" + std::to_string(m.want_port) + " (port in use? try --port 0)");
  }
  m.poll_thread = std::thread([&m] {
    while (!m.stopping.load()) {
      m.poll_once();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  m.http_thread = std::thread([&m] { m.svr.listen_after_bind(); });
}

void ViewServer::stop() {
  Impl& m = *impl_;
  if (m.stopping.exchange(true)) return;
  m.svr.stop();
  if (m.http_thread.joinable()) m.http_thread.join();
  if (m.poll_thread.joinable()) m.poll_thread.join();
  m.feed.reset();
}

int run_view(const std::string& run_dir, int port, const std::atomic<bool>& stop, std::optional<FeedOptions> feed) {
  if (!feed && !fs::is_directory(run_dir)) throw core::ConfigError("view: '" + run_dir + "' is not a directory (a run directory)");
  if (feed && !run_dir.empty() && !fs::is_directory(run_dir)) {
    throw core::ConfigError("view: '" + run_dir + "' is not a directory (the run's --out, for its config.yaml)");
  }
  const bool dds = feed.has_value();
  const std::uint32_t domain = dds ? feed->domain : 0;
  const std::uint64_t session = dds ? feed->session : 0;
  ViewServer v(run_dir, port, std::move(feed));
  v.start();
  if (dds) {
    std::printf("teleop view: DDS domain %u, session %s\n", domain,
                session ? std::to_string(session).c_str() : "newest seen (wildcard partitions teleop/*/...)");
  }
  std::printf("teleop view: %s (Ctrl-C to stop)\n", v.url().c_str());
  std::fflush(stdout);
  while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  v.stop();
  return core::kExitOk;
}

}  // namespace teleop::runner
