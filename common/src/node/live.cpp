#include "teleop/node/live.hpp"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>

#include "teleop/core/csv_logger.hpp"
#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/threads.hpp"
#include "teleop/node/factory.hpp"
#include "teleop/node/metrics.hpp"
#include "teleop/node/summary.hpp"

namespace teleop::node {

Partitions partitions_for(const ExperimentConfig& cfg) {
  const std::string base = "teleop/" + std::to_string(cfg.session_id) + "/";
  Partitions p;
  // A relay bridges .tx to .rx; a link-mode emulator is a wire the nodes do not see.
  const bool relay = cfg.network.enabled && cfg.network.mode == NetworkMode::Relay;
  p.m2s_tx = base + (relay ? "m2s.tx" : "m2s");
  p.m2s_rx = base + (relay ? "m2s.rx" : "m2s");
  p.s2m_tx = base + (relay ? "s2m.tx" : "s2m");
  p.s2m_rx = base + (relay ? "s2m.rx" : "s2m");
  p.control = base + "control";
  return p;
}

std::string cyclone_xml_for(const ExperimentConfig& cfg, std::string_view role) {
  if (cfg.dds.profile == "file") {
    std::ifstream in(cfg.dds.config_file);
    if (!in) throw core::ConfigError("dds.config_file: cannot open '" + cfg.dds.config_file + "'");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  dds::NetConfig n;
  n.localhost_only = cfg.dds.profile == "localhost";
  n.interface = cfg.dds.interface;
  n.allow_multicast = cfg.dds.profile == "lan";
  n.peers = cfg.dds.peers;
  if (cfg.dds.bind_interface) n.bind_device = cfg.dds.interface;
  // Only for the nodes: the relay sets its own policy before creating its participant and
  // Cyclone's threads inherit it (relay.cpp); other callers (benchmarks) keep Cyclone's default.
  if (cfg.dds.realtime_threads && (role == "master" || role == "slave")) {
    if (dds::fifo_threads_permitted(cfg.dds.thread_priority)) {
      n.thread_fifo_priority = cfg.dds.thread_priority;
    } else {
      // Asking anyway would make Cyclone abort the process (threads.hpp).
      spdlog::info("{}: Cyclone's threads stay SCHED_OTHER: this process may not use SCHED_FIFO {} "
                   "(root, CAP_SYS_NICE or RLIMIT_RTPRIO needed; dds.realtime_threads: false silences this)",
                   role, cfg.dds.thread_priority);
    }
  }
  if (cfg.dds.security.enabled()) {
    std::string id = cfg.dds.security.identity;
    if (id == "auto") {
      if (role.empty()) throw core::ConfigError("dds.security.identity: auto needs the node's role; name an identity");
      id = std::string(role);
    }
    n.security = dds::security_from_dir(cfg.dds.security.dir, id);
    n.security.plugin_dir = cfg.dds.security.plugin_dir;
  }
  return dds::cyclone_config_xml(n);
}

namespace {
std::atomic<bool> g_stop{false};  // signal handlers can only reach process-wide state
std::atomic<int> g_signals{0};

void on_signal(int) {
  if (g_signals.fetch_add(1) >= 1) _exit(130);
  g_stop.store(true);
}
}  // namespace

std::atomic<bool>& install_stop_signals() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

int run_live_node(Role role, const ExperimentConfig& cfg, const std::string& out_dir, std::atomic<bool>& stop) {
  const bool is_master = role == Role::Master;
  const NodeSettings& ns = is_master ? cfg.master : cfg.slave;
  NodeParts parts = build_parts(role, cfg);
  Node node(node_params(role, cfg), std::move(parts.device), std::move(parts.controller));
  if (parts.reference) node.set_reference(parts.reference);
  const auto expected_cycles = static_cast<std::size_t>(cfg.duration_s * ns.rate_hz) + 16;
  node.reserve(expected_cycles);

  const Partitions parts_names = partitions_for(cfg);
  dds::Participant pp(effective_domain(cfg), cyclone_xml_for(cfg, to_string(role)));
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

  core::RealtimeOptions rto;
  rto.fifo = ns.rt.fifo;
  rto.priority = ns.rt.priority;
  rto.lock_memory = ns.rt.lock_memory;
  const core::RealtimeReport rt = core::apply_realtime(rto);
  if (!rt.warning.empty()) spdlog::warn("{}: {}", to_string(role), rt.warning);

  core::CsvLogger log(out_dir + "/" + to_string(role) + ".csv", Node::columns(), 1 << 16,
                      static_cast<int>(cfg.log_flush_ms));
  std::vector<teleop_msg_State> raw;
  raw.reserve(256);
  std::vector<core::StateMsg> arrivals;
  arrivals.reserve(256);
  std::vector<teleop_msg_Control> ctl;
  ctl.reserve(16);
  SummaryBuilder summary(role);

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

}  // namespace teleop::node
