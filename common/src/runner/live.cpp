#include "teleop/runner/live.hpp"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "teleop/core/csv_logger.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/threads.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/net/inline_link.hpp"
#include "teleop/node/summary.hpp"
#include "teleop/setup/dds.hpp"
#include "teleop/setup/factory.hpp"

namespace teleop::runner {

namespace {

// Where the node's remote samples come from: straight from the reader, or (network.mode: inline)
// from the direction's emulated channel, which the reader's listener feeds on arrival.
class Inbox {
 public:
  Inbox(dds::Reader<teleop_msg_State>& reader, net::InlineLink* link) : reader_(reader), link_(link) {
    raw_.reserve(256);
    pending_.reserve(256);
  }
  /// Appends what can be used at `now_ns`.
  void take(std::int64_t now_ns, std::vector<core::StateMsg>& out) {
    if (link_) {
      link_->take_due(now_ns, out);
      return;
    }
    poll();
    out.insert(out.end(), pending_.begin(), pending_.end());
    pending_.clear();
  }
  /// Waits until a sample can be taken or CLOCK_MONOTONIC reaches `deadline_ns`. From
  /// `spin_from_ns` on it polls the reader instead of sleeping (dds.phase_lock_spin_us: no thread
  /// wake-up on arrival, at the cost of a busy CPU meanwhile).
  bool wait(std::int64_t deadline_ns, std::int64_t spin_from_ns) {
    if (link_) return link_->wait_due(deadline_ns, net::kDefaultSpinNs);
    if (!pending_.empty()) return true;
    const std::int64_t sleep_to = std::min(deadline_ns, spin_from_ns);
    const std::int64_t left = sleep_to - core::mono_ns();
    if (left > 0 && reader_.wait(std::chrono::nanoseconds(left))) return true;
    while (core::mono_ns() < deadline_ns) {
      if (poll()) return true;
      core::cpu_relax();
    }
    return poll();
  }

 private:
  bool poll() {
    raw_.clear();
    reader_.take_all(raw_);
    for (const auto& r : raw_) pending_.push_back(dds::from_dds(r));
    return !pending_.empty();
  }
  dds::Reader<teleop_msg_State>& reader_;
  net::InlineLink* link_;
  std::vector<teleop_msg_State> raw_;
  std::vector<core::StateMsg> pending_;
};

// The inline channel's account of its direction (received = arrivals at this node).
void write_inline_json(const net::InlineLink& link, const char* dir, const std::string& path) {
  const net::InlineStats st = link.stats();
  const std::vector<double> d = link.delays_ms();
  nlohmann::json j;
  j["mode"] = "inline";
  j[dir] = {{"received", st.channel.sent},       {"dropped", st.channel.dropped},
            {"duplicated", st.channel.duplicated}, {"reordered", st.channel.reordered},
            {"released", st.released},           {"held_at_exit", st.held},
            {"stamp_anchored", st.stamp_anchored}};
  if (!d.empty()) {
    const std::vector<double> qs{0.5, 0.99, 1.0};
    const auto p = core::percentiles(d, qs);
    j[dir]["delay_ms"] = {{"p50", p[0]}, {"p99", p[1]}, {"max", p[2]}, {"n", d.size()}};
  }
  core::write_file_atomic(path, j.dump(2) + "\n");
}

}  // namespace

int run_live_node(node::Role role, const setup::ExperimentConfig& cfg, const std::string& out_dir, std::atomic<bool>& stop) {
  const bool is_master = role == node::Role::Master;
  const setup::NodeSettings& ns = is_master ? cfg.master : cfg.slave;
  setup::NodeParts parts = setup::build_parts(role, cfg);
  node::Node node(setup::node_params(role, cfg), std::move(parts.device), std::move(parts.controller));
  if (parts.reference) node.set_reference(parts.reference);
  const auto expected_cycles = static_cast<std::size_t>(cfg.duration_s * ns.rate_hz) + 16;
  node.reserve(expected_cycles);

  const setup::Partitions parts_names = setup::partitions_for(cfg);
  dds::Participant pp(setup::effective_domain(cfg), setup::cyclone_xml_for(cfg, setup::participant_of(role)));
  dds::Topic<teleop_msg_State> topic(pp, "teleop_state");
  dds::Topic<teleop_msg_Control> ctl_topic(pp, "teleop_control");
  const dds::QosProfile qos = dds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth);
  const dds::QosProfile ctl_qos = dds::make_qos_profile("reliable", 1e6, 1e6, 16);
  // network.mode: inline: the direction this node receives, emulated here (the same schedule and
  // seed as the relay and the virtual runner give it; its schedule counts from now). Declared
  // before the reader: its listener uses them until the reader is gone.
  const bool inline_mode = cfg.network.enabled && cfg.network.mode == setup::NetworkMode::Inline;
  std::unique_ptr<net::InlineLink> link;
  if (inline_mode) {
    link = std::make_unique<net::InlineLink>(is_master ? cfg.network.s2m : cfg.network.m2s,
                                             setup::channel_seed(cfg, !is_master), core::mono_ns(), net::kStateWireBytes,
                                             expected_cycles + 1024);
  }
  std::vector<teleop_msg_State> arrived;
  arrived.reserve(64);
  dds::Writer<teleop_msg_State> writer(pp, topic, qos, is_master ? parts_names.m2s_tx : parts_names.s2m_tx);
  dds::Reader<teleop_msg_State> reader(pp, topic, qos, is_master ? parts_names.s2m_rx : parts_names.m2s_rx);
  if (link) {
    reader.on_data([&] {
      const std::int64_t t = core::mono_ns();
      arrived.clear();
      reader.take_all(arrived);
      for (const auto& s : arrived) link->arrive(dds::from_dds(s), t);
    });
  }
  Inbox inbox(reader, link.get());
  dds::Writer<teleop_msg_Control> ctl_writer(pp, ctl_topic, ctl_qos, parts_names.control);
  dds::Reader<teleop_msg_Control> ctl_reader(pp, ctl_topic, ctl_qos, parts_names.control);

