// Virtual time: both nodes, their devices and controllers, and the same net::Channel models as the
// live emulator, on one discrete-event clock. Events: node cycles on each node's own grid and
// sample releases from the channels; at equal times the master cycles first. Deterministic for a
// given config and seed (no wall clock, no threads, portable RNG in the channel).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include "teleop/runner/virtual.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/error.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/delay_line.hpp"
#include "teleop/net/inline_link.hpp"
#include "teleop/setup/factory.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/runner/run.hpp"
#include "teleop/node/summary.hpp"

namespace teleop::runner {
namespace {

/// Synchronous CSV writer (virtual runs produce rows far faster than real time, so the loop's
/// lossy ring would drop them); same format as core::CsvLogger.
class SyncCsv {
 public:
  SyncCsv(const std::string& path, const std::vector<std::string>& cols) : path_(path) {
    f_ = std::fopen(path.c_str(), "w");
    if (!f_) throw core::ConfigError("cannot write '" + path + "'");
    std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);  // fewer write calls; rows are small
    std::string h;
    for (std::size_t i = 0; i < cols.size(); ++i) h += (i ? "," : "") + cols[i];
    h += "\n";
    std::fputs(h.c_str(), f_);
  }
  ~SyncCsv() {
    if (f_) std::fclose(f_);
  }
  SyncCsv(const SyncCsv&) = delete;
  SyncCsv& operator=(const SyncCsv&) = delete;
  void row(std::span<const double> r) {
    // One row formatted into a buffer and written with one call: per-cell stdio calls cost more
    // than the formatting (profile of a 30 s SCARA run).
    line_.resize(r.size() * 32 + 2);
    char* p = line_.data();
    char* const end = p + line_.size();
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i) *p++ = ',';
      const double v = r[i];
      if (std::isnan(v)) {
        p = std::copy_n("nan", 3, p);
      } else if (std::isinf(v)) {
        p = v > 0 ? std::copy_n("inf", 3, p) : std::copy_n("-inf", 4, p);
      } else {
        p = std::to_chars(p, end, v).ptr;  // shortest round-trip form: read back bit-exact
      }
    }
    *p++ = '\n';
    std::fwrite(line_.data(), 1, static_cast<std::size_t>(p - line_.data()), f_);
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  std::vector<char> line_;
};

struct Direction {
  const char* name;
  std::unique_ptr<net::Channel> channel;  // null = direct
  net::DelayLine<core::StateMsg> line;
  std::vector<double> delay_ms;
  std::unique_ptr<SyncCsv> trace;
};

// With a `network:` section each direction gets its channel (its seed, the run's epoch) and its
// trace; without one, both are direct.
void open_channels(const setup::ExperimentConfig& cfg, const std::string& out_dir, std::int64_t epoch, Direction& m2s,
                   Direction& s2m) {
  if (cfg.network.enabled) {
    m2s.channel = std::make_unique<net::Channel>(cfg.network.m2s, setup::channel_seed(cfg, true), epoch);
    s2m.channel = std::make_unique<net::Channel>(cfg.network.s2m, setup::channel_seed(cfg, false), epoch);
    const std::vector<std::string> tcols = {"seq", "t_recv_s", "t_release_s", "fate"};
    m2s.trace = std::make_unique<SyncCsv>(out_dir + "/netem_m2s.csv", tcols);
    s2m.trace = std::make_unique<SyncCsv>(out_dir + "/netem_s2m.csv", tcols);
  }
  for (Direction* d : {&m2s, &s2m}) d->line.reserve(1 << 14);
}

// A sample sent at `t` into direction `d`: straight to its line (after the relay's base latency)
// when direct, else through the channel (lost, or one or more copies at their release times), each
// fate in the trace.
void send_into(Direction& d, const core::StateMsg& msg, std::int64_t t, std::int64_t base_ns, std::int64_t epoch) {
  if (!d.channel) {
    d.line.push(t + base_ns, msg);
    return;
  }
  const net::Decision dec = d.channel->on_send(t, net::kStateWireBytes);
  if (dec.lost()) {
    const double row[] = {static_cast<double>(msg.hdr.seq), core::ns_to_s(t - epoch), NAN, 0.0};
    d.trace->row(row);
    return;
  }
  for (std::int64_t r : dec.releases()) {
    d.line.push(r + base_ns, msg);
    d.delay_ms.push_back(static_cast<double>(r - t) * 1e-6);
    const double row[] = {static_cast<double>(msg.hdr.seq), core::ns_to_s(t - epoch), core::ns_to_s(r + base_ns - epoch),
                          dec.duplicated() ? 2.0 : (dec.reordered ? 3.0 : 1.0)};
    d.trace->row(row);
  }
}

