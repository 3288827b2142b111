#pragma once
// SIGINT/SIGTERM for a process that must stop cleanly (safe state, logs closed).
#include <atomic>

namespace teleop::core {

/// Installs SIGINT/SIGTERM handlers: the first sets the returned flag (clean stop: safe state,
/// logs closed), a second one exits at once with code 130 (logs stay line-complete).
std::atomic<bool>& install_stop_signals();

}  // namespace teleop::core
