#include "teleop/runner/live.hpp"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "teleop/core/cpu_time.hpp"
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

// network.mode: inline: the direction this node receives, emulated here (the same schedule and
// seed as the relay and the virtual runner give it; its schedule counts from now). Null otherwise.
std::unique_ptr<net::InlineLink> inline_link_for(const setup::ExperimentConfig& cfg, bool is_master,
                                                 std::size_t expected_cycles) {
  if (!cfg.network.enabled || cfg.network.mode != setup::NetworkMode::Inline) return nullptr;
  return std::make_unique<net::InlineLink>(is_master ? cfg.network.s2m : cfg.network.m2s,
                                           setup::channel_seed(cfg, !is_master), core::mono_ns(), net::kStateWireBytes,
                                           expected_cycles + 1024);
}

// One live node process: the Node, its DDS endpoints and the loop that drives it. Members are
// declared in the order they must be built (and destroyed in reverse): the inline link and the
// listener's buffer before the reader whose listener uses them.
class LiveNode {
 public:
  LiveNode(node::Role role, const setup::ExperimentConfig& cfg, std::atomic<bool>& stop)
      : role_(role),
        is_master_(role == node::Role::Master),
        cfg_(cfg),
        ns_(is_master_ ? cfg.master : cfg.slave),
        stop_(stop),
        parts_(setup::build_parts(role, cfg)),
        node_(setup::node_params(role, cfg), std::move(parts_.device), std::move(parts_.controller)),
        expected_cycles_(static_cast<std::size_t>(cfg.duration_s * ns_.rate_hz) + 16),
        names_(setup::partitions_for(cfg)),
        pp_(setup::effective_domain(cfg), setup::cyclone_xml_for(cfg, setup::participant_of(role))),
        topic_(pp_, "teleop_state"),
        ctl_topic_(pp_, "teleop_control"),
        qos_(dds::make_qos_profile(cfg.dds.qos, cfg.dds.deadline_ms, cfg.dds.lease_ms, cfg.dds.depth)),
        ctl_qos_(dds::make_qos_profile("reliable", 1e6, 1e6, 16)),
        link_(inline_link_for(cfg, is_master_, expected_cycles_)),
        writer_(pp_, topic_, qos_, is_master_ ? names_.m2s_tx : names_.s2m_tx),
        reader_(pp_, topic_, qos_, is_master_ ? names_.s2m_rx : names_.m2s_rx),
        inbox_(reader_, link_.get()),
        ctl_writer_(pp_, ctl_topic_, ctl_qos_, names_.control),
        ctl_reader_(pp_, ctl_topic_, ctl_qos_, names_.control),
        summary_(role),
        period_ns_(core::s_to_ns(1.0 / ns_.rate_hz)),
        // The slave runs until the master's STOP: its loop starts first (it waits for the master),
        // and ending first would drive the master's last cycles into safe as a lost link. Bounded:
        // 2 s past the duration if no STOP comes.
        last_cycle_(static_cast<std::int64_t>(cfg.duration_s * ns_.rate_hz) +
                    (is_master_ ? 0 : static_cast<std::int64_t>(2.0 * ns_.rate_hz))),
        // dds.phase_lock_spin_us: how long before the expected sample the waits poll instead of
        // sleeping (the master expects the reply one round trip after its write, the slave the
        // master's sample one period after the last).
        spin_ns_(static_cast<std::int64_t>(cfg.dds.phase_lock_spin_us * 1e3)) {
    if (parts_.reference) node_.set_reference(parts_.reference);
    node_.reserve(expected_cycles_);
    arrived_.reserve(64);
    arrivals_.reserve(256);
    ctl_.reserve(16);
    if (link_) {
      reader_.on_data([this] {
        const std::int64_t t = core::mono_ns();
        arrived_.clear();
        reader_.take_all(arrived_);
        for (const auto& s : arrived_) link_->arrive(dds::from_dds(s), t);
      });
    }
  }

