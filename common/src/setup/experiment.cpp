#include "teleop/setup/experiment.hpp"

#include <filesystem>

#include "teleop/dds/security.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/netem_spec.hpp"
#include "teleop/net/rng.hpp"
#include "teleop/setup/factory.hpp"
#include "teleop/setup/parse.hpp"

namespace teleop::setup {
namespace {

/// A node's sections parsed once the plants of both nodes are known (parse_sections). Clones:
/// reading a section must not add its defaults' empty maps to the resolved config.
struct NodeSections {
  core::ConfigNode device, world, safety;
};

NodeSections parse_node(core::ConfigNode n, NodeSettings& s, const char* world_key) {
  s.rate_hz = n.get_double("rate_hz", 1000.0, node::kMinRate_hz, node::kMaxRate_hz);
  s.stale_timeout_ms = n.get_double_gt("stale_timeout_ms", 50.0, 0.0, 60000.0);
  auto rt = n.child("realtime");
  s.rt.fifo = rt.get_bool("fifo", true);
  s.rt.priority = static_cast<int>(rt.get_int("priority", 80, 1, 99));
  s.rt.lock_memory = rt.get_bool("lock_memory", true);
  s.rt.cpu_latency_us = static_cast<int>(rt.get_int("cpu_latency_us", 0, -1, core::kMaxCpuLatency_us));
  s.rt.cpu = static_cast<int>(rt.get_int("cpu", -1, -1, 1023));  // the loop thread's CPU; -1 = not pinned
  rt.finish();
  auto section = [&n](const char* key) {
    return core::ConfigNode(YAML::Clone(n.child(key).raw()), n.key_path(key));
  };
  NodeSections out{section("device"), section(world_key), section("safety")};
  n.finish();
  return out;
}

PlantKind plant_of(const core::ConfigNode& device) {
  core::ConfigNode probe = device;  // marks nothing in the section parse_device reads later
  return parse_plant_kind(probe);
}

/// Which master drives which slave; the rest of the sections are parsed for this pair.
SetupKind check_pair(PlantKind mk, PlantKind sk) {
  const std::string m(to_string(mk)), s(to_string(sk));
  if ((mk == PlantKind::Scara) != (sk == PlantKind::Scara)) {
    throw core::ConfigError::at("master.device.plant", "'" + m + "' cannot be paired with slave.device.plant '" + s +
                                                           "' (scara pairs with scara; phantom with mms, cantilever or parallel_stage)");
  }
  if (sk == PlantKind::Scara) return SetupKind::Scara;
  if (sk == PlantKind::Cantilever || sk == PlantKind::ParallelStage) {
    if (mk != PlantKind::Phantom) throw core::ConfigError::at("master.device.plant", "'" + m + "' cannot drive the " + s + " (use phantom)");
    return sk == PlantKind::Cantilever ? SetupKind::Cantilever : SetupKind::ParallelStage;
  }
  if (mk != PlantKind::Phantom) {
    throw core::ConfigError::at("master.device.plant",
                                "'" + m + "' cannot be a master here (the micromanipulation master is phantom)");
  }
  if (sk != PlantKind::Mms) {
    throw core::ConfigError::at("slave.device.plant", "'" + s + "' cannot be a slave here (the micromanipulation slave is mms)");
  }
  return SetupKind::Mms;
}

/// A node's timing against its rate, then its safety section.
void parse_node_safety(const std::string& role, NodeSettings& ns, core::ConfigNode& sec, bool network_enabled) {
  if (ns.stale_timeout_ms * 1e-3 <= 1.0 / ns.rate_hz) {
    // Samples come at most once a cycle: a shorter timeout would call every healthy link stale.
    throw core::ConfigError::at(role + ".stale_timeout_ms", core::fmt_value(ns.stale_timeout_ms) +
                                                                " ms is not longer than one cycle (" + core::fmt_value(1e3 / ns.rate_hz) +
                                                                " ms at rate_hz " + core::fmt_value(ns.rate_hz) + ")");
  }
  ns.safety = parse_safety(sec, network_enabled);
}

/// The plant-dependent sections: devices, operator, environment, scheme, safety.
void parse_sections(ExperimentConfig& cfg, NodeSections& m, NodeSections& s, const core::ConfigNode& scheme) {
  cfg.setup = check_pair(plant_of(m.device), plant_of(s.device));
  cfg.master.device = parse_device(m.device, plant_of(m.device), cfg.master.rate_hz);
  // A DAQ-card master is the real arm under the real hand: no simulated operator.
  if (cfg.master.device.kind() != DeviceKind::Comedi) cfg.master.operator_hand = parse_operator(m.world, cfg.master.device.plant);
  cfg.slave.device = parse_device(s.device, plant_of(s.device), cfg.slave.rate_hz);
  // Only simulated SCARA and MMS slaves have a simulated world (the piezo slaves work in free space).
  const PlantKind sp = cfg.slave.device.plant;
  if (cfg.slave.device.kind() == DeviceKind::Sim && (sp == PlantKind::Scara || sp == PlantKind::Mms)) {
    cfg.slave.environment = parse_environment(s.world, sp);
  }
  SchemeContext ctx;
  ctx.setup = cfg.setup;
  ctx.master_rate_hz = cfg.master.rate_hz;
  ctx.slave_rate_hz = cfg.slave.rate_hz;
  if (const auto* sim = std::get_if<SimDevice>(&cfg.slave.device.device)) {
    if (const auto* c = std::get_if<CantileverModel>(&sim->model)) ctx.slave_form = c->params.form;
  }
  cfg.scheme = parse_scheme(scheme, ctx);
  parse_node_safety("master", cfg.master, m.safety, cfg.network.enabled);
  parse_node_safety("slave", cfg.slave, s.safety, cfg.network.enabled);
}

/// One direction's schedule: the user's words (kept for logs) and the parsed, Channel-checked form.
void parse_direction(core::ConfigNode& net, const std::string& key, std::vector<std::pair<double, std::string>>& words,
                     net::Schedule& schedule, std::string& text) {
  std::vector<std::pair<double, std::string>> out;
  auto n = net.get_node(key);
  text.clear();
  if (!n) {
    out.emplace_back(0.0, "");
  } else if (n->IsScalar()) {
    out.emplace_back(0.0, n->Scalar());
    text = n->Scalar();
  } else if (n->IsSequence()) {
    for (std::size_t i = 0; i < n->size(); ++i) {
      core::ConfigNode e((*n)[i], net.key_path(key) + "[" + std::to_string(i) + "]");
      const double t = e.require_double("t_s", 0.0, 1e9);
      out.emplace_back(t, e.get_string("netem", ""));
      e.finish();
      // t_s as written (10, not 10.000000), for the run's explanation.
      text += (text.empty() ? "" : "; ") + ("t=" + e.raw()["t_s"].Scalar() + "s: " + out.back().second);
    }
  } else {
    net.fail(key, "expected netem words (a string) or a list of {t_s, netem}");
  }
  try {
    // Build-check every entry as the Channel will, so what it would refuse at run time (exit 1)
    // is a config error naming the key here (exit 2).
    schedule = net::parse_schedule(out);
    net::Channel::validate(schedule);
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(net.key_path(key), net.key_path(key) + ": " + e.what());
  }
  words = std::move(out);
}

DdsProfile parse_profile(const std::string& s) {
  if (s == "lan") return DdsProfile::Lan;
  if (s == "peers") return DdsProfile::Peers;
  if (s == "file") return DdsProfile::File;
  return DdsProfile::Localhost;
}

/// "FILE:LINE: " for a dotted key that is in the loaded file (yaml-cpp keeps each node's mark);
/// "FILE: " when the key is not in it (a default, or an override from the command line).
std::string locate(const std::string& path, const YAML::Node& file_root, const std::string& key) {
  std::string at = path + ": ";
  if (key.empty()) return at;
  // The longest prefix of the key that the file has: an unknown key's own node, or the section
  // of a missing one. "a.b[2].c" is looked up as a.b, then index 2, then c.
  YAML::Node cur;
  cur.reset(file_root);
  int line = -1;
  std::string part;
  auto step = [&](const std::string& p) {
    if (p.empty() || !cur) return false;
    YAML::Node next;
    if (cur.IsMap()) {
      next = cur[p];
    } else {
      return false;
    }
    if (!next) return false;
    cur.reset(next);  // not `cur = next`: yaml-cpp's assignment writes into the tree
    if (cur.Mark().line >= 0) line = cur.Mark().line + 1;
    return true;
  };
  std::size_t i = 0;
  bool ok = true;
  while (ok && i <= key.size()) {
    const std::size_t j = key.find_first_of(".[", i);
    const std::string p = key.substr(i, j == std::string::npos ? std::string::npos : j - i);
    if (!p.empty()) ok = step(p);
    if (j == std::string::npos) break;
    if (key[j] == '[') {
      const std::size_t k = key.find(']', j);
      if (k == std::string::npos) break;
      const std::size_t idx = static_cast<std::size_t>(std::stoul(key.substr(j + 1, k - j - 1)));
      if (ok && cur.IsSequence() && idx < cur.size()) {
        const YAML::Node elem = cur[idx];
        cur.reset(elem);
        if (cur.Mark().line >= 0) line = cur.Mark().line + 1;
      } else {
        ok = false;
      }
      i = k + 1;
      if (i < key.size() && key[i] == '.') ++i;
    } else {
      i = j + 1;
    }
  }
  if (line > 0) at = path + ":" + std::to_string(line) + ": ";
  return at;
}

/// dds.security: the identities the run uses must be in `dir` now (exit 2 before anything starts);
/// `dir` becomes absolute in `root`, the resolved config.
void parse_dds_security(core::ConfigNode& d, DdsSettings& out, bool with_netem, YAML::Node& root) {
  if (d.has("security")) {
    auto sec = d.child("security");
    out.security.dir = sec.get_string("dir", "");
    out.security.identity = sec.get_string("identity", "auto");
    out.security.plugin_dir = sec.get_string("plugin_dir", "");
    sec.finish();
  }
  if (out.security.enabled()) {
    if (out.profile == DdsProfile::File) {
      throw core::ConfigError::at("dds.security", "not generated for profile 'file'; put a <Security> block in " +
                                                      out.config_file + " instead");
    }
    if (out.domain_id > 230) {
      throw core::ConfigError::at("dds.domain_id", std::to_string(out.domain_id) +
                                                       " is above 230, the largest DDS Security allows");
    }
    // Every identity the run will use must be there now (exit 2 before anything starts).
    std::vector<std::string> ids;
    if (out.security.identity != "auto") {
      ids = {out.security.identity};
    } else {
      ids = {"master", "slave"};
      if (with_netem) ids.emplace_back("netem");
    }
    for (const auto& id : ids) (void)dds::security_from_dir(out.security.dir, id);
    // Absolute in the resolved config: the node processes and a re-run find the same files.
    out.security.dir = std::filesystem::absolute(out.security.dir).lexically_normal().string();
    root["dds"]["security"]["dir"] = out.security.dir;
  }
}

/// dds: domain, QoS, profile, real-time threads, security (whose dir is made absolute in `root`).
DdsSettings parse_dds(core::ConfigNode& top, YAML::Node& root) {
  DdsSettings out;
  auto d = top.child("dds");
  if (d.has("domain_id")) {
    const std::string v = d.get_string("domain_id", "auto");
    if (v == "auto") {
      out.domain_id = -1;
    } else {
      out.domain_id = static_cast<int>(d.get_int("domain_id", -1, 0, 232));
    }
  }
  out.qos = d.get_enum("qos", "udp", {"udp", "reliable"}) == "reliable" ? dds::QosKind::Reliable : dds::QosKind::Udp;
  out.deadline_ms = d.get_double_gt("deadline_ms", 20.0, 0.0, 60000.0);
  out.lease_ms = d.get_double_gt("lease_ms", 50.0, 0.0, 60000.0);
  out.depth = static_cast<int>(d.get_int("depth", 8, 1, 10000));
  out.profile = parse_profile(d.get_enum("profile", "localhost", {"localhost", "lan", "peers", "file"}));
  out.interface = d.get_string("interface", "");
  out.peers = d.get_strings("peers", {});
  out.config_file = d.get_string("config_file", "");
  out.match_timeout_s = d.get_double_gt("match_timeout_s", 10.0, 0.0, 3600.0);
  if (out.profile == DdsProfile::Peers && out.peers.empty()) {
    throw core::ConfigError::at("dds.peers", "profile 'peers' needs at least one peer address");
  }
  if (out.profile == DdsProfile::File && out.config_file.empty()) {
    throw core::ConfigError::at("dds.config_file", "profile 'file' needs a Cyclone XML file");
  }
  out.realtime_threads = d.get_bool("realtime_threads", true);
  out.thread_priority = static_cast<int>(d.get_int("thread_priority", 70, 1, 99));
  out.bind_interface = d.get_bool("bind_interface", false);
  out.phase_lock = d.get_bool("phase_lock", false);
  out.phase_lock_spin_us = d.get_double("phase_lock_spin_us", 0.0, 0.0, 1000.0);
  if (out.bind_interface && out.profile != DdsProfile::Localhost && out.profile != DdsProfile::File && out.interface.empty()) {
    throw core::ConfigError::at("dds.bind_interface", "needs dds.interface (the interface to bind to)");
  }
  parse_dds_security(d, out, top.has("network"), root);
  d.finish();
  return out;
}

/// network: absent = direct; else a schedule per direction and the emulator's mode.
NetworkSettings parse_network(core::ConfigNode& top) {
  NetworkSettings out;
  if (top.has("network")) {
    auto net = top.child("network");
    out.enabled = true;
    parse_direction(net, "m2s", out.m2s_words, out.m2s, out.m2s_text);
    parse_direction(net, "s2m", out.s2m_words, out.s2m, out.s2m_text);
    out.relay_base_latency_us = net.get_double("base_latency_us", 100.0, 0.0, 1e6);
    const std::string mode = net.get_enum("mode", "relay", {"relay", "link", "inline"});
    out.mode = mode == "link" ? NetworkMode::Link : mode == "inline" ? NetworkMode::Inline : NetworkMode::Relay;
    net.finish();
  } else {
    top.accept("network");
  }

  return out;
}

/// Deterministic, so nodes started by hand on two machines from the same file agree; `teleop run`
/// and sweeps set a fresh random id so that runs of the same file never cross-talk.
std::uint64_t default_session_id(const std::string& name, std::uint64_t seed) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a over name and seed
  for (char c : name + "#" + std::to_string(seed)) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return (h >> 2) | 1u;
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

