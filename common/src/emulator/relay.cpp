#include "teleop/emulator/relay.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <condition_variable>
#include <filesystem>
#include <limits>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "teleop/core/file.hpp"
#include "teleop/core/csv_logger.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/delay_line.hpp"
#include "teleop/net/inline_link.hpp"
#include "teleop/setup/dds.hpp"

namespace teleop::emulator {
namespace {

// What one sample costs on the wire for `rate`: the inline link's and the virtual runner's figure.
constexpr std::size_t kWireBytes = net::kStateWireBytes;
static_assert(sizeof(teleop_msg_State) == sizeof(core::StateMsg), "the DDS sample and core::StateMsg differ in size");

struct Held {
  teleop_msg_State s;
  std::int64_t release_ns;
};

// One direction. Everything below `mu` is guarded by it: the listener (Cyclone's receive thread)
// and the release thread both touch the channel, the line, the trace and the statistics.
struct Lane {
  const char* name;
  std::uint32_t index;
  bool anchor_sender_stamp;
  bool hop_compensation;
  std::int64_t epoch;
  dds::Writer<teleop_msg_State> writer;
  std::mutex mu;
  std::condition_variable cv;
  net::Channel channel;
  core::CsvLogger trace;
  net::DelayLine<Held> line;
  std::vector<teleop_msg_State> batch;
  std::vector<double> delay_ms, hop_us, late_us, inline_us;
  // The hop out of the relay is the same kind of DDS delivery as the hop in, which is measured on
  // every sample (arrival - sender stamp): its 10th percentile over the last 256 samples is what
  // a release is brought forward by, so that the receiver sees the set delay, not delay + a hop.
  // The low quantile keeps early deliveries rare (docs/delay.md).
  core::WindowQuantile hop_est{256, 0.10, 32};
  std::int64_t last_raw_ns = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_adj_ns = std::numeric_limits<std::int64_t>::min();
  double delay_sum_ms = 0, delay_max_ms = 0;
  std::uint64_t released = 0;
  std::int64_t target_ns = core::kNeverNs;  // what the release thread is sleeping towards
  bool closed = false;              // no more ingest (shutdown)
  bool done = false;                // release thread: exit
  // Declared last, destroyed first: deleting the reader waits for a running listener, which uses
  // every member above.
  dds::Reader<teleop_msg_State> reader;

  /// Everything one direction's lane is built from.
  struct Options {
    const char* name;            ///< "m2s" / "s2m"
    std::uint32_t index;         ///< 0 / 1, in NetemStats
    bool anchor_sender_stamp;
    bool hop_compensation;       ///< only with anchor_sender_stamp
    net::Schedule schedule;
    std::uint64_t seed;
    std::int64_t epoch_ns;
    std::string rx_partition, tx_partition;  ///< the sender's .tx (read here), the receiver's .rx
    std::string trace_path;
    int flush_ms;
    std::size_t expected_samples;  ///< preallocated, so the listener does not allocate
  };

  Lane(Options o, const dds::Participant& pp, const dds::Topic<teleop_msg_State>& topic, const dds::QosProfile& qos)
      : name(o.name),
        index(o.index),
        anchor_sender_stamp(o.anchor_sender_stamp),
        hop_compensation(o.anchor_sender_stamp && o.hop_compensation),
        epoch(o.epoch_ns),
        writer(pp, topic, qos, o.tx_partition),
        channel(std::move(o.schedule), o.seed, o.epoch_ns),
        trace(o.trace_path, {"seq", "t_recv_s", "t_release_s", "fate"}, 1 << 16, o.flush_ms),
        reader(pp, topic, qos, o.rx_partition) {
    const std::size_t expected = o.expected_samples;
    line.reserve(std::min<std::size_t>(expected, 1 << 16));
    batch.reserve(256);
    delay_ms.reserve(expected);
    hop_us.reserve(expected);
    late_us.reserve(expected);
    inline_us.reserve(expected);
  }

  // Writes every copy due at `now`; returns how many. Called with `mu` held, so two threads never
  // interleave their writes out of release order.
  std::size_t release_due(std::int64_t now) {
    Held h;
    std::size_t n = 0;
    while (line.pop_due(now, h)) {
      const std::int64_t t = core::mono_ns();
      writer.write(h.s);
      late_us.push_back(static_cast<double>(t - h.release_ns) * 1e-3);
      ++released;
      ++n;
    }
    return n;
  }

