#include "teleop/node/relay.hpp"

#include <spdlog/spdlog.h>

#include <condition_variable>
#include <mutex>
#include <thread>

#include "teleop/core/csv_logger.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/waitset.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/delay_line.hpp"
#include "teleop/node/live.hpp"
#include "teleop/node/metrics.hpp"
#include "teleop/node/summary.hpp"

namespace teleop::node {
namespace {

std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

constexpr std::size_t kWireBytes = sizeof(teleop_msg_State) + 28 + 20 + 8;

struct Lane {
  const char* name;
  std::uint32_t index;
  net::Channel channel;
  dds::Reader<teleop_msg_State> reader;
  dds::Writer<teleop_msg_State> writer;
  core::CsvLogger trace;
  std::mutex mu;
  std::condition_variable cv;
  net::DelayLine<teleop_msg_State> line;
  std::vector<double> delay_ms;       // guarded by mu
  std::uint64_t released = 0;         // guarded by mu
  std::atomic<bool> done{false};

  Lane(const char* n, std::uint32_t idx, net::Schedule sched, std::uint64_t seed, std::int64_t epoch,
       const dds::Participant& pp, const dds::Topic<teleop_msg_State>& topic, const dds::QosProfile& qos,
       const std::string& rx_part, const std::string& tx_part, const std::string& trace_path, int flush_ms)
      : name(n),
        index(idx),
        channel(std::move(sched), seed, epoch),
        reader(pp, topic, qos, rx_part),
        writer(pp, topic, qos, tx_part),
        trace(trace_path, {"seq", "t_recv_s", "t_release_s", "fate"}, 1 << 16, flush_ms) {
    line.reserve(1 << 16);
    delay_ms.reserve(1 << 20);
  }
};

void release_loop(Lane& lane) {
  std::unique_lock<std::mutex> lk(lane.mu);
  while (!lane.done.load()) {
    const std::int64_t next = lane.line.next_release_ns();
    if (next == std::numeric_limits<std::int64_t>::max()) {
      lane.cv.wait_for(lk, std::chrono::milliseconds(20));
      continue;
    }
    const std::int64_t now = core::mono_ns();
    if (next > now + 200'000) {
      // Sleep on the condition variable (woken if an earlier sample arrives), then the last stretch
      // with an absolute clock_nanosleep: futex timeouts carry more slack than hrtimer sleeps.
      lane.cv.wait_until(lk, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next - 150'000)));
      continue;
    }
    if (next > now) {
      lk.unlock();
      core::sleep_until_ns(next);
      lk.lock();
    }
    teleop_msg_State s;
    const std::int64_t t = core::mono_ns();
    while (lane.line.pop_due(t, s)) {
      lk.unlock();
      lane.writer.write(s);
      lk.lock();
      ++lane.released;
    }
  }
}

}  // namespace

int run_relay(const ExperimentConfig& cfg, const RelayOptions& opt, std::atomic<bool>& stop) {
  const Partitions parts = partitions_for(cfg);
  dds::Participant pp(effective_domain(cfg), cyclone_xml_for(cfg));
  dds::Topic<teleop_msg_State> topic(pp, "teleop_state");
  dds::Topic<teleop_msg_Control> ctl_topic(pp, "teleop_control");
  dds::Topic<teleop_msg_NetemStats> stats_topic(pp, "teleop_netem_stats");
  const dds::QosProfile qos = dds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth);
  const dds::QosProfile ctl_qos = dds::make_qos_profile("reliable", 1e6, 1e6, 16);
  dds::Reader<teleop_msg_Control> ctl_reader(pp, ctl_topic, ctl_qos, parts.control);
  dds::Writer<teleop_msg_NetemStats> stats_writer(pp, stats_topic, ctl_qos, parts.control);

  const std::int64_t epoch = core::mono_ns();
  const int flush_ms = static_cast<int>(cfg.log_flush_ms);
  Lane m2s("m2s", 0, net::parse_schedule(cfg.network.m2s), mix(cfg.seed * 2 + 1), epoch, pp, topic, qos, parts.m2s_tx,
           parts.m2s_rx, opt.out_dir + "/netem_m2s.csv", flush_ms);
  Lane s2m("s2m", 1, net::parse_schedule(cfg.network.s2m), mix(cfg.seed * 2 + 2), epoch, pp, topic, qos, parts.s2m_tx,
           parts.s2m_rx, opt.out_dir + "/netem_s2m.csv", flush_ms);

  core::RealtimeOptions rto;
  rto.priority = 85;  // above the nodes: the emulator must not be the one that is late
  const core::RealtimeReport rt = core::apply_realtime(rto);
  if (!rt.warning.empty()) spdlog::warn("netem: {}", rt.warning);

