#pragma once
// Errors that carry the offending key, so a user sees *which* parameter is wrong (Drake's habit).
#include <stdexcept>
#include <string>
#include <sstream>
#include <cmath>

namespace teleop::core {

/// A parameter out of its allowed range, thrown by constructors. `key` is the parameter's name
/// relative to the object; the config layer prefixes the YAML path. Maps to exit code 2.
class ParamError : public std::invalid_argument {
 public:
  ParamError(std::string key, const std::string& what)
      : std::invalid_argument(key + ": " + what), key_(std::move(key)), detail_(what) {}
  const std::string& key() const noexcept { return key_; }
  const std::string& detail() const noexcept { return detail_; }
 private:
  std::string key_;
  std::string detail_;
};

/// Bad configuration or missing input (exit code 2). The message names the key or file.
/// `key()` is the dotted config key when the error is about one (empty otherwise): the loader uses
/// it to add the file's line to the message.
class ConfigError : public std::runtime_error {
 public:
  /// An error about no config key (a file, a flag, a tool): key() is empty.
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
  ConfigError(std::string key, const std::string& what) : std::runtime_error(what), key_(std::move(key)) {}
  /// "key: what", with key() = key.
  static ConfigError at(const std::string& key, const std::string& what) { return ConfigError(key, key + ": " + what); }
  const std::string& key() const noexcept { return key_; }
 private:
  std::string key_;
};

/// Rethrows a constructor's ParamError as ConfigError with the YAML path prefixed.
template <class F>
auto with_prefix(const std::string& prefix, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const ParamError& e) {
    throw ConfigError(prefix + "." + e.key(), prefix + "." + e.key() + ": " + e.detail());
  }
}

/// Exit codes of every executable: 0 success; 1 the experiment ran but faulted or failed its own
/// checks; 2 bad usage, bad config or missing input.
enum ExitCode : int { kExitOk = 0, kExitFailed = 1, kExitUsage = 2 };

inline std::string fmt_value(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Throws ParamError unless lo <= v <= hi and v is finite.
inline void require_range(const std::string& key, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi) {
    throw ParamError(key, "value " + fmt_value(v) + " is outside the allowed range [" + fmt_value(lo) +
                              ", " + fmt_value(hi) + "]");
  }
}
/// Throws ParamError unless v > 0 and finite.
inline void require_positive(const std::string& key, double v) {
  if (!std::isfinite(v) || !(v > 0.0)) {
    throw ParamError(key, "value " + fmt_value(v) + " must be a finite number > 0");
  }
}
/// Throws ParamError unless v >= 0 and finite.
inline void require_nonnegative(const std::string& key, double v) {
  if (!std::isfinite(v) || v < 0.0) {
    throw ParamError(key, "value " + fmt_value(v) + " must be a finite number >= 0");
  }
}

}  // namespace teleop::core
