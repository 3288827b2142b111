#include "teleop/core/signals.hpp"

#include <signal.h>
#include <unistd.h>

namespace teleop::core {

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

}  // namespace teleop::core
