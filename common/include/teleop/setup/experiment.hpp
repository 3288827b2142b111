#pragma once
// The experiment file (one YAML per experiment; every CLI flag can override a key with --set).
// parse_experiment() (setup/parse.hpp) validates everything, including a dry-run construction of both nodes' devices
// and controllers, so a bad file fails with exit code 2 before any process starts.
#include <cstdint>
#include <memory>
#include <optional>
#include <filesystem>
#include <string>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/dds/qos.hpp"
#include "teleop/net/netem_spec.hpp"
#include "teleop/node/node.hpp"
#include "teleop/setup/sections.hpp"

namespace teleop::setup {

/// How Cyclone finds the peer (dds.profile).
enum class DdsProfile { Localhost, Lan, Peers, File };
std::string_view to_string(DdsProfile p) noexcept;

/// Who a process is on the bus: the DDS Security identity `auto` resolves to it.
enum class Participant { Master, Slave, Netem, Tool };
std::string_view to_string(Participant p) noexcept;
Participant participant_of(node::Role role) noexcept;

struct DdsSettings {
  int domain_id = -1;               ///< -1 = auto (derived from the session id: runs never cross-talk)
  dds::QosKind qos = dds::QosKind::Udp;  ///< dds.qos: udp | reliable
  double deadline_ms = 20.0;
  double lease_ms = 50.0;
  int depth = 8;                    ///< history depth for `reliable`
  DdsProfile profile = DdsProfile::Localhost;  ///< dds.profile: localhost | lan | peers | file
  std::string interface;            ///< network interface to pin (lan/peers)
  std::vector<std::string> peers;   ///< unicast peers (profile peers)
  std::string config_file;          ///< Cyclone XML (profile file)
  double match_timeout_s = 10.0;    ///< wait this long for the peer before giving up
  /// Cyclone's receive/delivery/timer threads SCHED_FIFO at thread_priority, when this process may
  /// (else they stay SCHED_OTHER and the node logs why). Not for profile `file` (the file rules).
  bool realtime_threads = true;
  int thread_priority = 70;         ///< just below the node loop's default 80
  /// lan/peers: restrict the receive sockets to dds.interface (SO_BINDTODEVICE; localhost always
  /// binds to lo). Breaks two nodes on one host talking over that interface's address.
  bool bind_interface = false;
  /// Phase-locked cycles (docs/timing.md): the slave cycles when the master's sample arrives (its
  /// period as the timeout), the master waits up to half a period after its write for the reply
  /// and uses it in the same cycle. Live runs only (virtual time is unchanged).
  bool phase_lock = false;
  /// With phase_lock: the waits poll the reader (busy) from this long before the expected sample
  /// instead of sleeping, which saves a thread wake-up per hop at the cost of CPU; 0 = sleep.
  double phase_lock_spin_us = 0.0;
  struct Security {
    std::string dir;                ///< credentials (deploy/security/make-credentials.sh); empty = off
    std::string identity = "auto";  ///< DIR/<identity>/...; auto = the role (master, slave, netem)
    std::string plugin_dir;         ///< Cyclone's security plugins; empty = found next to libddsc
    bool enabled() const { return !dir.empty(); }
  } security;
};

struct NodeSettings {
  double rate_hz = 1000.0;
  double stale_timeout_ms = 50.0;
  core::RealtimeOptions rt;         ///< <role>.realtime: fifo, priority, lock_memory, cpu_latency_us, cpu
  DeviceConfig device;              ///< <role>.device (kind- and plant-specific keys)
  /// master.operator: the simulated hand (none for a comedi master: the real hand moves the arm).
  std::optional<plant::OperatorHandParams> operator_hand;
  EnvironmentConfig environment;    ///< slave.environment (free for the master)
  SafetyConfig safety;              ///< limits, alignment and hold settings (factory: node_params)
};

/// Where the emulator sits: a DDS relay between partitions (one host), a link-mode wire
/// between interfaces (teleop-netem --link; the nodes then use the direct partitions), or inline:
/// inside each receiving node (net::InlineLink; direct partitions, no emulator process).
enum class NetworkMode { Relay, Link, Inline };
std::string_view to_string(NetworkMode m) noexcept;

struct NetworkSettings {
  bool enabled = false;             ///< a `network:` section was given: the emulator runs
  /// Per direction, parsed and checked once: a plain string in the YAML is one entry at t = 0.
  /// `m2s: "delay 100ms 10ms distribution normal"` or
  /// `m2s: [{t_s: 0, netem: "delay 0ms"}, {t_s: 10, netem: "delay 500ms"}]`.
  net::Schedule m2s, s2m;
  /// The same schedules in the user's own words, (t_s, netem words), for logs and summaries.
  std::vector<std::pair<double, std::string>> m2s_words, s2m_words;
  /// Each schedule on one line as written ("delay 10ms", or "t=0s: delay 0ms; t=10s: ..."; "" = none).
  std::string m2s_text, s2m_text;
  double relay_base_latency_us = 100.0;  ///< virtual time: what a direct DDS hop costs
  NetworkMode mode = NetworkMode::Relay;  ///< `network.mode: relay | link | inline`
};

struct ExperimentConfig {
  std::string name = "experiment";
  double duration_s = 10.0;
  std::uint64_t seed = 1;
  std::uint64_t session_id = 0;     ///< 0 = draw one at start (written back to the resolved config)
  DdsSettings dds;
  NodeSettings master, slave;
  SetupKind setup = SetupKind::Scara;  ///< the pair of plants (named by the slave's)
  SchemeConfig scheme;
  NetworkSettings network;
  double log_flush_ms = 100.0;
  std::string resolved;             ///< the whole config as run (with defaults and overrides), YAML text
};

/// An experiment config before parsing: a tree that overrides are applied to, then parsed — what a
/// sweep's points start from (runner/sweep.hpp), so the plan holding it needs no YAML. Copies are
/// deep (each point overrides its own copy). Made from a YAML tree by setup::make_draft (parse.hpp).
class ConfigDraft {
 public:
  ConfigDraft();
  ~ConfigDraft();
  ConfigDraft(const ConfigDraft& other);
  ConfigDraft& operator=(const ConfigDraft& other);
  ConfigDraft(ConfigDraft&&) noexcept;
  ConfigDraft& operator=(ConfigDraft&&) noexcept;
  /// One `key=value` (core::apply_override; core::ConfigError naming the key).
  void apply_override(const std::string& assignment);
  /// parse_experiment of the tree as it stands (core::ConfigError naming the key).
  ExperimentConfig parse() const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
  friend struct DraftAccess;
};

// parse_experiment (from a YAML tree) and absolutize_paths: setup/parse.hpp (the parser side).
/// load + overrides + parse, the way every executable does it. Every error names the file, the
/// key and, where the key is in the file (not from an override), its line: "FILE:LINE: key: ...".
ExperimentConfig load_experiment(const std::string& path, const std::vector<std::string>& overrides);

/// The command line's --netem-m2s / --netem-s2m words as overrides of network.m2s / network.s2m
/// (empty words: no override). One place for teleop, teleop-netem and the benchmarks.
std::vector<std::string> netem_overrides(const std::string& m2s_words, const std::string& s2m_words);

/// The seed of one direction's channel model (m2s or s2m), the same for the live relay and for
/// virtual time, so both draw the same sequence of decisions for a given experiment.seed.
std::uint64_t channel_seed(const ExperimentConfig& cfg, bool m2s);

/// The DDS domain a run uses (explicit, or derived from the session id).
std::uint32_t effective_domain(const ExperimentConfig& cfg);

}  // namespace teleop::setup