  cfg.dds = parse_dds(top, root);
  NodeSections master = parse_node(top.child("master"), cfg.master, "operator");
  NodeSections slave = parse_node(top.child("slave"), cfg.slave, "environment");
  const core::ConfigNode scheme(YAML::Clone(top.child("scheme").raw()), "scheme");
  cfg.network = parse_network(top);

  auto log = top.child("log");
  cfg.log_flush_ms = log.get_double_gt("flush_ms", 100.0, 0.0, 100.0);
  log.finish();
  top.finish();

  if (cfg.session_id == 0) {
    cfg.session_id = default_session_id(cfg.name, cfg.seed);
    root["experiment"]["session_id"] = cfg.session_id;
  }
  YAML::Emitter em;
  em << root;
  cfg.resolved = em.c_str();
  parse_sections(cfg, master, slave, scheme);
  validate_parts(cfg);  // dry-run: builds both nodes' parts, throws ConfigError naming the key
  return cfg;
}

void absolutize_paths(YAML::Node& root, const std::filesystem::path& base) {
  static constexpr const char* kPathKeys[] = {"master.operator.trace", "dds.security.dir", "dds.config_file",
                                              "master.device.calibration_file", "slave.device.calibration_file"};
  for (const char* key : kPathKeys) {
    if (auto v = core::lookup(root, key); v && v->IsScalar() && !v->Scalar().empty()) {
      const std::filesystem::path f(v->Scalar());
      if (f.is_relative()) {
        core::assign(root, key, YAML::Node(std::filesystem::absolute(base / f).lexically_normal().string()));
      }
    }
  }
}

struct ConfigDraft::Tree {
  YAML::Node root;
};
struct DraftAccess {
  static void set(ConfigDraft& d, YAML::Node root) { d.tree_ = std::make_unique<ConfigDraft::Tree>(ConfigDraft::Tree{std::move(root)}); }
};

ConfigDraft::ConfigDraft() : tree_(std::make_unique<Tree>()) {}
ConfigDraft::~ConfigDraft() = default;
ConfigDraft::ConfigDraft(const ConfigDraft& other) : tree_(std::make_unique<Tree>(Tree{YAML::Clone(other.tree_->root)})) {}
ConfigDraft& ConfigDraft::operator=(const ConfigDraft& other) {
  if (this != &other) tree_ = std::make_unique<Tree>(Tree{YAML::Clone(other.tree_->root)});
  return *this;
}
ConfigDraft::ConfigDraft(ConfigDraft&&) noexcept = default;
ConfigDraft& ConfigDraft::operator=(ConfigDraft&&) noexcept = default;
void ConfigDraft::apply_override(const std::string& assignment) { core::apply_override(tree_->root, assignment); }
ExperimentConfig ConfigDraft::parse() const { return parse_experiment(tree_->root); }

ConfigDraft make_draft(const YAML::Node& root) {
  ConfigDraft d;
  DraftAccess::set(d, YAML::Clone(root));
  return d;
}

ExperimentConfig load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  // Files named in the config FILE are relative to the file (a config kept next to its credentials
  // or trace works from any directory); files named in a --set override are relative to the current
  // directory, as on any command line. Both are made absolute so that the resolved copy a run
  // writes into its output directory still finds them.
  const auto absolutize = [](YAML::Node& root, const std::filesystem::path& base) { absolutize_paths(root, base); };
  // One parse: `as_loaded` keeps yaml-cpp's line marks for the messages; the overrides and paths
  // are applied to a copy (Clone() drops the marks, so the copy cannot name lines itself).
  const YAML::Node as_loaded = core::load_yaml_file(path);  // names file, line and column itself
  YAML::Node root = YAML::Clone(as_loaded);
  absolutize(root, std::filesystem::path(path).parent_path());
  for (const auto& o : overrides) core::apply_override(root, o);
  absolutize(root, std::filesystem::current_path());
  // One place turns a key's error into "FILE:LINE: key: ..." for every executable; a value that
  // came from the command line says so instead of pointing at the file's line it replaced.
  auto where = [&](const std::string& key) {
    for (const auto& o : overrides) {
      if (!key.empty() && o.rfind(key + "=", 0) == 0) return path + ": --set " + o + ": ";
    }
    return locate(path, as_loaded, key);
  };
  try {
    return parse_experiment(root);
  } catch (const core::ParamError& e) {
    throw core::ConfigError(e.key(), where(e.key()) + e.what());
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(e.key(), where(e.key()) + e.what());
  }
}

std::vector<std::string> netem_overrides(const std::string& m2s_words, const std::string& s2m_words) {
  std::vector<std::string> out;
  if (!m2s_words.empty()) out.push_back("network.m2s=" + m2s_words);
  if (!s2m_words.empty()) out.push_back("network.s2m=" + s2m_words);
  return out;
}

std::string_view to_string(DdsProfile p) noexcept {
  switch (p) {
    case DdsProfile::Localhost: return "localhost";
    case DdsProfile::Lan: return "lan";
    case DdsProfile::Peers: return "peers";
    case DdsProfile::File: return "file";
  }
  return "?";
}

std::string_view to_string(Participant p) noexcept {
  switch (p) {
    case Participant::Master: return "master";
    case Participant::Slave: return "slave";
    case Participant::Netem: return "netem";
    case Participant::Tool: return "tool";
  }
  return "?";
}

Participant participant_of(node::Role role) noexcept {
  return role == node::Role::Master ? Participant::Master : Participant::Slave;
}

std::string_view to_string(NetworkMode m) noexcept {
  return m == NetworkMode::Link ? "link" : m == NetworkMode::Inline ? "inline" : "relay";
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
