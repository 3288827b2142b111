#pragma once
// One mapping from errors to exit codes for every executable (teleop, teleop-master, teleop-slave,
// teleop-netem, the benchmarks): bad usage, config or input (ConfigError, ParamError) -> 2; any
// other failure -> 1. The message is logged once, as spdlog's error line.
#include <spdlog/spdlog.h>

#include <exception>
#include <string_view>

#include "teleop/core/error.hpp"

namespace teleop::core {

/// The exit code DESIGN's contract gives an exception that reached main().
inline int exit_code_for(const std::exception& e) noexcept {
  if (dynamic_cast<const ConfigError*>(&e) != nullptr || dynamic_cast<const ParamError*>(&e) != nullptr) {
    return kExitUsage;
  }
  return kExitFailed;
}

/// Runs body() (which returns an exit code) and maps what it throws: logs the message and returns
/// exit_code_for(e). `program` prefixes messages of unexpected failures ("teleop-netem failed: ...").
template <class F>
int guarded_main(std::string_view program, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    const int code = exit_code_for(e);
    if (code == kExitUsage) {
      spdlog::error("{}", e.what());
    } else {
      spdlog::error("{} failed: {}", program, e.what());
    }
    return code;
  }
}

}  // namespace teleop::core
