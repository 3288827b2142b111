#pragma once
// Typed, validated access to a YAML experiment file. Every getter knows the key path, so an error
// reads "master.rate_hz: value -5 is outside the allowed range (0, 100000]" (exit code 2), and
// finish() rejects keys nobody asked for ("unknown key 'master.rat_hz' (allowed: device, rate_hz)").
#include <yaml-cpp/yaml.h>

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "teleop/core/error.hpp"

namespace teleop::core {

/// Loads a YAML file; missing file or malformed YAML -> ConfigError naming file, line and column.
YAML::Node load_yaml_file(const std::string& path);
/// Parses YAML text (for tests and --set values); `origin` names the source in messages.
YAML::Node load_yaml_string(const std::string& text, const std::string& origin);

/// Applies one `--set a.b.c=value` override in place. The value is parsed as YAML (so `3`, `true`,
/// `[1, 2]`, `"delay 10ms"` keep their types). Creates intermediate maps; throws ConfigError for
/// a malformed assignment or when a path goes through a non-map.
void apply_override(YAML::Node& root, const std::string& assignment);

/// Reads a YAML value at a path without consuming (for sweeps/validation); nullopt when absent.
std::optional<YAML::Node> lookup(const YAML::Node& root, const std::string& dotted_key);
/// Sets a value at a path (creating maps), used by sweeps to write axis values.
void assign(YAML::Node& root, const std::string& dotted_key, const YAML::Node& value);

class ConfigNode {
 public:
  ConfigNode(YAML::Node node, std::string path);

  const std::string& path() const { return path_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const std::string& key) const;
  bool is_map() const { return node_.IsMap(); }
  const YAML::Node& raw() const { return node_; }

  /// Child map; absent -> an empty map node (all defaults apply). Not-a-map -> ConfigError.
  ConfigNode child(const std::string& key);

  double get_double(const std::string& key, double def, double lo, double hi);
  double require_double(const std::string& key, double lo, double hi);
  /// Like get_double but the lower bound is exclusive: (lo, hi].
  double get_double_gt(const std::string& key, double def, double lo_exclusive, double hi);
  long long get_int(const std::string& key, long long def, long long lo, long long hi);
  bool get_bool(const std::string& key, bool def);
  std::string get_string(const std::string& key, const std::string& def);
  /// A string from a closed set; the error lists the allowed values.
  std::string get_enum(const std::string& key, const std::string& def, const std::vector<std::string>& allowed);
  /// A scalar or a list of up to `max_n` numbers; a scalar is broadcast to `n_broadcast` entries.
  std::vector<double> get_doubles(const std::string& key, const std::vector<double>& def, double lo, double hi,
                                  std::size_t max_n = 3);
  std::vector<std::string> get_strings(const std::string& key, const std::vector<std::string>& def);
  /// The raw node (marks the key used); for free-form parts handed to another parser.
  std::optional<YAML::Node> get_node(const std::string& key);

  /// Marks keys as known without reading them (parsed elsewhere).
  void accept(const std::string& key) { used_.insert(key); }
  /// Throws ConfigError if the map has keys that were never read (lists the allowed ones).
  void finish() const;
  /// Throws ConfigError "path.key: what" naming the key.
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  YAML::Node scalar_at(const std::string& key);
  double to_double(const YAML::Node& n, const std::string& key) const;

  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace teleop::core