  // DATA_AVAILABLE listener, on Cyclone's receive thread.
  void on_arrival() {
    std::lock_guard<std::mutex> lk(mu);
    if (closed) return;
    batch.clear();
    reader.take_all(batch);
    const std::int64_t now = core::mono_ns();
    for (const auto& s : batch) {
      std::int64_t anchor = now;
      if (anchor_sender_stamp && s.hdr.t_mono_ns <= now && now - s.hdr.t_mono_ns < 10 * core::kNsPerS) {
        anchor = s.hdr.t_mono_ns;
        hop_us.push_back(static_cast<double>(now - anchor) * 1e-3);
        hop_est.add(static_cast<double>(now - anchor));
      }
      const std::int64_t comp = (hop_compensation && anchor != now && hop_est.count() > 0)
                                    ? static_cast<std::int64_t>(hop_est.value())
                                    : 0;
      const net::Decision d = channel.on_send(anchor, kWireBytes);
      const double t_recv = core::ns_to_s(now - epoch);
      if (d.lost()) {
        trace.log({static_cast<double>(s.hdr.seq), t_recv, NAN, 0.0});
        continue;
      }
      const double fate = d.duplicated() ? 2.0 : (d.reordered ? 3.0 : 1.0);
      for (std::int64_t r : d.releases()) {
        // Brought forward by the hop estimate, never before the send; a copy the channel keeps in
        // order stays in order when the estimate moves.
        std::int64_t adj = std::max(anchor, r - comp);
        if (r >= last_raw_ns) {
          adj = std::max(adj, last_adj_ns);
          last_raw_ns = r;
          last_adj_ns = adj;
        }
        line.push(adj, Held{s, adj});
        const double dm = static_cast<double>(r - anchor) * 1e-6;
        delay_ms.push_back(dm);
        delay_sum_ms += dm;
        delay_max_ms = std::max(delay_max_ms, dm);
        trace.log({static_cast<double>(s.hdr.seq), t_recv, core::ns_to_s(adj - epoch), fate});
      }
    }
    // Already due (no delay, or the hop took longer than the delay): out from here, a hand-off to
    // the release thread would add its wake-up. on_arrival_us: arrival to written, for those.
    if (release_due(core::mono_ns()) > 0) inline_us.push_back(static_cast<double>(core::mono_ns() - now) * 1e-3);
    if (!line.empty() && line.next_release_ns() < target_ns) cv.notify_one();
  }

  void release_loop(std::int64_t spin_ns) {
    std::unique_lock<std::mutex> lk(mu);
    while (!done) {
      const std::int64_t next = line.next_release_ns();
      if (next == core::kNeverNs) {
        target_ns = core::kNeverNs;
        cv.wait_for(lk, std::chrono::milliseconds(20));
        continue;
      }
      target_ns = next;
      const std::int64_t now = core::mono_ns();
      if (spin_ns > 0) {
        if (now < next - spin_ns) {
          // Woken early by an earlier arrival or at the deadline: either way, look again.
          cv.wait_until(lk, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next - spin_ns)));
          continue;
        }
        if (now < next) {
          lk.unlock();
          while (core::mono_ns() < next) core::cpu_relax();  // bounded by spin_ns
          lk.lock();
        }
      } else {
        // Condition variable to 150 µs before, then an absolute clock_nanosleep to the release.
        if (now < next - 150'000) {
          cv.wait_until(lk, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next - 150'000)));
          continue;
        }
        if (now < next) {
          lk.unlock();
          core::sleep_until_ns(next);
          lk.lock();
        }
      }
      release_due(core::mono_ns());
    }
  }

