// teleop-netem: the delay/loss emulator between master and slave.
// Relay mode (default): over DDS, per direction, for one experiment (teleop/emulator/relay.hpp).
// Link mode (--link): a wire between two interfaces, every Ethernet frame (teleop/emulator/link.hpp).
// Thin: parses flags and composes the library. Netem words per direction come from the experiment
// file's `network:` section or from --netem-m2s / --netem-s2m (the same words `tc ... netem` takes).
#include <CLI/CLI.hpp>

#include "teleop/core/signals.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/main.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/emulator/link.hpp"
#include "teleop/emulator/relay.hpp"

// Long: the CLI11 option declarations, a flat list; each mode is a few library calls.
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
  int cpu_latency_us = teleop::emulator::RelayOptions{}.cpu_latency_us;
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
  app.add_option("--cpu-latency-us", cpu_latency_us,
                 "while running, ask the kernel to keep idle CPUs able to wake within this many us "
                 "(/dev/cpu_dma_latency, root; 0 = polling idle, best wake-up latency; -1 = no request)")
      ->check(CLI::Range(-1, teleop::core::kMaxCpuLatency_us));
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
  return teleop::core::guarded_main("teleop-netem", [&]() -> int {
    using namespace teleop;
    if (!link.empty()) {
      emulator::LinkRequest req{link, config, sets, m2s, s2m, std::nullopt};
      if (seed_opt->count() > 0) req.seed = seed;
      emulator::LinkOptions opt = emulator::make_link_options(req);
      opt.out_dir = out;
      opt.duration_s = duration_s;
      opt.spin_us = spin_us;
      opt.cpu_latency_us = cpu_latency_us;
      opt.busy_poll = busy_poll;
      auto& stop = core::install_stop_signals();
      return emulator::run_link(opt, stop);
    }
    const auto cfg = emulator::load_relay_config({config, sets, m2s, s2m});
    teleop::emulator::RelayOptions opt;
    opt.out_dir = out;
    opt.anchor_sender_stamp = !arrival_anchor;
    opt.spin_us = spin_us;
    opt.cpu_latency_us = cpu_latency_us;
    opt.hop_compensation = !no_hop_comp;
    auto& stop = teleop::core::install_stop_signals();
    return teleop::emulator::run_relay(cfg, opt, stop);
  });
}