  int run(const std::string& out_dir) {
    const auto timeout = std::chrono::nanoseconds(core::s_to_ns(cfg_.dds.match_timeout_s));
    if (!(writer_.wait_matched(1, timeout) && reader_.wait_matched(1, timeout))) {
      spdlog::error("{}: no peer matched within dds.match_timeout_s = {} s (domain {}, partitions {} / {})",
                    to_string(role_), cfg_.dds.match_timeout_s, pp_.domain_id(), writer_.partition(), reader_.partition());
      return 1;
    }
    const core::RealtimeReport rt = core::apply_realtime(ns_.rt);
    if (!rt.warning.empty()) spdlog::warn("{}: {}", to_string(role_), rt.warning);
    const core::CpuLatencyRequest cpu_latency(ns_.rt.cpu_latency_us);  // held while the loop runs
    if (!cpu_latency.warning().empty()) spdlog::warn("{}: {}", to_string(role_), cpu_latency.warning());
    log_.emplace(out_dir + "/" + to_string(role_) + ".csv", node::Node::columns(), 1 << 16,
                 static_cast<int>(cfg_.log_flush_ms));
    // CPU time of the loop (all threads of the process, DDS's too, and the loop's thread alone):
    // where an emulated or loaded machine cannot keep the rate, this says what one cycle costs.
    // loop() runs on this thread, the meter's.
    const core::CpuMeter cpu;
    const core::LoopStats ls = loop();
    const core::CpuUse cpu_use = cpu.read();
    if (stop_.load() || estopped_) safe_last_cycle();
    if (is_master_) send_stop();
    log_->close();
    if (link_) write_inline_json(*link_, is_master_ ? "s2m" : "m2s", out_dir + "/inline_" + to_string(role_) + ".json");
    summary_.finish(node_, ls, rt.policy_string(), log_->dropped(), stopped_by_peer_, stop_.load());
    summary_.set_cpu(cpu_use, ls.cycles);
    summary_.write(out_dir + "/" + to_string(role_) + ".json");
    return 0;
  }

 private:
  core::LoopStats loop() {
    core::LoopStats ls;
    if (cfg_.dds.phase_lock && !is_master_) {
      // Triggered by the master's sample; a period without one is the timeout (the watchdog keeps
      // running at least at the nominal rate).
      std::int64_t last = core::mono_ns();
      for (std::int64_t k = 0; !stop_.load(); ++k) {
        (void)inbox_.wait(last + period_ns_, last + period_ns_ - spin_ns_);
        last = core::mono_ns();
        ++ls.cycles;
        if (!plain_cycle(last, k)) break;
      }
      ls.period_s = 1.0 / ns_.rate_hz;
      return ls;
    }
    core::PeriodicLoop periodic(ns_.rate_hz, &stop_);
    return periodic.run([&](const core::Tick& t) {
      const auto k = static_cast<std::int64_t>(t.cycle);
      return cfg_.dds.phase_lock ? locked_master_cycle(t.woke_ns, k) : plain_cycle(t.woke_ns, k);
    });
  }

  void set_counters() {
    const dds::LivelinessCounts lc = reader_.liveliness();
    node_.set_link_counters({reader_.deadline_missed_total(), lc.not_alive, lc.lost_total});
  }

  // Both nodes obey an e-stop on the control topic (the master's own STOP/ESTOP is only written
  // after its loop); the slave also ends on the master's STOP. False: end the loop.
  bool poll_control(std::int64_t now, std::int64_t cycle) {
    ctl_.clear();
    ctl_reader_.take_all(ctl_);
    for (const auto& c : ctl_) {
      if (c.session_id != cfg_.session_id) continue;
      if (c.command == teleop_msg_CMD_ESTOP && !estopped_) {
        node_.estop(now, "e-stop message");
        estopped_ = true;
      }
      if (!is_master_ && (c.command == teleop_msg_CMD_STOP || c.command == teleop_msg_CMD_ESTOP)) stopped_by_peer_ = true;
    }
    if (stopped_by_peer_ || estopped_) return false;
    return cycle + 1 < last_cycle_;
  }

  // One cycle on what has arrived by `now` (the default, and the triggered slave).
  bool plain_cycle(std::int64_t now, std::int64_t cycle) {
    arrivals_.clear();
    inbox_.take(now, arrivals_);
    set_counters();
    writer_.write(dds::to_dds(node_.cycle(now, core::wall_ns(), arrivals_, now)));
    log_->log(node_.last_row());
    return poll_control(now, cycle);
  }

