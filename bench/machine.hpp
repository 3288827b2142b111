#pragma once
// The machine state a timing bench runs in, the same for its project and its baseline side: a CPU
// wake-up latency request (core::CpuLatencyRequest, /dev/cpu_dma_latency) held for the whole run,
// so both sides of a ratio see the same idle states. Without it a thread woken from a deep C-state
// or a halted vCPU is hundreds of us late (docs/delay.md "CPU wake-up latency").
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "teleop/core/realtime.hpp"

namespace teleop::bench {

struct CpuLatencyFlag {
  int us = 0;

  void add_to(CLI::App& app) {
    app.add_option("--cpu-latency-us", us,
                   "hold a CPU wake-up latency request of this many us for the whole run, both sides alike "
                   "(/dev/cpu_dma_latency, root; 0 = polling idle; -1 = no request: the machine's own idle states)")
        ->check(CLI::Range(-1, core::kMaxCpuLatency_us));
  }
  /// The request (held until the returned object dies); a refusal is printed, not fatal.
  core::CpuLatencyRequest hold() const {
    core::CpuLatencyRequest r(us);
    if (!r.warning().empty()) std::fprintf(stderr, "warning: %s\n", r.warning().c_str());
    return r;
  }
};

}  // namespace teleop::bench
