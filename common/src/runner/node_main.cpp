#include "teleop/runner/node_main.hpp"

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "teleop/core/signals.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/main.hpp"
#include "teleop/runner/live.hpp"
#include "teleop/runner/run.hpp"

namespace teleop::runner {

int node_main(node::Role role, int argc, char** argv) {
  const std::string r = to_string(role);
  CLI::App app{"teleop-" + r + ": the " + r + " node of a bilateral teleoperation experiment.\n" +
               "Reads the experiment file (the same one for every node), waits for its peer on DDS,\n" +
               "runs its control loop for experiment.duration_s and writes " + r + ".csv / " + r + ".json into --out.\n" +
               "Example: teleop-" + r + " --config examples/scara_pid.yaml --out runs/x --set experiment.session_id=7"};
  std::string config, out = ".";
  std::vector<std::string> sets;
  app.add_option("--config", config, "experiment YAML file")->required();
  app.add_option("--out", out, "directory for the CSV log and the JSON summary");
  app.add_option("--set", sets, "override a config key, e.g. --set " + r + ".rate_hz=500 (repeatable)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : core::kExitUsage;
  }
  const std::string program = "teleop-" + r;
  return core::guarded_main(program, [&]() -> int {
    const auto cfg = setup::load_experiment(config, sets);
    // A hand-started node's --out, like teleop run's and the relay's (a fresh container volume,
    // another machine's working directory).
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) throw core::ConfigError("--out " + out + ": cannot create directory: " + ec.message());
    // What ran, for `teleop report MASTER_DIR SLAVE_DIR` (teleop run has written it already).
    if (!std::filesystem::exists(out + "/config.yaml")) write_resolved_config(cfg, out);
    auto& stop = core::install_stop_signals();
    return run_live_node(role, cfg, out, stop);
  });
}

}  // namespace teleop::runner
