#pragma once
// The virtual-time runner: both nodes and the channel model in one process on a discrete-event
// clock, with the same Node, device, controller and net::Channel objects as a live run.
#include <atomic>
#include <string>

#include "teleop/setup/experiment.hpp"

namespace teleop::runner {

/// Runs both nodes and the channel model in one process on a discrete-event clock.
/// Deterministic for a given config and seed. Writes the same files as a live run.
/// Returns false if `stop` ended it early.
bool run_virtual(const setup::ExperimentConfig& cfg, const std::string& out_dir, const std::atomic<bool>* stop = nullptr);

}  // namespace teleop::runner