  nlohmann::json summary() const {
    const auto& st = channel.stats();
    auto us = [](const std::vector<double>& v) { return core::to_json(core::percentile_summary(v)); };
    return {{"received", st.sent},
            {"dropped", st.dropped},
            {"duplicated", st.duplicated},
            {"reordered", st.reordered},
            {"corrupted", st.corrupted},
            {"overlimit", st.overlimit},
            {"released", released},
            {"held_at_exit", line.size()},
            {"delay_ms", core::to_json(core::percentile_summary(delay_ms))},
            {"hop_in_us", us(hop_us)},
            {"release_late_us", us(late_us)},
            {"on_arrival_us", us(inline_us)},
            {"hop_compensation", hop_compensation},
            {"hop_out_estimate_us", hop_compensation && hop_est.count() > 0 ? hop_est.value() * 1e-3 : 0.0},
            {"netem", channel.active_spec().to_string()}};
  }
};

// One direction's lane options from the config: the partitions it reads and writes, its schedule,
// seed and trace file.
Lane::Options lane_options(const setup::ExperimentConfig& cfg, const RelayOptions& opt, const setup::Partitions& parts,
                           bool m2s, std::int64_t epoch_ns) {
  Lane::Options o;
  o.name = m2s ? "m2s" : "s2m";
  o.index = m2s ? 0 : 1;
  o.anchor_sender_stamp = opt.anchor_sender_stamp;
  o.hop_compensation = opt.hop_compensation;
  o.schedule = m2s ? cfg.network.m2s : cfg.network.s2m;
  o.seed = setup::channel_seed(cfg, m2s);
  o.epoch_ns = epoch_ns;
  o.rx_partition = m2s ? parts.m2s_tx : parts.s2m_tx;
  o.tx_partition = m2s ? parts.m2s_rx : parts.s2m_rx;
  o.trace_path = opt.out_dir + "/netem_" + o.name + ".csv";
  o.flush_ms = static_cast<int>(cfg.log_flush_ms);
  // Enough for the run at 2 kHz (duplicates) so that the listener does not allocate; capped.
  o.expected_samples = static_cast<std::size_t>(std::min(cfg.duration_s * 2200.0 + 4096.0, 4.0e6));
  return o;
}

// The relay's side of the control topic: NetemStats out at stats_hz, the nodes' stop in.
class ControlLink {
 public:
  ControlLink(const setup::ExperimentConfig& cfg, const dds::Participant& pp, const setup::Partitions& parts)
      : session_id_(cfg.session_id),
        ctl_topic_(pp, "teleop_control"),
        stats_topic_(pp, "teleop_netem_stats"),
        qos_(dds::make_qos_profile("reliable", 1e6, 1e6, 16)),
        ctl_reader_(pp, ctl_topic_, qos_, parts.control),
        stats_writer_(pp, stats_topic_, qos_, parts.control) {
    ctl_.reserve(16);
  }

  void publish_stats(Lane& lane) {
    core::NetemStatsMsg st;
    st.seq = ++stats_seq_;
    st.session_id = session_id_;
    st.t_mono_ns = core::mono_ns();
    st.direction = lane.index;
    {
      std::lock_guard<std::mutex> lk(lane.mu);
      const auto& cs = lane.channel.stats();
      st.received = cs.sent;
      st.dropped = cs.dropped;
      st.duplicated = cs.duplicated;
      st.reordered = cs.reordered;
      st.released = lane.released;
      st.delay_mean_ms = lane.delay_ms.empty() ? 0.0 : lane.delay_sum_ms / static_cast<double>(lane.delay_ms.size());
      st.delay_max_ms = lane.delay_max_ms;
    }
    stats_writer_.write(dds::to_dds(st));
  }

  /// Waits up to `timeout` for control messages; true when this session's STOP or ESTOP came.
  bool wait_for_stop(std::chrono::milliseconds timeout) {
    ctl_reader_.wait(timeout);
    ctl_.clear();
    ctl_reader_.take_all(ctl_);
    bool stop = false;
    for (const auto& c : ctl_) {
      stop = stop || (c.session_id == session_id_ &&
                      (c.command == teleop_msg_CMD_STOP || c.command == teleop_msg_CMD_ESTOP));
    }
    return stop;
  }

 private:
  std::uint64_t session_id_;
  dds::Topic<teleop_msg_Control> ctl_topic_;
  dds::Topic<teleop_msg_NetemStats> stats_topic_;
  dds::QosProfile qos_;
  dds::Reader<teleop_msg_Control> ctl_reader_;
  dds::Writer<teleop_msg_NetemStats> stats_writer_;
  std::vector<teleop_msg_Control> ctl_;
  std::uint64_t stats_seq_ = 0;
};

// Serves the control topic until this session's stop (plus a short drain), `stop`, or `hard_end`.
void serve(ControlLink& ctl, Lane& m2s, Lane& s2m, double stats_hz, std::int64_t epoch, std::int64_t hard_end,
           std::atomic<bool>& stop) {
  std::int64_t drain_until = -1;
  std::int64_t next_stats = epoch;
  const std::int64_t stats_period = core::s_to_ns(1.0 / stats_hz);
  while (!stop.load()) {
    const bool stop_msg = ctl.wait_for_stop(std::chrono::milliseconds(10));
    const std::int64_t now = core::mono_ns();
    if (now >= next_stats) {
      ctl.publish_stats(m2s);
      ctl.publish_stats(s2m);
      next_stats = std::max(next_stats + stats_period, now);
    }
    if (stop_msg && drain_until < 0) drain_until = now + core::s_to_ns(0.2);  // the nodes are stopping: a short drain, then exit
    if ((drain_until >= 0 && now >= drain_until) || now >= hard_end) break;
  }
}

}  // namespace

