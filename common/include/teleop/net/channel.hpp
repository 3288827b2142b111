#pragma once
// One direction of the emulated network: netem's per-packet decisions without a clock.
// on_send(send time, size) says whether the packet is lost, when each delivered copy is to be
// released, and whether it was reordered or corrupted; the caller holds the copies (DelayLine)
// and releases them on its own clock (live), or on the discrete-event clock (virtual time).
//
// Mirrors Linux net/sched/sch_netem.c (6.x, with the seeded prandom state of TCA_NETEM_PRNG_SEED):
//   netem_enqueue()  the order of the draws: duplicate, loss, corrupt, limit, clone, reorder/delay
//   get_crandom()    correlated uniform u32: answer = (U * (2^32 - rho') + last * rho') >> 32,
//                    rho' = rho + 1, rho = round(correlation * (2^32 - 1)); rho = 0 -> U
//   tabledist()      delay = tabledist(latency, jitter, crandom(delay_cor), table)  (dist_table.hpp)
//   loss_event()     random: loss >= crandom(loss_cor); loss_4state(); loss_gilb_ell()
//   packet_time_ns() (len + overhead, cell rounding) * 1e9 / rate [bytes/s], queued behind the
//                    latest release still in the queue
//   netem_dequeue()  `slot`: a packet leaves only when it is due AND the current slot has started;
//   get_slot_next()  a head packet due after the slot start finds the slot stale and draws a new
//                    one from the dequeue time: next = now + min + (U * (max - min) >> 32), or
//                    now + tabledist(delay, jitter, U, slot table); each slot lets out `packets`
//                    packets / `bytes` bytes (checked after each packet), then the next is drawn.
//                    Replayed at send time in send order, with the kernel's wake-ups (the
//                    previous release, the send into an idle link, the watchdog at
//                    max(time_to_send, slot start)) -- docs/netem.md lists what that leaves out.
// with U from net::Rng (xoshiro256**) instead of the kernel's prandom (docs/netem.md lists the
// differences). Extensions: `order preserve` (release = max(drawn, latest release so far)),
// traces (row delay/lost replace the draws), schedules (the whole spec switches at given times).
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "teleop/net/netem_spec.hpp"
#include "teleop/net/rng.hpp"
#include "teleop/net/trace.hpp"

namespace teleop::net {

/// What happens to one sent packet. Fixed size: on_send() does not allocate.
struct Decision {
  /// Release times of the delivered copies: [0] the packet, [1] its duplicate (if delivered).
  /// Always >= the send time (netem sends a packet whose drawn delay is negative at once).
  std::array<std::int64_t, 2> release_ns{};
  std::uint8_t copies = 0;          ///< 0 = lost, 1 = delivered, 2 = delivered twice
  std::uint8_t corrupted_mask = 0;  ///< bit i: copy i drew netem's corruption (payload untouched)
  bool reordered = false;           ///< a copy took netem's reorder path (sent at once, ahead of the queue)

  bool lost() const noexcept { return copies == 0; }
  bool duplicated() const noexcept { return copies == 2; }
  std::span<const std::int64_t> releases() const& noexcept { return {release_ns.data(), copies}; }
  /// Deleted: `for (t : ch.on_send(...).releases())` would iterate a destroyed temporary.
  std::span<const std::int64_t> releases() const&& = delete;
};

struct ChannelStats {
  std::uint64_t sent = 0;        ///< on_send() calls
  std::uint64_t delivered = 0;   ///< copies scheduled for release (duplicates included)
  std::uint64_t dropped = 0;     ///< sends with no copy delivered (loss model, trace or limit)
  std::uint64_t duplicated = 0;  ///< sends delivered twice
  std::uint64_t reordered = 0;   ///< copies that took the reorder path
  std::uint64_t corrupted = 0;   ///< copies that drew corruption
  std::uint64_t overlimit = 0;   ///< sends dropped because `limit` packets were in flight
  double loss_fraction() const noexcept { return sent == 0 ? 0.0 : static_cast<double>(dropped) / static_cast<double>(sent); }
};

class Channel {
 public:
  /// A fixed spec. `seed` seeds the generator unless the spec has its own `seed` word.
  /// Throws core::ConfigError for a spec the channel cannot build (see validate()).
  Channel(NetemSpec spec, std::uint64_t seed);
  /// A schedule: entry i applies to sends with send_ns - epoch_ns >= t_s[i] (perfect link before
  /// the first entry). Throws core::ConfigError if the schedule is invalid.
  Channel(Schedule schedule, std::uint64_t seed, std::int64_t epoch_ns = 0);

  /// Throws core::ConfigError if a Channel could not be built from `spec` (e.g. a distribution
  /// without its table: specs not made by parse_netem). Cheap: nothing is allocated per packet,
  /// so config loading can call it to turn a would-be run-time failure into a config error.
  static void validate(const NetemSpec& spec);
  /// validate_schedule() and validate() of every entry (errors prefixed "schedule[i]: ").
  static void validate(const Schedule& schedule);