  const auto timeout = std::chrono::nanoseconds(core::s_to_ns(cfg.dds.match_timeout_s));
  const bool matched = writer.wait_matched(1, timeout) && reader.wait_matched(1, timeout);
  if (!matched) {
    spdlog::error("{}: no peer matched within dds.match_timeout_s = {} s (domain {}, partitions {} / {})",
                  to_string(role), cfg.dds.match_timeout_s, pp.domain_id(), writer.partition(), reader.partition());
    return 1;
  }

  const core::RealtimeReport rt = core::apply_realtime(ns.rt);
  if (!rt.warning.empty()) spdlog::warn("{}: {}", to_string(role), rt.warning);

  core::CsvLogger log(out_dir + "/" + to_string(role) + ".csv", node::Node::columns(), 1 << 16,
                      static_cast<int>(cfg.log_flush_ms));
  std::vector<core::StateMsg> arrivals;
  arrivals.reserve(256);
  std::vector<teleop_msg_Control> ctl;
  ctl.reserve(16);
  node::SummaryBuilder summary(role);

  const std::int64_t period_ns = core::s_to_ns(1.0 / ns.rate_hz);
  const std::int64_t total_cycles = static_cast<std::int64_t>(cfg.duration_s * ns.rate_hz);
  // The slave runs until the master's STOP: its loop starts first (it waits for the master), and
  // ending first would drive the master's last cycles into safe as a lost link. Bounded: 2 s past
  // the duration if no STOP comes.
  const std::int64_t last_cycle = total_cycles + (is_master ? 0 : static_cast<std::int64_t>(2.0 * ns.rate_hz));
  bool stopped_by_peer = false;
  bool estopped = false;

