#pragma once
// The whole of teleop-master / teleop-slave: flags, config, signals, run, exit code.
#include "teleop/node/node.hpp"

namespace teleop::runner {

/// Parses `--config FILE --out DIR [--set k=v]...`, runs the live node, maps errors to exit codes
/// (2 for bad usage or config, 1 for a failed run).
int node_main(node::Role role, int argc, char** argv);

}  // namespace teleop::runner
