// bench-view: does the live view slow the control loop? A 1 kHz loop that does a node's DDS work
// each cycle (take the peer's samples, write its own State; the peer is a second participant in a
// thread doing the same) is measured — PeriodicLoop wake-up lateness — with the view beside it and
// without it (the baseline). The view is what a user runs: `teleop view --session S` (`--mode
// csv`: `teleop view RUN_DIR` following logs a writer thread appends in both arms), a separate
// SCHED_OTHER process, plus a browser-like client (the page's /api/samples every 50 ms and an
// /events stream) on SCHED_OTHER threads. The loop and the peer run SCHED_FIFO; the pair's DDS
// participants are created before, so their threads are SCHED_OTHER, as in a node (live.cpp).
//
// Sound on a loaded, shared machine (docs/benchmarks.md "bench-view"):
//  - many short blocks in pairs, the order alternating (with/without, without/with, ...: the view
//    stays up across the two adjacent "with" blocks), each block after the same idle --settle-ms,
//    so drift in the machine's load and the host's stalls hit both arms alike;
//  - the figure is the ratio of the POOLED p99s (every sample of every with-block against every
//    sample of every without-block, core::percentile's definition), with a paired bootstrap 90 %
//    interval (core::paired_quantile_ratio: resampling pairs, a pair's two blocks together);
//  - nothing is dropped silently: with --max-steal-ms, a pair whose blocks saw more host steal
//    time (/proc/stat) than that in either block is left out of both arms, and the count printed.
// Targets (issue 15): |ratio - 1| <= 0.10 (--target), and the whole 90 % interval within it
// (--target-interval): the verdict claims only what the run resolved. Exit 1 when missed, when
// the view did not start or saw no samples in a with-block.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <unistd.h>
#include <vector>

#include "child.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/node/node.hpp"
#include "machine.hpp"
#include "verdict.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace core = teleop::core;
namespace dds = teleop::dds;
namespace fs = std::filesystem;

namespace {

// Drops the calling thread to SCHED_OTHER: the threads it starts and the processes it forks
// inherit its policy, and the view and its browser are SCHED_OTHER in use.
void to_sched_other() {
  sched_param sp{};
  sp.sched_priority = 0;
  if (const int rc = pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp); rc != 0) {
    throw std::system_error(rc, std::generic_category(), "pthread_setschedparam(SCHED_OTHER)");
  }
}

// A CPU list as taskset -c takes it ("0", "0-2,5"); throws std::invalid_argument naming `flag`.
cpu_set_t parse_cpu_list(const std::string& list, const char* flag) {
  cpu_set_t set;
  CPU_ZERO(&set);
  const std::regex item("^([0-9]+)(?:-([0-9]+))?$");
  std::stringstream ss(list);
  std::string part;
  while (std::getline(ss, part, ',')) {
    std::smatch m;
    if (!std::regex_match(part, m, item)) throw std::invalid_argument(std::string(flag) + " '" + list + "': not a CPU list");
    const int lo = std::stoi(m[1]), hi = m[2].matched ? std::stoi(m[2]) : lo;
    if (hi < lo || hi >= CPU_SETSIZE) throw std::invalid_argument(std::string(flag) + " '" + list + "': bad range " + part);
    for (int c = lo; c <= hi; ++c) CPU_SET(c, &set);
  }
  if (CPU_COUNT(&set) == 0) throw std::invalid_argument(std::string(flag) + " is empty");
  return set;
}

// A helper thread (the view's launcher, the client) leaves the loop's policy and its CPU pin:
// threads inherit both from their creator. `side`: the CPUs everything but the loop may use.
void to_side(const cpu_set_t& side) {
  to_sched_other();
  if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof side, &side); rc != 0) {
    throw std::system_error(rc, std::generic_category(), "pthread_setaffinity_np");
  }
}

// Host steal time so far, all CPUs (/proc/stat "cpu" line, 8th field, in USER_HZ ticks): time the
// hypervisor ran something else while a vCPU of this machine wanted to run. NaN if not reported.
double steal_ms() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  double v[8] = {};
  if (!(f >> cpu) || cpu != "cpu") return NAN;
  for (double& x : v) {
    if (!(f >> x)) return NAN;
  }
  return v[7] * 1000.0 / static_cast<double>(sysconf(_SC_CLK_TCK));
}

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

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