  /// Decides the fate of one packet of `bytes` bytes sent at `send_ns` (any monotonic time base,
  /// non-decreasing across calls). Never throws, never allocates unless `limit` is set and the
  /// in-flight count grows past what was reserved (limit + 2, at most 65536).
  Decision on_send(std::int64_t send_ns, std::size_t bytes) noexcept;

  const ChannelStats& stats() const noexcept { return stats_; }
  /// The spec deciding sends now; an empty (pass-through) spec before a schedule's first entry.
  const NetemSpec& active_spec() const noexcept;

 private:
  struct Crnd {
    std::uint32_t last = 0;
    std::uint32_t rho = 0;
  };
  enum class GeState : std::uint8_t { Good, Bad };
  enum class FourState : std::uint8_t { TxInGap, TxInBurst, LostInGap, LostInBurst };
  struct Compiled {
    std::int64_t latency_ns = 0;
    std::int32_t jitter_ns = 0;
    const DistTable* table = nullptr;
    LossModel model = LossModel::Random;
    std::uint32_t loss = 0;
    std::uint32_t a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0;  // sch_netem.c clgstate
    std::uint32_t duplicate = 0, reorder = 0, corrupt = 0;
    std::uint32_t gap = 0;
    std::uint64_t rate_Bps = 0;
    std::int32_t packet_overhead = 0;
    std::uint32_t cell_size = 0;
    std::int32_t cell_overhead = 0;
    std::uint32_t limit = 0;  // 0 = unlimited
    bool order_preserve = false;
    const Trace* trace = nullptr;
    TraceEnd trace_end = TraceEnd::Cycle;
    std::uint32_t delay_corr = 0, loss_corr = 0, dup_corr = 0, reorder_corr = 0, corrupt_corr = 0;
    // slot (sch_netem.c slot_config, after get_slot(): 0 budgets -> INT_MAX)
    bool slot = false;                  // the kernel's slot_next != 0
    std::int64_t slot_min_ns = 0, slot_max_ns = 0;
    const DistTable* slot_table = nullptr;
    bool slot_dist = false;             // `slot distribution`: tabledist instead of min..max
    std::int64_t slot_dist_delay_ns = 0;
    std::int32_t slot_dist_jitter_ns = 0;
    std::int64_t slot_packets = 0, slot_bytes = 0;
  };

  static Compiled compile(const NetemSpec& s);
  /// The slot part of compile() (s.slot.enabled).
  static void compile_slot(const NetemSpec& s, Compiled& c);
  /// netem_change() with the entry's spec, configured at `config_ns` (the slot's first start).
  void apply(std::size_t entry, std::int64_t config_ns) noexcept;
  std::uint32_t crandom(Crnd& c) noexcept;
  bool loss_event(const TraceRow* row) noexcept;
  bool loss_4state() noexcept;
  bool loss_gilb_ell() noexcept;
  std::int64_t packet_time_ns(std::size_t bytes) const noexcept;
  /// The reorder/delay/rate part of netem_enqueue for one copy; returns its release time.
  std::int64_t schedule_copy(std::int64_t send_ns, std::size_t bytes, const TraceRow* row, bool& reordered) noexcept;
  void track_in_flight(std::int64_t release_ns) noexcept;
  /// get_slot_next(): the next slot starts a drawn delay after `now_ns`, with full budgets.
  void next_slot(std::int64_t now_ns) noexcept;
  /// netem_dequeue() for one packet due at `due_ns`: when it leaves through the slots.
  std::int64_t slot_release(std::int64_t due_ns, std::int64_t send_ns, std::size_t bytes) noexcept;

  Schedule schedule_;
  std::vector<std::int64_t> switch_ns_;  // epoch + t_s of each entry
  std::vector<Compiled> compiled_;
  std::size_t next_entry_ = 0;            // first entry not yet applied
  Compiled c_{};                          // active
  NetemSpec passthrough_{};

  Rng rng_;
  Crnd delay_cor_, loss_cor_, dup_cor_, reorder_cor_, corrupt_cor_;
  FourState four_ = FourState::TxInGap;
  GeState ge_ = GeState::Good;
  std::uint32_t counter_ = 0;             // packets since the last reorder (sch_netem.c q->counter)
  TraceCursor cursor_;

  std::int64_t max_release_ns_ = std::numeric_limits<std::int64_t>::min();  // latest time_to_send so far
  // slot state (sch_netem.c slotstate) and the time of the last packet that left through a slot
  std::int64_t slot_next_ns_ = std::numeric_limits<std::int64_t>::min();
  std::int64_t slot_packets_left_ = 0, slot_bytes_left_ = 0;
  std::int64_t slot_last_ns_ = std::numeric_limits<std::int64_t>::min();
  std::vector<std::int64_t> in_flight_;   // min-heap of release times, kept only with `limit`
  ChannelStats stats_;
};

}  // namespace teleop::net