  // Phase-locked master: send first, wait up to half a period for the slave's reply to this
  // sample, then step with it.
  bool locked_master_cycle(std::int64_t tick_ns, std::int64_t cycle) {
    const core::StateMsg out = node_.publish(tick_ns, core::wall_ns());
    writer_.write(dds::to_dds(out));
    arrivals_.clear();
    const std::int64_t deadline = tick_ns + period_ns_ / 2;
    const std::int64_t spin_from =
        spin_ns_ > 0 ? core::mono_ns() + std::max<std::int64_t>(0, reply_estimate_ns_ - spin_ns_) : deadline;
    for (;;) {
      inbox_.take(core::mono_ns(), arrivals_);
      bool replied = false;
      for (const auto& a : arrivals_) replied = replied || a.hdr.echo_seq == out.hdr.seq;
      if (replied) reply_estimate_ns_ = core::mono_ns() - tick_ns;
      if (replied || !inbox_.wait(deadline, spin_from)) break;
    }
    inbox_.take(core::mono_ns(), arrivals_);
    const std::int64_t now = core::mono_ns();
    set_counters();
    (void)node_.cycle(now, core::wall_ns(), arrivals_, now);  // returns `out`, already sent
    log_->log(node_.last_row());
    return poll_control(now, cycle);
  }

  // Interrupted or e-stopped: one more cycle, in safe, so that the device's last command is the
  // safe one, the peer sees the state, and the log ends in state safe.
  void safe_last_cycle() {
    const std::int64_t now = core::mono_ns();
    if (!estopped_) node_.estop(now, "stop signal");
    arrivals_.clear();
    writer_.write(dds::to_dds(node_.cycle(now, core::wall_ns(), arrivals_, now)));
    log_->log(node_.last_row());
  }

  void send_stop() {
    core::ControlMsg c;
    c.seq = 1;
    c.session_id = cfg_.session_id;
    c.t_mono_ns = core::mono_ns();
    c.command = stop_.load() || estopped_ ? core::ControlCommand::Estop : core::ControlCommand::Stop;
    ctl_writer_.write(dds::to_dds(c));
    // Reliable write: give the slave a moment to take it before the participant disappears.
    dds_wait_for_acks(ctl_writer_.handle(), DDS_MSECS(500));
  }

  const node::Role role_;
  const bool is_master_;
  const setup::ExperimentConfig& cfg_;
  const setup::NodeSettings& ns_;
  std::atomic<bool>& stop_;
  setup::NodeParts parts_;
  node::Node node_;
  const std::size_t expected_cycles_;
  const setup::Partitions names_;
  dds::Participant pp_;
  dds::Topic<teleop_msg_State> topic_;
  dds::Topic<teleop_msg_Control> ctl_topic_;
  const dds::QosProfile qos_;
  const dds::QosProfile ctl_qos_;
  std::unique_ptr<net::InlineLink> link_;
  std::vector<teleop_msg_State> arrived_;  // the inline listener's buffer
  dds::Writer<teleop_msg_State> writer_;
  dds::Reader<teleop_msg_State> reader_;
  Inbox inbox_;
  dds::Writer<teleop_msg_Control> ctl_writer_;
  dds::Reader<teleop_msg_Control> ctl_reader_;
  node::SummaryBuilder summary_;
  std::optional<core::CsvLogger> log_;
  std::vector<core::StateMsg> arrivals_;
  std::vector<teleop_msg_Control> ctl_;
  const std::int64_t period_ns_;
  const std::int64_t last_cycle_;
  const std::int64_t spin_ns_;
  std::int64_t reply_estimate_ns_ = 0;
  bool stopped_by_peer_ = false;
  bool estopped_ = false;
};

}  // namespace

int run_live_node(node::Role role, const setup::ExperimentConfig& cfg, const std::string& out_dir, std::atomic<bool>& stop) {
  LiveNode n(role, cfg, stop);
  return n.run(out_dir);
}

}  // namespace teleop::runner
