#pragma once
// teleop-netem link mode: the emulator as a wire. Every Ethernet frame that arrives on the master
// side interface goes through the m2s net::Channel (the same model the relay and virtual time
// use) and out of the slave side interface at its release time; frames the other way through the
// s2m channel. Nothing above Ethernet is looked at, so ARP, DDS discovery, user data, and IP
// fragments all see the emulated network — the way to put delay and loss between two network
// namespaces or two machines (a host with two NICs in the middle) without kernel netem.
//
// One thread per direction (SCHED_FIFO when permitted) owns its socket pair, its channel and its
// DelayLine: no lock on the forwarding path. It sleeps in ppoll() until input or `spin_us` before
// the earliest release, then busy-waits to the release. Frame buffers come from a pool that grows
// up to `max_held_frames` and is reused (no allocation in steady state); a frame that finds the
// pool exhausted is dropped and counted (`overflow`), as netem's `limit` would.
//
// Delay anchor: the arrival at the emulator (link frames carry no sender stamp).
//
// Outputs (out_dir): link_m2s.csv / link_s2m.csv (frame, t_recv_s, t_release_s, fate, bytes,
// ethertype; fate 0 lost, 1 delivered, 2 duplicate, 3 reordered, 4 dropped by the emulator:
// overflow / too big / device busy), netem.json at the end (per direction: received, dropped,
// duplicated, reordered, released, overflow, too_big, send_busy, send_errors, delay_ms and
// release_late_us percentiles).
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "teleop/net/netem_spec.hpp"

namespace teleop::emulator {

struct LinkOptions {
  std::string if_master;  ///< frames arriving here travel m2s
  std::string if_slave;   ///< frames arriving here travel s2m
  std::string out_dir = ".";
  net::Schedule m2s, s2m;
  std::uint64_t seed_m2s = 1, seed_s2m = 2;
  double duration_s = 0.0;     ///< 0 = until `stop`
  double spin_us = 100.0;      ///< busy-wait before each release (0..1000 µs)
  int priority = 85;           ///< SCHED_FIFO priority when permitted
  int cpu_latency_us = 0;      ///< CPU wake-up latency request held while forwarding (core::CpuLatencyRequest); -1 = none
  std::size_t max_held_frames = 1 << 16;
  /// One thread polls both interfaces without ever sleeping (SCHED_OTHER, so the nodes' real-time
  /// threads preempt it): no wake-up on the forwarding path, at the cost of one CPU kept busy.
  bool busy_poll = false;
  double flush_ms = 100.0;     ///< trace CSV flush period
};

/// What `teleop-netem --link` was given: the interface pair, and the netem words from a config
/// file (with --set overrides) and/or --netem-m2s / --netem-s2m.
struct LinkRequest {
  std::string link;                ///< "MASTER_SIDE_IF,SLAVE_SIDE_IF"
  std::string config;              ///< experiment file, optional
  std::vector<std::string> sets;   ///< --set overrides (need a config)
  std::string m2s_words, s2m_words;
  std::optional<std::uint64_t> seed;  ///< --seed: both directions' models; default: the config's, else 1
};

/// LinkOptions from a request: the config's schedules and seeds with the words as overrides, or the
/// words alone. Throws core::ConfigError naming the flag or key (--link, --set, network.m2s, ...).
LinkOptions make_link_options(const LinkRequest& req);

/// Forwards until `stop` or duration_s. Returns 0, or 1 when an interface went down or a send
/// failed persistently. Throws core::ConfigError for a missing interface, missing privilege or
/// the same interface on both sides; core::ParamError for bad options.
int run_link(const LinkOptions& opt, std::atomic<bool>& stop);

}  // namespace teleop::emulator