int run_relay(const setup::ExperimentConfig& cfg, const RelayOptions& opt, std::atomic<bool>& stop) {
  core::require_range("spin_us", opt.spin_us, 0.0, 1000.0);
  core::require_range("stats_hz", opt.stats_hz, 0.1, 1000.0);
  // Before the participant: Cyclone's receive threads (which run the arrival listener) inherit
  // the policy, the priority and the timer slack of the thread that creates them.
  core::RealtimeOptions rto;
  rto.priority = opt.priority;
  const core::RealtimeReport rt = core::apply_realtime(rto);
  if (!rt.warning.empty()) spdlog::warn("netem: {}", rt.warning);
  const core::CpuLatencyRequest cpu_latency(opt.cpu_latency_us);  // held until the emulator returns
  if (!cpu_latency.warning().empty()) spdlog::warn("netem: {}", cpu_latency.warning());

  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);  // a hand-started relay's --out, like teleop run's
  if (ec) throw core::ConfigError("--out " + opt.out_dir + ": cannot create directory: " + ec.message());
  const setup::Partitions parts = setup::partitions_for(cfg);
  dds::Participant pp(setup::effective_domain(cfg), setup::cyclone_xml_for(cfg, setup::Participant::Netem));
  dds::Topic<teleop_msg_State> topic(pp, "teleop_state");
  ControlLink ctl(cfg, pp, parts);
  const dds::QosProfile qos = dds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth);

  const std::int64_t epoch = core::mono_ns();
  Lane m2s(lane_options(cfg, opt, parts, true, epoch), pp, topic, qos);
  Lane s2m(lane_options(cfg, opt, parts, false, epoch), pp, topic, qos);

  const auto spin_ns = static_cast<std::int64_t>(opt.spin_us * 1e3);
  std::thread rel_m2s([&] { m2s.release_loop(spin_ns); });
  std::thread rel_s2m([&] { s2m.release_loop(spin_ns); });
  m2s.reader.on_data([&m2s] { m2s.on_arrival(); });
  s2m.reader.on_data([&s2m] { s2m.on_arrival(); });
  // Samples that arrived before the listeners were installed.
  m2s.on_arrival();
  s2m.on_arrival();

  serve(ctl, m2s, s2m, opt.stats_hz, epoch, epoch + core::s_to_ns(cfg.duration_s + cfg.dds.match_timeout_s + 10.0), stop);
  for (Lane* l : {&m2s, &s2m}) {
    std::lock_guard<std::mutex> lk(l->mu);
    l->closed = true;
    l->done = true;
    l->cv.notify_all();
  }
  rel_m2s.join();
  rel_s2m.join();

  nlohmann::json nj;
  for (Lane* l : {&m2s, &s2m}) {
    std::lock_guard<std::mutex> lk(l->mu);
    l->trace.close();
    nj[l->name] = l->summary();
  }
  nj["policy"] = rt.policy_string();
  nj["spin_us"] = opt.spin_us;
  nj["anchor"] = opt.anchor_sender_stamp ? "sender_stamp" : "arrival";
  core::write_file_atomic(opt.out_dir + "/netem.json", nj.dump(2) + "\n");
  return 0;
}

setup::ExperimentConfig load_relay_config(const RelayRequest& req) {
  if (req.config.empty()) {
    throw core::ConfigError("--config is required in relay mode (or give --link MASTER_IF,SLAVE_IF for link mode)");
  }
  std::vector<std::string> sets = req.sets;
  for (auto& o : setup::netem_overrides(req.m2s_words, req.s2m_words)) sets.push_back(std::move(o));
  setup::ExperimentConfig cfg = setup::load_experiment(req.config, sets);
  if (cfg.network.mode == setup::NetworkMode::Link) {
    throw core::ConfigError(req.config + ": network.mode is link: run teleop-netem --link MASTER_IF,SLAVE_IF on the host in the middle");
  }
  if (!cfg.network.enabled) {
    throw core::ConfigError(req.config + ": no `network:` section and no --netem-m2s/--netem-s2m: nothing to emulate");
  }
  return cfg;
}

}  // namespace teleop::emulator
