// teleop-slave: one slave node process (DDS, periodic loop, device, scheme). Thin: composes the
// library (teleop/runner/node_main.hpp); `teleop run` starts it, or run it by hand on its own machine.
#include "teleop/runner/node_main.hpp"

int main(int argc, char** argv) { return teleop::runner::node_main(teleop::node::Role::Slave, argc, argv); }
