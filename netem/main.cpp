// teleop-netem: the delay/loss emulator between master and slave (relay mode over DDS).
// Thin: composes teleop/node/relay.hpp. Netem words per direction come from the experiment
// file's `network:` section or from --netem-m2s / --netem-s2m (the same words `tc ... netem` takes).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "teleop/core/error.hpp"
#include "teleop/node/live.hpp"
#include "teleop/node/relay.hpp"
#include "teleop/node/run.hpp"

int main(int argc, char** argv) {
  CLI::App app{"teleop-netem: emulate delay, jitter, loss, duplication, reordering and rate limits between\n"
               "teleop-master and teleop-slave, per direction, with the vocabulary of Linux netem.\n"
               "Example: teleop-netem --config exp.yaml --out runs/x --netem-m2s \"delay 100ms 10ms distribution normal\"\n"
               "         --netem-s2m \"loss gemodel 1% 10% 70% 0.1%\""};
  std::string config, out = ".", m2s, s2m;
  std::vector<std::string> sets;
  bool arrival_anchor = false, no_hop_comp = false;
  double spin_us = teleop::node::RelayOptions{}.spin_us;
  app.add_option("--config", config, "experiment YAML file")->required();
  app.add_option("--out", out, "directory for netem_m2s.csv, netem_s2m.csv and netem.json");
  app.add_option("--set", sets, "override a config key (repeatable)");
  app.add_option("--netem-m2s", m2s, "netem words for master->slave (overrides network.m2s)");
  app.add_option("--netem-s2m", s2m, "netem words for slave->master (overrides network.s2m)");
  app.add_flag("--anchor-arrival", arrival_anchor, "count delay from arrival at the emulator, not from the sender's stamp");
  app.add_flag("--no-hop-compensation", no_hop_comp,
               "do not bring releases forward by the measured DDS hop (receiver sees delay + one hop)");
  app.add_option("--spin-us", spin_us, "busy-wait this long before each release (0 = sleep to it)")
      ->check(CLI::Range(0.0, 1000.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : teleop::node::kExitUsage;
  }
  try {
    if (!m2s.empty()) sets.push_back("network.m2s=" + m2s);
    if (!s2m.empty()) sets.push_back("network.s2m=" + s2m);
    const auto cfg = teleop::node::load_experiment(config, sets);
    if (!cfg.network.enabled) {
      spdlog::error("{}: no `network:` section and no --netem-m2s/--netem-s2m: nothing to emulate", config);
      return teleop::node::kExitUsage;
    }
    teleop::node::RelayOptions opt;
    opt.out_dir = out;
    opt.anchor_sender_stamp = !arrival_anchor;
    opt.spin_us = spin_us;
    opt.hop_compensation = !no_hop_comp;
    auto& stop = teleop::node::install_stop_signals();
    return teleop::node::run_relay(cfg, opt, stop);
  } catch (const teleop::core::ConfigError& e) {
    spdlog::error("{}", e.what());
    return teleop::node::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::error("teleop-netem failed: {}", e.what());
    return teleop::node::kExitFailed;
  }
}