  auto set_counters = [&] {
    const dds::LivelinessCounts lc = reader.liveliness();
    node.set_link_counters({reader.deadline_missed_total(), lc.not_alive, lc.lost_total});
  };
  // Both nodes obey an e-stop on the control topic (the master's own STOP/ESTOP is only written
  // after its loop); the slave also ends on the master's STOP. False: end the loop.
  auto poll_control = [&](std::int64_t now, std::int64_t cycle) {
    ctl.clear();
    ctl_reader.take_all(ctl);
    for (const auto& c : ctl) {
      if (c.session_id != cfg.session_id) continue;
      if (c.command == teleop_msg_CMD_ESTOP && !estopped) {
        node.estop(now, "e-stop message");
        estopped = true;
      }
      if (!is_master && (c.command == teleop_msg_CMD_STOP || c.command == teleop_msg_CMD_ESTOP)) stopped_by_peer = true;
    }
    if (stopped_by_peer || estopped) return false;
    return cycle + 1 < last_cycle;
  };
  // One cycle on what has arrived by `now` (the default, and the triggered slave).
  auto plain_cycle = [&](std::int64_t now, std::int64_t cycle) {
    arrivals.clear();
    inbox.take(now, arrivals);
    set_counters();
    writer.write(dds::to_dds(node.cycle(now, core::wall_ns(), arrivals, now)));
    log.log(node.last_row());
    return poll_control(now, cycle);
  };
  // dds.phase_lock_spin_us: how long before the expected sample the waits poll instead of sleeping
  // (the master expects the reply one round trip after its write, the slave the master's sample
  // one period after the last).
  const std::int64_t spin_ns = static_cast<std::int64_t>(cfg.dds.phase_lock_spin_us * 1e3);
  std::int64_t reply_estimate_ns = 0;
  // Phase-locked master: send first, wait up to half a period for the slave's reply to this
  // sample, then step with it.
  auto locked_master_cycle = [&](std::int64_t tick_ns, std::int64_t cycle) {
    const core::StateMsg out = node.publish(tick_ns, core::wall_ns());
    writer.write(dds::to_dds(out));
    arrivals.clear();
    const std::int64_t deadline = tick_ns + period_ns / 2;
    const std::int64_t spin_from =
        spin_ns > 0 ? core::mono_ns() + std::max<std::int64_t>(0, reply_estimate_ns - spin_ns) : deadline;
    for (;;) {
      inbox.take(core::mono_ns(), arrivals);
      bool replied = false;
      for (const auto& a : arrivals) replied = replied || a.hdr.echo_seq == out.hdr.seq;
      if (replied) reply_estimate_ns = core::mono_ns() - tick_ns;
      if (replied || !inbox.wait(deadline, spin_from)) break;
    }
    inbox.take(core::mono_ns(), arrivals);
    const std::int64_t now = core::mono_ns();
    set_counters();
    (void)node.cycle(now, core::wall_ns(), arrivals, now);  // returns `out`, already sent
    log.log(node.last_row());
    return poll_control(now, cycle);
  };

  core::LoopStats ls;
  if (cfg.dds.phase_lock && !is_master) {
    // Triggered by the master's sample; a period without one is the timeout (the watchdog keeps
    // running at least at the nominal rate).
    std::int64_t last = core::mono_ns();
    for (std::int64_t k = 0; !stop.load(); ++k) {
      (void)inbox.wait(last + period_ns, last + period_ns - spin_ns);
      last = core::mono_ns();
      ++ls.cycles;
      if (!plain_cycle(last, k)) break;
    }
    ls.period_s = 1.0 / ns.rate_hz;
  } else {
    core::PeriodicLoop loop(ns.rate_hz, &stop);
    ls = loop.run([&](const core::Tick& t) {
      const auto k = static_cast<std::int64_t>(t.cycle);
      return cfg.dds.phase_lock ? locked_master_cycle(t.woke_ns, k) : plain_cycle(t.woke_ns, k);
    });
  }
  if (stop.load() || estopped) {
    // Interrupted or e-stopped: one more cycle, in safe, so that the device's last command is the
    // safe one, the peer sees the state, and the log ends in state safe.
    const std::int64_t now = core::mono_ns();
    if (!estopped) node.estop(now, "stop signal");
    arrivals.clear();
    writer.write(dds::to_dds(node.cycle(now, core::wall_ns(), arrivals, now)));
    log.log(node.last_row());
  }
  if (is_master) {
    core::ControlMsg c;
    c.seq = 1;
    c.session_id = cfg.session_id;
    c.t_mono_ns = core::mono_ns();
    c.command = stop.load() || estopped ? core::ControlCommand::Estop : core::ControlCommand::Stop;
    ctl_writer.write(dds::to_dds(c));
    // Reliable write: give the slave a moment to take it before the participant disappears.
    dds_wait_for_acks(ctl_writer.handle(), DDS_MSECS(500));
  }
  log.close();
  if (link) write_inline_json(*link, is_master ? "s2m" : "m2s", out_dir + "/inline_" + to_string(role) + ".json");
  summary.finish(node, ls, rt.policy_string(), log.dropped(), stopped_by_peer, stop.load());
  summary.write(out_dir + "/" + to_string(role) + ".json");
  return 0;
}

}  // namespace teleop::runner