// The browser beside the view: the page's polling and its event stream, SCHED_OTHER.
struct Client {
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> served{0};
  std::thread poll, sse;
  Client(int port, const cpu_set_t& side) {
    sse = std::thread([this, port, side] {
      to_side(side);
      httplib::Client es("127.0.0.1", port);
      es.Get("/events?step=10", [this](const char*, std::size_t) { return !stop.load(); });
    });
    poll = std::thread([this, port, side] {
      to_side(side);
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

// `teleop view ...` as a user starts it (a SCHED_OTHER process: forked from a thread that dropped
// the loop's policy), with the client once its URL is printed. Throws std::runtime_error (with
// the log's end) when it does not start within 30 s.
class View {
 public:
  View(const std::vector<std::string>& args, const std::string& log, const cpu_set_t& side) : log_(log) {
    std::string err;
    std::thread([&] {
      try {
        to_side(side);
        child_ = teleop::bench::spawn(args, log);
      } catch (const std::exception& e) {
        err = e.what();
      }
    }).join();
    if (!err.empty()) throw std::runtime_error("the view did not start: " + err);
    const std::regex re("teleop view: http://127\\.0\\.0\\.1:([0-9]+)/");
    for (int i = 0; i < 3000 && port_ < 0; ++i) {
      std::ifstream f(log);
      const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      if (std::smatch m; std::regex_search(text, m, re)) port_ = std::stoi(m[1]);
      if (port_ < 0 && !child_.running()) break;
      if (port_ < 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (port_ < 0) throw std::runtime_error("the view did not start (" + args[0] + "): " + tail());
    client_.emplace(port_, side);
    // Serving is not yet receiving: wait until the view has samples (DDS: the peer's, which flow
    // between blocks too, so discovery is done; csv: the logs'), so that a measured block never
    // starts before the view is at work.
    for (int i = 0; i < 1000 && received() <= 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (received() <= 0) throw std::runtime_error("the view received no samples within 10 s of starting: " + tail());
  }
  /// The master rows the view holds (/api/status counts.master), -1 when it does not answer.
  long master_rows() const { return status_count(false); }
  /// Every sample the view took (DDS: /api/status dds.seen[].samples; csv: its master rows).
  long received() const { return status_count(true); }

  /// Ends the client, then the view (SIGTERM: it leaves DDS cleanly, so the writers stop sending
  /// to it at once); returns the page requests served. Throws when the view did not exit 0.
  std::uint64_t stop() {
    const std::uint64_t served = client_ ? client_->served.load() : 0;
    client_.reset();
    const int st = child_.stop(std::chrono::milliseconds(10000));
    if (!(WIFEXITED(st) && WEXITSTATUS(st) == 0)) throw std::runtime_error("the view did not exit cleanly: " + tail());
    return served;
  }

 private:
  long status_count(bool any) const {
    httplib::Client c("127.0.0.1", port_);
    auto r = c.Get("/api/status");
    if (!r || r->status != 200) return -1;
    const auto j = nlohmann::json::parse(r->body, nullptr, false);
    if (!j.is_object()) return -1;
    if (any && j.contains("dds") && j["dds"]["seen"].is_array()) {
      long n = 0;
      for (const auto& s : j["dds"]["seen"]) n += s["samples"].get<long>();
      return n;
    }
    return j["counts"]["master"].is_number() ? j["counts"]["master"].get<long>() : -1;
  }
  std::string tail() const {
    std::ifstream f(log_);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return text.size() > 600 ? text.substr(text.size() - 600) : text;
  }
  std::string log_;
  teleop::bench::Child child_;
  int port_ = -1;
  std::optional<Client> client_;
};

struct Block {
  int pair = 0;
  bool with = false;
  std::vector<double> lat_us;
  double steal_ms = NAN;
  long view_rows = 0;  ///< master rows the view received during the block (with only)
};

struct Options {
  int pairs = 50, block_ms = 1000, settle_ms = 150, resamples = 2000;
  std::uint64_t seed = 1;
  double max_steal_ms = -1;
  bool skip_baseline = false;
  std::string mode = "dds", teleop, dump;
  int loop_cpu = -1;      ///< --loop-cpu: the measured loop's CPU (-1: not pinned)
  std::string view_cpus;  ///< --view-cpus: the view's and the client's CPUs (its launcher's, inherited), "" = all
  cpu_set_t side{};       ///< the CPUs of everything but the loop: --view-cpus, else all allowed
};

// Fewer pairs than this leave the interval's target unmeasured (see report()).
constexpr std::size_t kMinPairs = 10;

// The block order: pair p is with/without for even p, without/with for odd p.
bool with_at(int i) { return (i / 2) % 2 == 0 ? i % 2 == 0 : i % 2 == 1; }

// The figures of a run, over the pairs kept (all, unless --max-steal-ms left some out).
struct Figures {
  std::vector<int> kept, excluded;        ///< pair numbers
  core::RatioInterval p99;                ///< pooled p99 ratio with its paired bootstrap interval
  double p99_with = NAN, p99_base = NAN, p50_with = NAN, p50_base = NAN;
  std::vector<double> pair_p99, pair_p50;  ///< per kept pair: p99(with)/p99(without), p50 likewise
  double steal_with_ms = 0, steal_base_ms = 0;
  long view_rows_min = -1;
};

const Block* find_block(const std::vector<Block>& blocks, int pair, bool with) {
  for (const Block& x : blocks) {
    if (x.pair == pair && x.with == with) return &x;
  }
  return nullptr;
}

// The exclusion rule (the same for both arms) and the statistics of docs/benchmarks.md. A pair
// without its without-block (--skip-baseline) counts for the project's figures only.
Figures analyse(const std::vector<Block>& blocks, const Options& o) {
  Figures f;
  std::vector<std::vector<double>> with, base, with_only;
  for (int p = 0; p < o.pairs; ++p) {
    const Block* w = find_block(blocks, p, true);
    const Block* b = find_block(blocks, p, false);
    if (!w) continue;  // the run ended early (its error is reported)
    f.view_rows_min = f.view_rows_min < 0 ? w->view_rows : std::min(f.view_rows_min, w->view_rows);
    if (!b) {
      with_only.push_back(w->lat_us);
      continue;
    }
    if (o.max_steal_ms >= 0 && !(w->steal_ms <= o.max_steal_ms && b->steal_ms <= o.max_steal_ms)) {
      f.excluded.push_back(p);
      continue;
    }
    f.kept.push_back(p);
    with.push_back(w->lat_us);
    base.push_back(b->lat_us);
    f.steal_with_ms += w->steal_ms;
    f.steal_base_ms += b->steal_ms;
    const double b99 = core::percentile(b->lat_us, 0.99), b50 = core::percentile(b->lat_us, 0.5);
    f.pair_p99.push_back(b99 > 0 ? core::percentile(w->lat_us, 0.99) / b99 : NAN);
    f.pair_p50.push_back(b50 > 0 ? core::percentile(w->lat_us, 0.5) / b50 : NAN);
  }
  auto pooled = [](const std::vector<std::vector<double>>& g, double q) {
    std::vector<std::size_t> all(g.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    std::vector<double> scratch;
    return core::pooled_percentile(g, all, q, scratch);
  };
  const auto& project = with.empty() ? with_only : with;
  f.p99_with = pooled(project, 0.99);
  f.p50_with = pooled(project, 0.5);
  if (f.kept.empty()) return f;
  f.p99 = core::paired_quantile_ratio(with, base, 0.99, 0.90, static_cast<std::size_t>(o.resamples), o.seed);
  f.p99_base = pooled(base, 0.99);
  f.p50_base = pooled(base, 0.5);
  return f;
}

// Every sample, for an independent re-computation (tests/integration/bench_view_check.py).
void dump(const std::string& path, const std::vector<Block>& blocks, const Figures& f, const Options& o) {
  std::ofstream out(path);
  out << "# bench-view samples: q 0.99, level 0.90, resamples " << o.resamples << ", seed " << o.seed
      << ", max_steal_ms " << o.max_steal_ms << "\n";
  out << "pair,arm,excluded,steal_ms,lateness_us\n";
  out.precision(17);
  for (const Block& b : blocks) {
    const bool ex = std::find(f.excluded.begin(), f.excluded.end(), b.pair) != f.excluded.end();
    for (double x : b.lat_us) out << b.pair << "," << (b.with ? "with" : "without") << "," << ex << "," << b.steal_ms << "," << x << "\n";
  }
  if (!out) throw std::runtime_error("cannot write --dump " + path);
}

double quantile(std::vector<double> v, double q) { return v.empty() ? NAN : core::percentile(std::move(v), q); }

// Blocks in the alternating order; the view up over each run of adjacent "with" blocks.
std::uint64_t measure(const Options& o, const std::vector<std::string>& view_args, const std::string& tmp,
                      const std::function<void(std::int64_t)>& cycle, std::vector<Block>& blocks) {
  core::PeriodicLoop loop(1000.0);
  const auto n = static_cast<std::uint64_t>(o.block_ms);  // cycles at 1 kHz
  std::optional<View> view;
  std::uint64_t served = 0;
  int starts = 0;
  for (int i = 0; i < 2 * o.pairs; ++i) {
    Block b;
    b.pair = i / 2;
    b.with = with_at(i);
    if (!b.with && o.skip_baseline) continue;
    if (b.with && !view) view.emplace(view_args, tmp + "/view" + std::to_string(starts++) + ".log", o.side);
    if (!b.with && view) {
      served += view->stop();
      view.reset();
    }
    const long rows0 = view ? view->master_rows() : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(o.settle_ms));
    b.lat_us.reserve(n);
    const double s0 = steal_ms();
    loop.run([&](const core::Tick& t) {
      b.lat_us.push_back(static_cast<double>(t.lateness_ns) * 1e-3);
      cycle(t.woke_ns);
      return t.cycle + 1 < n;
    });
    b.steal_ms = steal_ms() - s0;
    if (view) {
      const long rows1 = view->master_rows();
      b.view_rows = rows0 < 0 || rows1 < 0 ? -1 : rows1 - rows0;
    }
    blocks.push_back(std::move(b));
    const Block* w = find_block(blocks, i / 2, true);
    const Block* z = find_block(blocks, i / 2, false);
    if (i % 2 == 1 && w && z) {
      const double w99 = core::percentile(w->lat_us, 0.99), z99 = core::percentile(z->lat_us, 0.99);
      std::printf("%-5d %-6s %10.2f %10.2f %8.3f %9.3f %9.0f %9.0f %9ld\n", i / 2, with_at(i - 1) ? "AB" : "BA", w99,
                  z99, w99 / z99, core::percentile(w->lat_us, 0.5) / core::percentile(z->lat_us, 0.5), w->steal_ms,
                  z->steal_ms, w->view_rows);
    } else if (i % 2 == 1 && w) {
      std::printf("%-5d %-6s %10.2f %10s %8s %9s %9.0f %9s %9ld\n", i / 2, "A", core::percentile(w->lat_us, 0.99), "-", "-",
                  "-", w->steal_ms, "-", w->view_rows);
    }
    std::fflush(stdout);
  }
  if (view) served += view->stop();
  return served;
}

void report(teleop::bench::Verdict& v, const Figures& f, const Options& o, std::uint64_t served, double target,
            double target_interval) {
  const double med = quantile(f.pair_p99, 0.5);
  std::printf("%-44s %10.2f %10.2f\n", "pooled p99_us with / without the view", f.p99_with, f.p99_base);
  std::printf("%-44s %10.2f %10.2f\n", "pooled p50_us with / without the view", f.p50_with, f.p50_base);
  std::printf("pooled p99 ratio with/without: %.3f, 90%% interval %.3f..%.3f (paired bootstrap: %zu of %d resamples of "
              "the %zu pairs, seed %llu)\n",
              f.p99.estimate, f.p99.lo, f.p99.hi, f.p99.resamples, o.resamples, f.kept.size(),
              static_cast<unsigned long long>(o.seed));
  std::printf("per-pair p99 ratio: median %.3f, quartiles %.3f..%.3f, min %.3f, max %.3f (for information)\n", med,
              quantile(f.pair_p99, 0.25), quantile(f.pair_p99, 0.75), quantile(f.pair_p99, 0.0), quantile(f.pair_p99, 1.0));
  std::printf("host steal time: %.0f ms in the with-blocks, %.0f ms in the without-blocks kept; pairs left out: %zu of %zu",
              f.steal_with_ms, f.steal_base_ms, f.excluded.size(), f.kept.size() + f.excluded.size());
  if (o.max_steal_ms >= 0) {
    std::printf(" (steal > %.0f ms in either block)", o.max_steal_ms);
    for (std::size_t i = 0; i < f.excluded.size(); ++i) std::printf("%s%d", i ? ", " : ": pairs ", f.excluded[i]);
    std::printf("\n");
  } else {
    std::printf(" (--max-steal-ms not set)\n");
  }
  if (!v.errors() && served == 0) v.project_failed("the browser-like client was served no page request");
  if (!v.errors() && f.view_rows_min <= 0) {
    v.project_failed("the view received no samples during some with-block (rows " + std::to_string(f.view_rows_min) + ")");
  }
  v.project.update({{"p99_us", f.p99_with}, {"p50_us", f.p50_with}, {"served", served}, {"pairs", f.kept.size()},
                    {"pairs_excluded", f.excluded.size()}, {"view_rows_min", f.view_rows_min},
                    {"steal_ms", f.steal_with_ms}, {"resamples", f.p99.resamples}, {"seed", o.seed},
                    {"max_steal_ms", o.max_steal_ms >= 0 ? nlohmann::json(o.max_steal_ms) : nlohmann::json(nullptr)}});
  v.baseline.update({{"p99_us", f.p99_base}, {"p50_us", f.p50_base}, {"steal_ms", f.steal_base_ms}});
  const auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  v.ratios["p99"] = num(f.p99.estimate);  // the verdict's figure: pooled p99 with / pooled p99 without
  v.ratios["p99_pooled"] = num(f.p99.estimate);
  v.ratios["p99_ci90_lo"] = num(f.p99.lo);
  v.ratios["p99_ci90_hi"] = num(f.p99.hi);
  v.ratios["p99_pair_median"] = num(med);
  v.ratios["p99_q25"] = num(quantile(f.pair_p99, 0.25));
  v.ratios["p99_q75"] = num(quantile(f.pair_p99, 0.75));
  v.ratios["p99_min"] = num(quantile(f.pair_p99, 0.0));
  v.ratios["p99_max"] = num(quantile(f.pair_p99, 1.0));
  v.ratio("p50_pooled", f.p50_with, f.p50_base);
  v.ratios["p50_median"] = num(quantile(f.pair_p50, 0.5));
  const double dev = std::abs(f.p99.estimate - 1.0);
  // A percentile bootstrap over a handful of pairs is too narrow (it cannot see the spread it was
  // not shown): below kMinPairs kept pairs the interval is printed but its target is not measured.
  const double dev_ci = f.kept.size() >= kMinPairs ? std::max(std::abs(f.p99.lo - 1.0), std::abs(f.p99.hi - 1.0)) : NAN;
  if (f.kept.size() < kMinPairs) {
    std::printf("the 90%% interval's target needs at least %zu pairs kept (%zu): not measured\n", kMinPairs, f.kept.size());
  }
  v.target("abs(pooled p99 ratio - 1)", std::isfinite(dev) ? dev : NAN, teleop::bench::Cmp::AtMost, target);
  v.target("90% interval: max abs(bound - 1)", std::isfinite(dev_ci) ? dev_ci : NAN, teleop::bench::Cmp::AtMost,
           target_interval);
  // What the interval says about the view, in words (the targets above decide the exit code).
  const double lo = 1.0 - target_interval, hi = 1.0 + target_interval;
  std::string reading = "not_measured";
  if (std::isfinite(dev_ci)) {
    reading = f.p99.lo >= lo && f.p99.hi <= hi   ? "within"
              : f.p99.hi < lo || f.p99.lo > hi ? "beyond"
                                               : "not_resolved";
  }
  v.project["reading"] = reading;
  if (reading == "within") {
    std::printf("reading: the view changes the loop's p99 lateness by less than %.0f %% (90%% interval inside %.2f..%.2f)\n",
                100 * target_interval, lo, hi);
  } else if (reading == "beyond") {
    std::printf("reading: the view changes the loop's p99 lateness by more than %.0f %% (90%% interval outside %.2f..%.2f)\n",
                100 * target_interval, lo, hi);
  } else if (reading == "not_resolved") {
    std::printf("reading: not resolved: the 90%% interval %.3f..%.3f reaches beyond %.2f..%.2f; more pairs narrow it "
                "(about as 1/sqrt(pairs))\n",
                f.p99.lo, f.p99.hi, lo, hi);
  }
}

// The loop's DDS partner (--mode dds: two participants of one session, the peer's 1 kHz loop in
// a thread) or the log writer (--mode csv). The participants are created before the caller goes
// real-time, as a node creates its own (their threads stay SCHED_OTHER); the threads after.
struct Pair {
  std::uint64_t session = 0;
  std::uint32_t domain = 0;
  std::optional<Side> a, b;
  std::atomic<bool> stop{false};
  std::thread peer, writer;
  Pair(bool dds_mode, const std::string& xml) {
    session = 1000003ull * static_cast<std::uint64_t>(getpid()) + 7;
    domain = static_cast<std::uint32_t>(1 + session % 229);  // setup::effective_domain's rule
    if (!dds_mode) return;
    const std::string base = "teleop/" + std::to_string(session) + "/";
    const dds::QosProfile qos = dds::make_qos_profile("udp", 500.0, 500.0, 1);
    a.emplace(domain, xml, qos, base + "m2s", base + "s2m");
    b.emplace(domain, xml, qos, base + "s2m", base + "m2s");
    if (!a->w.wait_matched(1, std::chrono::seconds(10)) || !b->w.wait_matched(1, std::chrono::seconds(10))) {
      throw std::runtime_error("the pair's participants did not match within 10 s");
    }
  }
  void start(const std::string& dir) {
    if (b) {
      peer = std::thread([this] {
        core::PeriodicLoop pl(1000.0, &stop);
        pl.run([this](const core::Tick& t) {
          b->cycle(t.woke_ns, session);
          return true;
        });
      });
    } else {
      writer = std::thread(write_logs, dir, 1000.0, std::cref(stop));
    }
  }
  void cycle(std::int64_t now) {
    if (a) a->cycle(now, session);
  }
  ~Pair() {
    stop.store(true);
    if (peer.joinable()) peer.join();
    if (writer.joinable()) writer.join();
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-view: loop lateness with and without the live view (same run, interleaved pairs of blocks)"};
  Options o;
  o.teleop = (fs::read_symlink("/proc/self/exe").parent_path() / "teleop").string();
  bool no_rt = false;
  double target = 0.10, target_interval = -1;
  teleop::bench::CommonFlags flags;
  teleop::bench::CpuLatencyFlag cpu_latency_flag;
  app.add_option("--pairs", o.pairs, "pairs of blocks (with / without the view)")->check(CLI::Range(1, 10000));
  app.add_option("--block-ms", o.block_ms, "length of one measured block")->check(CLI::Range(100, 600000));
  app.add_option("--settle-ms", o.settle_ms, "idle before each measured block, either kind")->check(CLI::Range(0, 60000));
  app.add_option("--mode", o.mode, "dds (the view's DDS feed, default) or csv (the log-following view)")
      ->check(CLI::IsMember({"dds", "csv"}));
  app.add_option("--resamples", o.resamples, "bootstrap resamples for the 90% interval")->check(CLI::Range(100, 1000000));
  app.add_option("--seed", o.seed, "seed of the bootstrap's draws (SplitMix64)");
  app.add_option("--max-steal-ms", o.max_steal_ms,
                 "leave out (of both arms) every pair with more host steal time than this in either block; default: keep all");
  app.add_option("--teleop", o.teleop, "the teleop executable that serves the view");
  app.add_option("--dump", o.dump, "write every sample (pair, arm, excluded, steal_ms, lateness_us) to this CSV");
  app.add_option("--target", target, "target: |pooled p99 ratio - 1| at most this");
  app.add_option("--target-interval", target_interval,
                 "target: both bounds of the 90% interval within this of 1 (default: --target)");
  app.add_flag("--no-rt", no_rt, "SCHED_OTHER (no SCHED_FIFO / mlockall)");
  app.add_option("--loop-cpu", o.loop_cpu, "pin the measured loop to this CPU, both arms (-1: not pinned)")
      ->check(CLI::Range(-1, CPU_SETSIZE - 1));
  app.add_option("--view-cpus", o.view_cpus,
                 "run the view and the browser-like client on these CPUs (a CPU list as taskset -c takes it), e.g. away from --loop-cpu; "
                 "default: every CPU this process may use");
  flags.add_to(app);
  cpu_latency_flag.add_to(app);
  CLI11_PARSE(app, argc, argv);
  const core::CpuLatencyRequest cpu_latency = cpu_latency_flag.hold();
  if (target_interval < 0) target_interval = target;
  try {
    if (o.view_cpus.empty()) {
      if (sched_getaffinity(0, sizeof o.side, &o.side) != 0) throw std::invalid_argument("sched_getaffinity failed");
    } else {
      o.side = parse_cpu_list(o.view_cpus, "--view-cpus");
    }
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "bench-view: %s\n", e.what());
    return 2;
  }
  o.skip_baseline = flags.skip_baseline;

  const bool dds_mode = o.mode == "dds";
  const std::string xml = dds::localhost_config_xml();
  char tmpl[] = "/tmp/bench-view-XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  const std::string tmp = tmpl, dir = tmp + "/run";
  fs::create_directories(dir);
  teleop::bench::Verdict v("view", flags);
  if (o.skip_baseline) v.baseline_missing("the loop without the view", "skipped (--skip-baseline)");
  std::vector<Block> blocks;
  std::uint64_t served = 0;
  core::RealtimeReport rep;
  const std::string load0 = loadavg();
  const std::int64_t t0 = core::mono_ns();
  try {
    Pair pair(dds_mode, xml);
    std::vector<std::string> view_args{o.teleop, "view", "--port", "0"};
    if (dds_mode) {
      view_args.insert(view_args.end(), {"--session", std::to_string(pair.session), "--domain", std::to_string(pair.domain)});
    } else {
      view_args.push_back(dir);
    }
    core::RealtimeOptions rt;
    if (no_rt) {
      rt.fifo = false;
      rt.lock_memory = false;
    }
    rep = core::apply_realtime(rt);
    if (!rep.ok()) std::fprintf(stderr, "warning: %s\n", rep.warning.c_str());
    pair.start(dir);  // the peer thread before the pin: only the measured loop is pinned
    if (o.loop_cpu >= 0) {
      core::RealtimeOptions pin;
      pin.fifo = false;
      pin.lock_memory = false;
      pin.timer_slack_ns = 0;
      pin.cpu = o.loop_cpu;
      const core::RealtimeReport pr = core::apply_realtime(pin);
      if (!pr.affinity_applied) throw std::runtime_error("--loop-cpu " + std::to_string(o.loop_cpu) + ": " + pr.warning);
    }
    std::printf("bench-view: %s mode, 1000 Hz, %d pairs of %d ms blocks (order alternating), settle %d ms, policy %s, "
                "%s, loop cpu %s, view cpus %s, load %s\n",
                o.mode.c_str(), o.pairs, o.block_ms, o.settle_ms, rep.policy_string().c_str(),
                cpu_latency.describe().c_str(), o.loop_cpu >= 0 ? std::to_string(o.loop_cpu).c_str() : "any",
                o.view_cpus.empty() ? "any" : o.view_cpus.c_str(), load0.c_str());
    std::printf("%-5s %-6s %10s %10s %8s %9s %9s %9s %9s\n", "pair", "order", "p99_with", "p99_base", "ratio",
                "p50_ratio", "steal_w", "steal_b", "view_rows");
    served = measure(o, view_args, tmp, [&pair](std::int64_t now) { pair.cycle(now); }, blocks);
  } catch (const std::exception& e) {
    v.project_failed(e.what());
  }
  to_sched_other();  // the statistics take seconds of CPU: not at the loop's priority
  const std::string load1 = loadavg();
  v.project.update({{"mode", o.mode}, {"block_ms", o.block_ms}, {"settle_ms", o.settle_ms},
                    {"policy", rep.policy_string()}, {"cpu_latency", cpu_latency.describe()},
                    {"loop_cpu", o.loop_cpu}, {"view_cpus", o.view_cpus.empty() ? "any" : o.view_cpus}, {"load_start", load0}, {"load_end", load1}});
  const Figures f = analyse(blocks, o);
  if (!o.dump.empty()) dump(o.dump, blocks, f, o);
  report(v, f, o, served, target, target_interval);
  const double wall_s = static_cast<double>(core::mono_ns() - t0) * 1e-9;
  v.project["wall_s"] = wall_s;
  std::printf("load average at the end: %s; the bench took %.1f s\n", load1.c_str(), wall_s);
  fs::remove_all(tmp);
  return v.finish();
}
