// teleop-netem: the delay/loss emulator between master and slave.
// Relay mode (default): over DDS, per direction, for one experiment (teleop/emulator/relay.hpp).
// Link mode (--link): a wire between two interfaces, every Ethernet frame (teleop/emulator/link.hpp).
// Thin: parses flags and composes the library. Netem words per direction come from the experiment
// file's `network:` section or from --netem-m2s / --netem-s2m (the same words `tc ... netem` takes).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "teleop/core/signals.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/rng.hpp"
#include "teleop/net/netem_spec.hpp"
#include "teleop/emulator/link.hpp"
#include "teleop/runner/live.hpp"
#include "teleop/emulator/relay.hpp"
#include "teleop/runner/run.hpp"

namespace {

int run_link_mode(const std::string& link, const std::string& config, const std::vector<std::string>& sets,
                  const std::string& m2s, const std::string& s2m, const std::string& out, double duration_s,
                  double spin_us, std::uint64_t seed, bool seed_given, bool busy_poll) {
  using namespace teleop;
  const auto comma = link.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 == link.size()) {
    spdlog::error("--link: '{}' must be MASTER_SIDE_IF,SLAVE_SIDE_IF (two interface names)", link);
    return core::kExitUsage;
  }
  emulator::LinkOptions opt;
  opt.if_master = link.substr(0, comma);
  opt.if_slave = link.substr(comma + 1);
  opt.out_dir = out;
  opt.duration_s = duration_s;
  opt.spin_us = spin_us;
  opt.busy_poll = busy_poll;
  std::vector<std::pair<double, std::string>> w_m2s{{0.0, ""}}, w_s2m{{0.0, ""}};
  if (!config.empty()) {
    std::vector<std::string> all = sets;
    if (!m2s.empty()) all.push_back("network.m2s=" + m2s);
    if (!s2m.empty()) all.push_back("network.s2m=" + s2m);
    const auto cfg = setup::load_experiment(config, all);
    if (!cfg.network.m2s.empty()) w_m2s = cfg.network.m2s;
    if (!cfg.network.s2m.empty()) w_s2m = cfg.network.s2m;
    opt.seed_m2s = setup::channel_seed(cfg, true);
    opt.seed_s2m = setup::channel_seed(cfg, false);
    opt.flush_ms = cfg.log_flush_ms;
  } else {
    if (!sets.empty()) {
      spdlog::error("--set needs --config (in link mode without a config, give --netem-m2s/--netem-s2m)");
      return core::kExitUsage;
    }
    w_m2s = {{0.0, m2s}};
    w_s2m = {{0.0, s2m}};
  }
  if (seed_given) {
    opt.seed_m2s = core::splitmix64(seed);
    opt.seed_s2m = core::splitmix64(seed);
  }
  auto parse = [](const char* key, const std::vector<std::pair<double, std::string>>& w) {
    try {
      return net::parse_schedule(w);
    } catch (const core::ConfigError& e) {
      throw core::ConfigError(std::string(key) + ": " + e.what());
    }
  };
  opt.m2s = parse("--netem-m2s", w_m2s);
  opt.s2m = parse("--netem-s2m", w_s2m);
  auto& stop = core::install_stop_signals();
  return emulator::run_link(opt, stop);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"teleop-netem: emulate delay, jitter, loss, duplication, reordering and rate limits between\n"
               "teleop-master and teleop-slave, per direction, with the vocabulary of Linux netem.\n"
               "Relay mode (DDS, one experiment):\n"
               "  teleop-netem --config exp.yaml --out runs/x --netem-m2s \"delay 100ms 10ms distribution normal\"\n"
               "               --netem-s2m \"loss gemodel 1% 10% 70% 0.1%\"\n"
               "Link mode (every Ethernet frame between two interfaces; root or CAP_NET_RAW):\n"
               "  teleop-netem --link m0,s0 --netem-m2s \"delay 50ms\" --netem-s2m \"delay 50ms loss 1%\" --out /tmp/l\n"
               "  (deploy/netns-testbed.sh builds three namespaces with the emulator in the middle)"};
  std::string config, out = ".", m2s, s2m, link;
  std::vector<std::string> sets;
  bool arrival_anchor = false, no_hop_comp = false;
  double spin_us = teleop::emulator::RelayOptions{}.spin_us, duration_s = 0.0;
  std::uint64_t seed = 1;
  app.add_option("--config", config, "experiment YAML file (required in relay mode)");
  app.add_option("--out", out, "directory for the traces and netem.json");
  app.add_option("--set", sets, "override a config key (repeatable)");
  app.add_option("--netem-m2s", m2s, "netem words for master->slave (overrides network.m2s)");
  app.add_option("--netem-s2m", s2m, "netem words for slave->master (overrides network.s2m)");
  app.add_flag("--anchor-arrival", arrival_anchor, "relay: count delay from arrival at the emulator, not from the sender's stamp");
  app.add_flag("--no-hop-compensation", no_hop_comp,
               "relay: do not bring releases forward by the measured DDS hop (receiver sees delay + one hop)");
  app.add_option("--spin-us", spin_us, "busy-wait this long before each release (0 = sleep to it)")
      ->check(CLI::Range(0.0, 1000.0));
  auto* link_opt = app.add_option("--link", link, "link mode: MASTER_SIDE_IF,SLAVE_SIDE_IF (frames in on the first go m2s)");
  app.add_option("--duration", duration_s, "link mode: stop after this many seconds (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e7))
      ->needs(link_opt);
  bool busy_poll = false;
  app.add_flag("--busy-poll", busy_poll,
               "link mode: one thread polls both interfaces without sleeping (no wake-up per frame; one CPU busy)")
      ->needs(link_opt);
  auto* seed_opt = app.add_option("--seed", seed, "link mode: seed of the channel models (default: the config's, else 1)")
                       ->needs(link_opt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : teleop::core::kExitUsage;
  }
  try {
    if (!link.empty()) {
      return run_link_mode(link, config, sets, m2s, s2m, out, duration_s, spin_us, seed, seed_opt->count() > 0, busy_poll);
    }
    if (config.empty()) {
      spdlog::error("--config is required in relay mode (or give --link MASTER_IF,SLAVE_IF for link mode)");
      return teleop::core::kExitUsage;
    }
    if (!m2s.empty()) sets.push_back("network.m2s=" + m2s);
    if (!s2m.empty()) sets.push_back("network.s2m=" + s2m);
    const auto cfg = teleop::setup::load_experiment(config, sets);
    if (cfg.network.mode == teleop::setup::NetworkMode::Link) {
      spdlog::error("{}: network.mode is link: run teleop-netem --link MASTER_IF,SLAVE_IF on the host in the middle", config);
      return teleop::core::kExitUsage;
    }
    if (!cfg.network.enabled) {
      spdlog::error("{}: no `network:` section and no --netem-m2s/--netem-s2m: nothing to emulate", config);
      return teleop::core::kExitUsage;
    }
    teleop::emulator::RelayOptions opt;
    opt.out_dir = out;
    opt.anchor_sender_stamp = !arrival_anchor;
    opt.spin_us = spin_us;
    opt.hop_compensation = !no_hop_comp;
    auto& stop = teleop::core::install_stop_signals();
    return teleop::emulator::run_relay(cfg, opt, stop);
  } catch (const teleop::core::ConfigError& e) {
    spdlog::error("{}", e.what());
    return teleop::core::kExitUsage;
  } catch (const teleop::core::ParamError& e) {
    spdlog::error("{}", e.what());
    return teleop::core::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::error("teleop-netem failed: {}", e.what());
    return teleop::core::kExitFailed;
  }
}