// The nodes' summaries and, with a network, the channels' account (netem.json), as a live run
// writes them.
void write_records(const setup::ExperimentConfig& cfg, const std::string& out_dir, const node::Node& master,
                   const node::Node& slave, Direction& m2s, Direction& s2m) {
  const core::LoopStats none{};
  node::SummaryBuilder ms(node::Role::Master), ss(node::Role::Slave);
  ms.finish(master, none, "virtual", 0, false, false);
  ss.finish(slave, none, "virtual", 0, false, false);
  ms.write(out_dir + "/master.json");
  ss.write(out_dir + "/slave.json");
  if (!cfg.network.enabled) return;
  nlohmann::json nj;
  for (Direction* d : {&m2s, &s2m}) {
    const auto& st = d->channel->stats();
    nj[d->name] = {{"received", st.sent},     {"dropped", st.dropped},     {"duplicated", st.duplicated},
                   {"reordered", st.reordered}, {"released", st.delivered}, {"delay_ms", core::to_json(core::percentile_summary(d->delay_ms))},
                   {"netem", d->channel->active_spec().to_string()}};
  }
  core::write_file_atomic(out_dir + "/netem.json", nj.dump(2) + "\n");
}

}  // namespace

bool run_virtual(const setup::ExperimentConfig& cfg, const std::string& out_dir, const std::atomic<bool>* stop) {
  setup::NodeParts mp = setup::build_parts(node::Role::Master, cfg);
  setup::NodeParts sp = setup::build_parts(node::Role::Slave, cfg);
  node::Node master(setup::node_params(node::Role::Master, cfg), std::move(mp.device), std::move(mp.controller));
  node::Node slave(setup::node_params(node::Role::Slave, cfg), std::move(sp.device), std::move(sp.controller));
  if (mp.reference) master.set_reference(mp.reference);
  master.reserve(static_cast<std::size_t>(cfg.duration_s * cfg.master.rate_hz) + 16);
  slave.reserve(static_cast<std::size_t>(cfg.duration_s * cfg.slave.rate_hz) + 16);

  const std::int64_t epoch = core::kNsPerS;  // stamps > 0, as on a real monotonic clock
  const std::int64_t base_ns = core::s_to_ns(cfg.network.relay_base_latency_us * 1e-6);
  Direction m2s{"m2s", nullptr, {}, {}, nullptr}, s2m{"s2m", nullptr, {}, {}, nullptr};
  open_channels(cfg, out_dir, epoch, m2s, s2m);

  SyncCsv mlog(out_dir + "/master.csv", node::Node::columns());
  SyncCsv slog(out_dir + "/slave.csv", node::Node::columns());

  const std::int64_t mper = core::s_to_ns(1.0 / cfg.master.rate_hz);
  const std::int64_t sper = core::s_to_ns(1.0 / cfg.slave.rate_hz);
  const std::int64_t mcycles = static_cast<std::int64_t>(cfg.duration_s * cfg.master.rate_hz);
  const std::int64_t scycles = static_cast<std::int64_t>(cfg.duration_s * cfg.slave.rate_hz);
  std::int64_t mk = 0, sk = 0;
  std::vector<core::StateMsg> arrivals;
  arrivals.reserve(256);

  auto cycle = [&](node::Node& n, Direction& in, Direction& out, std::int64_t t, SyncCsv& log) {
    arrivals.clear();
    core::StateMsg m;
    while (in.line.pop_due(t, m)) arrivals.push_back(m);
    const core::StateMsg o = n.cycle(t, t, arrivals, t);
    log.row(n.last_row());
    send_into(out, o, t, base_ns, epoch);
  };

  std::uint64_t events = 0;
  while (mk < mcycles || sk < scycles) {
    if (stop && (++events & 0x3ff) == 0 && stop->load()) return false;
    const std::int64_t tm = mk < mcycles ? epoch + mk * mper : std::numeric_limits<std::int64_t>::max();
    const std::int64_t ts = sk < scycles ? epoch + sk * sper : std::numeric_limits<std::int64_t>::max();
    if (tm <= ts) {
      cycle(master, s2m, m2s, tm, mlog);
      ++mk;
    } else {
      cycle(slave, m2s, s2m, ts, slog);
      ++sk;
    }
  }

  write_records(cfg, out_dir, master, slave, m2s, s2m);
  return true;
}

}  // namespace teleop::runner