  std::thread rel_m2s([&] { core::apply_realtime(rto); release_loop(m2s); });
  std::thread rel_s2m([&] { core::apply_realtime(rto); release_loop(s2m); });

  dds::WaitSet ws(pp);
  ws.attach(m2s.reader, 0);
  ws.attach(s2m.reader, 1);
  std::vector<teleop_msg_State> batch;
  batch.reserve(256);
  std::vector<teleop_msg_Control> ctl;
  ctl.reserve(16);
  const std::int64_t hard_end = epoch + core::s_to_ns(cfg.duration_s + cfg.dds.match_timeout_s + 10.0);
  std::int64_t drain_until = -1;
  std::int64_t next_stats = epoch;
  std::uint64_t stats_seq = 0;
  const std::int64_t stats_period = core::s_to_ns(1.0 / opt.stats_hz);

  auto ingest = [&](Lane& lane) {
    batch.clear();
    lane.reader.take_all(batch);
    const std::int64_t now = core::mono_ns();
    for (const auto& s : batch) {
      std::int64_t anchor = now;
      if (opt.anchor_sender_stamp && s.hdr.t_mono_ns <= now && now - s.hdr.t_mono_ns < 10 * core::kNsPerS) {
        anchor = s.hdr.t_mono_ns;
      }
      const net::Decision d = lane.channel.on_send(anchor, kWireBytes);
      const double t_recv = core::ns_to_s(now - epoch);
      if (d.lost()) {
        lane.trace.log({static_cast<double>(s.hdr.seq), t_recv, NAN, 0.0});
        continue;
      }
      std::lock_guard<std::mutex> lk(lane.mu);
      for (std::int64_t r : d.releases()) {
        lane.line.push(r, s);
        lane.delay_ms.push_back(static_cast<double>(r - anchor) * 1e-6);
        lane.trace.log({static_cast<double>(s.hdr.seq), t_recv, core::ns_to_s(r - epoch),
                        d.duplicated() ? 2.0 : (d.reordered ? 3.0 : 1.0)});
      }
      lane.cv.notify_one();
    }
  };
  auto publish_stats = [&](Lane& lane) {
    core::NetemStatsMsg st;
    st.seq = ++stats_seq;
    st.session_id = cfg.session_id;
    st.t_mono_ns = core::mono_ns();
    st.direction = lane.index;
    const auto& cs = lane.channel.stats();
    st.received = cs.sent;
    st.dropped = cs.dropped;
    st.duplicated = cs.duplicated;
    st.reordered = cs.reordered;
    {
      std::lock_guard<std::mutex> lk(lane.mu);
      st.released = lane.released;
      double sum = 0, mx = 0;
      for (double v : lane.delay_ms) {
        sum += v;
        mx = std::max(mx, v);
      }
      st.delay_mean_ms = lane.delay_ms.empty() ? 0.0 : sum / static_cast<double>(lane.delay_ms.size());
      st.delay_max_ms = mx;
    }
    stats_writer.write(dds::to_dds(st));
  };

  std::intptr_t trig[4];
  while (!stop.load()) {
    const std::size_t n = ws.wait(std::chrono::milliseconds(5), trig);
    for (std::size_t i = 0; i < n; ++i) ingest(trig[i] == 0 ? m2s : s2m);
    const std::int64_t now = core::mono_ns();
    if (now >= next_stats) {
      publish_stats(m2s);
      publish_stats(s2m);
      next_stats += stats_period;
    }
    ctl.clear();
    ctl_reader.take_all(ctl);
    for (const auto& c : ctl) {
      if (c.session_id == cfg.session_id && (c.command == teleop_msg_CMD_STOP || c.command == teleop_msg_CMD_ESTOP) &&
          drain_until < 0) {
        drain_until = now + core::s_to_ns(0.2);  // the nodes are stopping: a short drain, then exit
      }
    }
    if ((drain_until >= 0 && now >= drain_until) || now >= hard_end) break;
  }
  for (Lane* l : {&m2s, &s2m}) {
    l->done.store(true);
    l->cv.notify_all();
  }
  rel_m2s.join();
  rel_s2m.join();
  m2s.trace.close();
  s2m.trace.close();

  nlohmann::json nj;
  for (Lane* l : {&m2s, &s2m}) {
    const auto& st = l->channel.stats();
    nj[l->name] = {{"received", st.sent},       {"dropped", st.dropped},     {"duplicated", st.duplicated},
                   {"reordered", st.reordered}, {"released", l->released},   {"delay_ms", to_json(percentiles(l->delay_ms))},
                   {"netem", l->channel.active_spec().to_string()}};
  }
  nj["policy"] = rt.policy_string();
  write_file_atomic(opt.out_dir + "/netem.json", nj.dump(2) + "\n");
  return 0;
}

}  // namespace teleop::node
