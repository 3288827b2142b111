#pragma once
// Network emulation inside the receiving node (`network.mode: inline`): every remote sample that
// arrives goes through a net::Channel (its fate and release time, the same models and seed as the
// relay and the virtual runner use for that direction) and waits in a DelayLine until it is due.
// No emulator process and no extra DDS hop: a round trip has the two deliveries of a direct link.
//
// Delay anchor: the sender's stamp (hdr.t_mono_ns) when it is on this host's clock, i.e. not after
// the arrival and less than 10 s before it (one host: the DDS hop is absorbed, as kernel netem on the
// sender's interface would); otherwise the arrival time (two hosts: delay = configured + the hop).
// A copy due at once (delay 0, or a hop longer than the delay) is handed out at once.
//
// Thread-safe: arrive() is called on the DDS listener thread, take_due() / wait_due() on the node's
// loop. arrive() does not allocate below the reserved depth; it never blocks for long (one mutex
// shared with the loop, held for a heap push or pop).
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

#include "teleop/core/messages.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/delay_line.hpp"

namespace teleop::net {

/// What one State sample costs on the wire for the channel's `rate` / `slot` budgets: payload +
/// UDP/IP + RTPS, approximately (the virtual runner's figure, so both draw the same fates).
inline constexpr std::size_t kStateWireBytes = sizeof(core::StateMsg) + 28 + 20 + 8;
/// wait_due()'s default spin: a thread woken by the kernel is tens of us late on an idle vCPU;
/// spinning the last 100 us (the relay's default --spin-us) costs 10 % of a core at 1 kHz.
inline constexpr std::int64_t kDefaultSpinNs = 100'000;

/// The delay anchor described above: `stamp_ns` if it is plausibly on this clock, else `arrival_ns`.
std::int64_t delay_anchor_ns(std::int64_t stamp_ns, std::int64_t arrival_ns) noexcept;

struct InlineStats {
  ChannelStats channel;            ///< sent = received here; dropped, duplicated, reordered ...
  std::uint64_t released = 0;      ///< copies handed to the node
  std::uint64_t held = 0;          ///< copies still waiting
  std::uint64_t stamp_anchored = 0;  ///< arrivals whose delay counted from the sender's stamp
};

class InlineLink {
 public:
  /// `bytes` per sample for the channel's `rate` / `slot` budgets (payload + UDP/IP + RTPS).
  /// Throws core::ConfigError for a schedule the channel cannot build.
  InlineLink(Schedule schedule, std::uint64_t seed, std::int64_t epoch_ns, std::size_t bytes = kStateWireBytes,
             std::size_t reserve = 1 << 14);

  /// One sample arrived at `arrival_ns` (CLOCK_MONOTONIC).
  void arrive(const core::StateMsg& m, std::int64_t arrival_ns);

  /// Appends the copies due at `now_ns`, in release order; returns how many.
  std::size_t take_due(std::int64_t now_ns, std::vector<core::StateMsg>& out);

  /// Blocks until a copy is due or CLOCK_MONOTONIC reaches `deadline_ns`; true if one is due.
  /// Sleeps to `spin_ns` before the earliest release and busy-waits the rest (a thread woken by the
  /// kernel is tens of us late on an idle CPU; 0 = sleep all the way).
  bool wait_due(std::int64_t deadline_ns, std::int64_t spin_ns = kDefaultSpinNs);

  /// Release time of the earliest held copy (INT64_MAX when none).
  std::int64_t next_release_ns() const;
  InlineStats stats() const;
  /// Drawn delays of the delivered copies, release - anchor, in ms (for netem.json).
  std::vector<double> delays_ms() const;

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  Channel channel_;
  DelayLine<core::StateMsg> line_;
  std::size_t bytes_;
  std::int64_t last_anchor_ns_ = 0;
  std::uint64_t released_ = 0, stamp_anchored_ = 0;
  std::vector<double> delays_ms_;
};

}  // namespace teleop::net
