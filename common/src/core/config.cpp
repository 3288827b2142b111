#include "teleop/core/config.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

namespace teleop::core {
namespace {

std::vector<std::string> split_dotted(const std::string& key) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : key) {
    if (c == '.') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  parts.push_back(cur);
  for (const auto& p : parts) {
    if (p.empty()) throw ConfigError("key '" + key + "': empty component in dotted path");
  }
  return parts;
}

std::string type_name(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Scalar: return "scalar '" + n.Scalar() + "'";
    case YAML::NodeType::Sequence: return "list";
    case YAML::NodeType::Map: return "map";
    default: return "undefined";
  }
}

std::string range_text(double lo, double hi, bool lo_open = false) {
  std::string l = std::isinf(lo) ? "-inf" : fmt_value(lo);
  std::string h = std::isinf(hi) ? "inf" : fmt_value(hi);
  return std::string(lo_open ? "(" : "[") + l + ", " + h + "]";
}

}  // namespace

YAML::Node load_yaml_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("config file '" + path + "': cannot be opened (does it exist?)");
  std::stringstream ss;
  ss << in.rdbuf();
  return load_yaml_string(ss.str(), path);
}

YAML::Node load_yaml_string(const std::string& text, const std::string& origin) {
  try {
    YAML::Node n = YAML::Load(text);
    if (n.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!n.IsMap()) throw ConfigError(origin + ": the top level must be a map of sections, found " + type_name(n));
    return n;
  } catch (const YAML::ParserException& e) {
    throw ConfigError(origin + ": malformed YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                      std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

std::optional<YAML::Node> lookup(const YAML::Node& root, const std::string& dotted_key) {
  YAML::Node cur = YAML::Clone(root);
  for (const auto& part : split_dotted(dotted_key)) {
    if (!cur.IsMap()) return std::nullopt;
    YAML::Node next = cur[part];
    if (!next.IsDefined()) return std::nullopt;
    cur = next;
  }
  return cur;
}

void assign(YAML::Node& root, const std::string& dotted_key, const YAML::Node& value) {
  auto parts = split_dotted(dotted_key);
  // yaml-cpp nodes are handles: walk with references to the live tree.
  std::vector<YAML::Node> chain{root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node parent = chain.back();
    if (!parent.IsMap() && !parent.IsNull()) {
      throw ConfigError("key '" + dotted_key + "': '" + parts[i] + "' is inside a value that is not a map");
    }
    YAML::Node next = parent[parts[i]];
    if (!next.IsDefined() || next.IsNull()) {
      parent[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = parent[parts[i]];
    }
    if (!next.IsMap()) {
      throw ConfigError("key '" + dotted_key + "': '" + parts[i] + "' is a " + type_name(next) + ", not a map");
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

void apply_override(YAML::Node& root, const std::string& assignment) {
  auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set '" + assignment + "': expected key=value, e.g. --set master.rate_hz=500");
  }
  std::string key = assignment.substr(0, eq);
  std::string text = assignment.substr(eq + 1);
  YAML::Node value;
  try {
    value = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError("--set " + key + ": value '" + text + "' is not valid YAML: " + e.msg);
  }
  if (!value.IsDefined() || value.IsNull()) value = YAML::Node(text);
  assign(root, key, value);
}

ConfigNode::ConfigNode(YAML::Node node, std::string path) : node_(std::move(node)), path_(std::move(path)) {
  if (!node_.IsDefined() || node_.IsNull()) node_ = YAML::Node(YAML::NodeType::Map);
  if (!node_.IsMap()) {
    throw ConfigError(path_, (path_.empty() ? std::string("config") : path_) + ": expected a map of keys, found " +
                      type_name(node_));
  }
}

void ConfigNode::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(key_path(key), key_path(key) + ": " + what);
}

bool ConfigNode::has(const std::string& key) const {
  YAML::Node n = node_[key];
  return n.IsDefined() && !n.IsNull();
}

ConfigNode ConfigNode::child(const std::string& key) {
  used_.insert(key);
  YAML::Node n = node_[key];
  if (n.IsDefined() && !n.IsNull() && !n.IsMap()) fail(key, "expected a map, found " + type_name(n));
  if (!n.IsDefined() || n.IsNull()) {
    node_[key] = YAML::Node(YAML::NodeType::Map);
    n = node_[key];
  }
  return ConfigNode(n, key_path(key));
}

YAML::Node ConfigNode::scalar_at(const std::string& key) {
  used_.insert(key);
  YAML::Node n = node_[key];
  if (n.IsDefined() && !n.IsNull() && !n.IsScalar()) fail(key, "expected a single value, found " + type_name(n));
  return n;
}

double ConfigNode::to_double(const YAML::Node& n, const std::string& key) const {
  const std::string& s = n.Scalar();
  if (s == ".nan" || s == ".NaN" || s == "nan" || s == "NaN") fail(key, "value NaN is not allowed (need a finite number)");
  if (s == ".inf" || s == "-.inf" || s == "inf" || s == "-inf" || s == ".Inf") {
    fail(key, "value " + s + " is not allowed (need a finite number)");
  }
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "expected a number, found '" + s + "'");
  }
  if (!std::isfinite(v)) fail(key, "value " + s + " is not a finite number");
  return v;
}

double ConfigNode::get_double(const std::string& key, double def, double lo, double hi) {
  YAML::Node n = scalar_at(key);
  if (!n.IsDefined() || n.IsNull()) return def;
  double v = to_double(n, key);
  if (v < lo || v > hi) fail(key, "value " + fmt_value(v) + " is outside the allowed range " + range_text(lo, hi));
  return v;
}

double ConfigNode::get_double_gt(const std::string& key, double def, double lo_exclusive, double hi) {
  YAML::Node n = scalar_at(key);
  if (!n.IsDefined() || n.IsNull()) return def;
  double v = to_double(n, key);
  if (!(v > lo_exclusive) || v > hi) {
    fail(key, "value " + fmt_value(v) + " is outside the allowed range " + range_text(lo_exclusive, hi, true));
  }
  return v;
}

double ConfigNode::require_double(const std::string& key, double lo, double hi) {
  if (!has(key)) fail(key, "is required (a number in " + range_text(lo, hi) + ")");
  return get_double(key, 0.0, lo, hi);
}

long long ConfigNode::get_int(const std::string& key, long long def, long long lo, long long hi) {
  YAML::Node n = scalar_at(key);
  if (!n.IsDefined() || n.IsNull()) return def;
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    fail(key, "expected an integer, found '" + n.Scalar() + "'");
  }
  if (v < lo || v > hi) {
    fail(key, "value " + std::to_string(v) + " is outside the allowed range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  }
  return v;
}

bool ConfigNode::get_bool(const std::string& key, bool def) {
  YAML::Node n = scalar_at(key);
  if (!n.IsDefined() || n.IsNull()) return def;
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false, found '" + n.Scalar() + "'");
  }
}

std::string ConfigNode::get_string(const std::string& key, const std::string& def) {
  YAML::Node n = scalar_at(key);
  if (!n.IsDefined() || n.IsNull()) return def;
  return n.Scalar();
}

std::string ConfigNode::get_enum(const std::string& key, const std::string& def, const std::vector<std::string>& allowed) {
  std::string v = get_string(key, def);
  for (const auto& a : allowed) {
    if (a == v) return v;
  }
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  fail(key, "unknown value '" + v + "' (allowed: " + list + ")");
}

std::vector<double> ConfigNode::get_doubles(const std::string& key, const std::vector<double>& def, double lo,
                                            double hi, std::size_t max_n) {
  used_.insert(key);
  YAML::Node n = node_[key];
  if (!n.IsDefined() || n.IsNull()) return def;
  std::vector<double> out;
  auto check = [&](double v, const std::string& k) {
    if (v < lo || v > hi) fail(k, "value " + fmt_value(v) + " is outside the allowed range " + range_text(lo, hi));
    return v;
  };
  if (n.IsScalar()) {
    out.push_back(check(to_double(n, key), key));
    return out;
  }
  if (!n.IsSequence()) fail(key, "expected a number or a list of numbers, found " + type_name(n));
  if (n.size() == 0 || n.size() > max_n) {
    fail(key, "expected 1 to " + std::to_string(max_n) + " numbers, found " + std::to_string(n.size()));
  }
  for (std::size_t i = 0; i < n.size(); ++i) {
    std::string k = key + "[" + std::to_string(i) + "]";
    if (!n[i].IsScalar()) fail(k, "expected a number, found " + type_name(n[i]));
    out.push_back(check(to_double(n[i], k), k));
  }
  return out;
}

std::vector<std::string> ConfigNode::get_strings(const std::string& key, const std::vector<std::string>& def) {
  used_.insert(key);
  YAML::Node n = node_[key];
  if (!n.IsDefined() || n.IsNull()) return def;
  if (n.IsScalar()) return {n.Scalar()};
  if (!n.IsSequence()) fail(key, "expected a string or a list of strings, found " + type_name(n));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) fail(key + "[" + std::to_string(i) + "]", "expected a string, found " + type_name(n[i]));
    out.push_back(n[i].Scalar());
  }
  return out;
}

std::optional<YAML::Node> ConfigNode::get_node(const std::string& key) {
  used_.insert(key);
  YAML::Node n = node_[key];
  if (!n.IsDefined() || n.IsNull()) return std::nullopt;
  return n;
}

void ConfigNode::finish() const {
  std::vector<std::string> unknown;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    std::string k = it->first.as<std::string>();
    if (!used_.count(k)) unknown.push_back(k);
  }
  if (unknown.empty()) return;
  std::string allowed;
  for (const auto& u : used_) allowed += (allowed.empty() ? "" : ", ") + u;
  throw ConfigError(key_path(unknown.front()), "unknown key '" + key_path(unknown.front()) + "'" +
                    (allowed.empty() ? std::string() : " (allowed here: " + allowed + ")"));
}

}  // namespace teleop::core
