// teleop-master: one master node process (DDS, periodic loop, device, scheme). Thin: composes the
// library (teleop/node/live.hpp); `teleop run` starts it, or run it by hand on its own machine.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "teleop/core/error.hpp"
#include "teleop/node/live.hpp"
#include "teleop/node/run.hpp"

int main(int argc, char** argv) {
  CLI::App app{"teleop-master: the master node of a bilateral teleoperation experiment.\n"
               "Reads the experiment file (the same one for every node), waits for its peer on DDS,\n"
               "runs its control loop for experiment.duration_s and writes master.csv / master.json into --out.\n"
               "Example: teleop-master --config examples/scara_pid.yaml --out runs/x --set dds.domain_id=7"};
  std::string config, out = ".";
  std::vector<std::string> sets;
  app.add_option("--config", config, "experiment YAML file")->required();
  app.add_option("--out", out, "directory for the CSV log and the JSON summary");
  app.add_option("--set", sets, "override a config key, e.g. --set master.rate_hz=500 (repeatable)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : teleop::node::kExitUsage;
  }
  try {
    const auto cfg = teleop::node::load_experiment(config, sets);
    auto& stop = teleop::node::install_stop_signals();
    return teleop::node::run_live_node(teleop::node::Role::Master, cfg, out, stop);
  } catch (const teleop::core::ConfigError& e) {
    spdlog::error("{}", e.what());
    return teleop::node::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::error("teleop-master failed: {}", e.what());
    return teleop::node::kExitFailed;
  }
}
