#pragma once
// A live node process: real DDS, real clock (PeriodicLoop on CLOCK_MONOTONIC), CSV log with a
// writer thread, and a summary JSON at the end. teleop-master / teleop-slave are thin wrappers.
#include <atomic>
#include <string>
#include <string_view>

#include "teleop/setup/experiment.hpp"
#include "teleop/setup/dds.hpp"

namespace teleop::runner {

/// Runs one node until duration_s has elapsed, a stop message arrives, or `stop` is set.
/// Writes DIR/<role>.csv and DIR/<role>.json. Returns the process exit code (0 ok, 1 failed).
int run_live_node(node::Role role, const setup::ExperimentConfig& cfg, const std::string& out_dir, std::atomic<bool>& stop);

}  // namespace teleop::runner
