#include "teleop/runner/live.hpp"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>

#include "teleop/setup/dds.hpp"
#include "teleop/core/csv_logger.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/threads.hpp"
#include "teleop/setup/factory.hpp"
#include "teleop/metrics/metrics.hpp"
#include "teleop/node/summary.hpp"

namespace teleop::runner {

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
  dds::Writer<teleop_msg_State> writer(pp, topic, qos, is_master ? parts_names.m2s_tx : parts_names.s2m_tx);
  dds::Reader<teleop_msg_State> reader(pp, topic, qos, is_master ? parts_names.s2m_rx : parts_names.m2s_rx);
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
  std::vector<teleop_msg_State> raw;
  raw.reserve(256);
  std::vector<core::StateMsg> arrivals;
  arrivals.reserve(256);
  std::vector<teleop_msg_Control> ctl;
  ctl.reserve(16);
  node::SummaryBuilder summary(role);

  core::PeriodicLoop loop(ns.rate_hz, &stop);
  const std::int64_t total_cycles = static_cast<std::int64_t>(cfg.duration_s * ns.rate_hz);
  // The slave runs until the master's STOP: its loop starts first (it waits for the master), and
  // ending first would drive the master's last cycles into safe as a lost link. Bounded: 2 s past
  // the duration if no STOP comes.
  const std::int64_t last_cycle = total_cycles + (is_master ? 0 : static_cast<std::int64_t>(2.0 * ns.rate_hz));
  bool stopped_by_peer = false;
  bool estopped = false;
  const core::LoopStats ls = loop.run([&](const core::Tick& t) {
    raw.clear();
    arrivals.clear();
    reader.take_all(raw);
    for (const auto& r : raw) arrivals.push_back(dds::from_dds(r));
    const dds::LivelinessCounts lc = reader.liveliness();
    node.set_link_counters({reader.deadline_missed_total(), lc.not_alive, lc.lost_total});
    const core::StateMsg out = node.cycle(t.woke_ns, core::wall_ns(), arrivals, t.woke_ns);
    writer.write(dds::to_dds(out));
    log.log(node.last_row());
    // Both nodes obey an e-stop on the control topic (the master's own STOP/ESTOP is only written
    // after its loop); the slave also ends on the master's STOP.
    ctl.clear();
    ctl_reader.take_all(ctl);
    for (const auto& c : ctl) {
      if (c.session_id != cfg.session_id) continue;
      if (c.command == teleop_msg_CMD_ESTOP && !estopped) {
        node.estop(t.woke_ns, "e-stop message");
        estopped = true;
      }
      if (!is_master && (c.command == teleop_msg_CMD_STOP || c.command == teleop_msg_CMD_ESTOP)) stopped_by_peer = true;
    }
    if (stopped_by_peer || estopped) return false;
    return static_cast<std::int64_t>(t.cycle) + 1 < last_cycle;
  });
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
  summary.finish(node, ls, rt.policy_string(), log.dropped(), stopped_by_peer, stop.load());
  summary.write(out_dir + "/" + to_string(role) + ".json");
  return 0;
}

}  // namespace teleop::runner
