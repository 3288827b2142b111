#include "teleop/setup/experiment.hpp"

#include <filesystem>

#include <filesystem>

#include "teleop/dds/security.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/netem_spec.hpp"
#include "teleop/net/rng.hpp"
#include "teleop/setup/factory.hpp"

namespace teleop::setup {
namespace {

void parse_node(core::ConfigNode n, NodeSettings& s, const char* world_key) {
  s.rate_hz = n.get_double_gt("rate_hz", 1000.0, 0.0, 100000.0);
  s.stale_timeout_ms = n.get_double_gt("stale_timeout_ms", 50.0, 0.0, 60000.0);
  auto rt = n.child("realtime");
  s.rt.fifo = rt.get_bool("fifo", true);
  s.rt.priority = static_cast<int>(rt.get_int("priority", 80, 1, 99));
  s.rt.lock_memory = rt.get_bool("lock_memory", true);
  rt.finish();
  s.device = YAML::Clone(n.child("device").raw());
  s.world = YAML::Clone(n.child(world_key).raw());
  s.safety = YAML::Clone(n.child("safety").raw());
  n.finish();
}

std::vector<std::pair<double, std::string>> parse_direction(core::ConfigNode& net, const std::string& key) {
  std::vector<std::pair<double, std::string>> out;
  auto n = net.get_node(key);
  if (!n) {
    out.emplace_back(0.0, "");
  } else if (n->IsScalar()) {
    out.emplace_back(0.0, n->Scalar());
  } else if (n->IsSequence()) {
    for (std::size_t i = 0; i < n->size(); ++i) {
      core::ConfigNode e((*n)[i], net.key_path(key) + "[" + std::to_string(i) + "]");
      const double t = e.require_double("t_s", 0.0, 1e9);
      out.emplace_back(t, e.get_string("netem", ""));
      e.finish();
    }
  } else {
    throw core::ConfigError(net.key_path(key) + ": expected netem words (a string) or a list of {t_s, netem}");
  }
  try {
    // Build-check every entry as the Channel will, so what it would refuse at run time (exit 1)
    // is a config error naming the key here (exit 2).
    net::Channel::validate(net::parse_schedule(out));
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(net.key_path(key) + ": " + e.what());
  }
  return out;
}

}  // namespace

ExperimentConfig parse_experiment(const YAML::Node& root_in) {
  ExperimentConfig cfg;
  YAML::Node root = YAML::Clone(root_in);
  core::ConfigNode top(root, "");

  auto ex = top.child("experiment");
  cfg.name = ex.get_string("name", "experiment");
  cfg.duration_s = ex.get_double_gt("duration_s", 10.0, 0.0, 86400.0);
  cfg.seed = static_cast<std::uint64_t>(ex.get_int("seed", 1, 0, (1LL << 62)));
  cfg.session_id = static_cast<std::uint64_t>(ex.get_int("session_id", 0, 0, (1LL << 62)));
  ex.finish();

  auto d = top.child("dds");
  if (d.has("domain_id")) {
    const std::string v = d.get_string("domain_id", "auto");
    if (v == "auto") {
      cfg.dds.domain_id = -1;
    } else {
      cfg.dds.domain_id = static_cast<int>(d.get_int("domain_id", -1, 0, 232));
    }
  }
  cfg.dds.qos = d.get_enum("qos", "udp", {"udp", "reliable"});
  cfg.dds.deadline_ms = d.get_double_gt("deadline_ms", 20.0, 0.0, 60000.0);
  cfg.dds.lease_ms = d.get_double_gt("lease_ms", 50.0, 0.0, 60000.0);
  cfg.dds.depth = static_cast<int>(d.get_int("depth", 8, 1, 10000));
  cfg.dds.profile = d.get_enum("profile", "localhost", {"localhost", "lan", "peers", "file"});
  cfg.dds.interface = d.get_string("interface", "");
  cfg.dds.peers = d.get_strings("peers", {});
  cfg.dds.config_file = d.get_string("config_file", "");
  cfg.dds.match_timeout_s = d.get_double_gt("match_timeout_s", 10.0, 0.0, 3600.0);
  if (cfg.dds.profile == "peers" && cfg.dds.peers.empty()) {
    throw core::ConfigError("dds.peers: profile 'peers' needs at least one peer address");
  }
  if (cfg.dds.profile == "file" && cfg.dds.config_file.empty()) {
    throw core::ConfigError("dds.config_file: profile 'file' needs a Cyclone XML file");
  }
  cfg.dds.realtime_threads = d.get_bool("realtime_threads", true);
  cfg.dds.thread_priority = static_cast<int>(d.get_int("thread_priority", 70, 1, 99));
  cfg.dds.bind_interface = d.get_bool("bind_interface", false);
  if (cfg.dds.bind_interface && cfg.dds.profile != "localhost" && cfg.dds.profile != "file" && cfg.dds.interface.empty()) {
    throw core::ConfigError("dds.bind_interface: needs dds.interface (the interface to bind to)");
  }
  if (d.has("security")) {
    auto sec = d.child("security");
    cfg.dds.security.dir = sec.get_string("dir", "");
    cfg.dds.security.identity = sec.get_string("identity", "auto");
    cfg.dds.security.plugin_dir = sec.get_string("plugin_dir", "");
    sec.finish();
  }
  if (cfg.dds.security.enabled()) {
    if (cfg.dds.profile == "file") {
      throw core::ConfigError("dds.security: not generated for profile 'file'; put a <Security> block in " +
                              cfg.dds.config_file + " instead");
    }
    if (cfg.dds.domain_id > 230) {
      throw core::ConfigError("dds.domain_id: " + std::to_string(cfg.dds.domain_id) +
                              " is above 230, the largest DDS Security allows");
    }
    // Every identity the run will use must be there now (exit 2 before anything starts).
    std::vector<std::string> ids;
    if (cfg.dds.security.identity != "auto") {
      ids = {cfg.dds.security.identity};
    } else {
      ids = {"master", "slave"};
      if (top.has("network")) ids.emplace_back("netem");
    }
    for (const auto& id : ids) (void)dds::security_from_dir(cfg.dds.security.dir, id);
    // Absolute in the resolved config: the node processes and a re-run find the same files.
    cfg.dds.security.dir = std::filesystem::absolute(cfg.dds.security.dir).lexically_normal().string();
    root["dds"]["security"]["dir"] = cfg.dds.security.dir;
  }
  d.finish();

  parse_node(top.child("master"), cfg.master, "operator");
  parse_node(top.child("slave"), cfg.slave, "environment");
  cfg.scheme = YAML::Clone(top.child("scheme").raw());

  if (top.has("network")) {
    auto net = top.child("network");
    cfg.network.enabled = true;
    cfg.network.m2s = parse_direction(net, "m2s");
    cfg.network.s2m = parse_direction(net, "s2m");
    cfg.network.relay_base_latency_us = net.get_double("base_latency_us", 100.0, 0.0, 1e6);
    cfg.network.mode = net.get_enum("mode", "relay", {"relay", "link"}) == "link" ? NetworkMode::Link : NetworkMode::Relay;
    net.finish();
  } else {
    top.accept("network");
  }

  auto log = top.child("log");
  cfg.log_flush_ms = log.get_double_gt("flush_ms", 100.0, 0.0, 100.0);
  log.finish();
  top.finish();

  if (cfg.session_id == 0) {
    // Deterministic, so nodes started by hand on two machines from the same file agree; `teleop run`
    // and sweeps set a fresh random id so that runs of the same file never cross-talk.
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over name and seed
    for (char c : cfg.name + "#" + std::to_string(cfg.seed)) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    cfg.session_id = (h >> 2) | 1u;
    root["experiment"]["session_id"] = cfg.session_id;
  }
  cfg.resolved = root;
  validate_parts(cfg);  // dry-run: builds both nodes' parts, throws ConfigError naming the key
  return cfg;
}

ExperimentConfig load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  // Files named in the config FILE are relative to the file (a config kept next to its credentials
  // or trace works from any directory); files named in a --set override are relative to the current
  // directory, as on any command line. Both are made absolute so that the resolved copy a run
  // writes into its output directory still finds them.
  static constexpr const char* kPathKeys[] = {"master.operator.trace", "dds.security.dir", "dds.config_file",
                                              "master.device.calibration_file", "slave.device.calibration_file"};
  auto absolutize = [](YAML::Node& root, const std::filesystem::path& base) {
    for (const char* key : kPathKeys) {
      if (auto v = core::lookup(root, key); v && v->IsScalar() && !v->Scalar().empty()) {
        const std::filesystem::path f(v->Scalar());
        if (f.is_relative()) {
          core::assign(root, key, YAML::Node(std::filesystem::absolute(base / f).lexically_normal().string()));
        }
      }
    }
  };
  YAML::Node root = core::load_yaml_file(path);
  absolutize(root, std::filesystem::path(path).parent_path());
  for (const auto& o : overrides) core::apply_override(root, o);
  absolutize(root, std::filesystem::current_path());
  return parse_experiment(root);
}

std::uint64_t channel_seed(const ExperimentConfig& cfg, bool m2s) {
  std::uint64_t x = cfg.seed * 2 + (m2s ? 1 : 2);
  return net::splitmix64(x);
}

std::uint32_t effective_domain(const ExperimentConfig& cfg) {
  if (cfg.dds.domain_id >= 0) return static_cast<std::uint32_t>(cfg.dds.domain_id);
  return 1u + static_cast<std::uint32_t>(cfg.session_id % 229u);
}

}  // namespace teleop::setup
