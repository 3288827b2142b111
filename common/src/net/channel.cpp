#include "teleop/net/channel.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

#include "teleop/core/error.hpp"
#include "teleop/net/dist_table.hpp"

namespace teleop::net {

namespace {

__extension__ typedef unsigned __int128 u128;  // len * 1e9 needs more than 64 bits for huge lengths

/// tc's set_percent(): a fraction as the kernel's u32 probability, rint(p * (2^32 - 1)).
std::uint32_t to_u32(double frac) {
  const double v = std::rint(std::clamp(frac, 0.0, 1.0) * 4294967295.0);
  return static_cast<std::uint32_t>(v);
}

}  // namespace

Channel::Compiled Channel::compile(const NetemSpec& s) {
  Compiled c;
  c.latency_ns = s.delay_ns;
  c.jitter_ns = static_cast<std::int32_t>(std::min<std::int64_t>(s.jitter_ns, std::numeric_limits<std::int32_t>::max()));
  c.table = s.dist_table.ptr.get();
  if (s.distribution != Distribution::Uniform && c.table == nullptr && c.jitter_ns != 0) {
    throw core::ConfigError("netem \"" + s.to_string() + "\": distribution " + std::string(to_string(s.distribution)) +
                            " has no table loaded (build specs with parse_netem)");
  }
  c.model = s.loss_given ? s.loss_model : LossModel::Random;
  c.loss = s.loss_model == LossModel::Random ? to_u32(s.loss) : 0;
  if (s.loss_model == LossModel::FourState) {
    // get_loss_clg(): a1 = p13, a2 = p31, a3 = p32, a4 = p14, a5 = p23
    c.a1 = to_u32(s.state.p13);
    c.a2 = to_u32(s.state.p31);
    c.a3 = to_u32(s.state.p32);
    c.a4 = to_u32(s.state.p14);
    c.a5 = to_u32(s.state.p23);
  } else if (s.loss_model == LossModel::GilbertElliott) {
    // a1 = p, a2 = r, a3 = h, a4 = 1-k; tc turns the user's "1-h" into h = UINT32_MAX - (1-h).
    c.a1 = to_u32(s.ge.p);
    c.a2 = to_u32(s.ge.r);
    c.a3 = 0xFFFFFFFFU - to_u32(s.ge.one_minus_h);
    c.a4 = to_u32(s.ge.one_minus_k);
  }
  c.duplicate = to_u32(s.duplicate);
  c.reorder = to_u32(s.reorder);
  c.corrupt = to_u32(s.corrupt);
  c.gap = s.gap;
  if (c.gap != 0 && !(s.reorder > 0.0)) c.reorder = 0xFFFFFFFFU;  // netem_change(): gap alone = always
  c.rate_Bps = s.rate_Bps;
  c.packet_overhead = s.packet_overhead;
  c.cell_size = s.cell_size;
  c.cell_overhead = s.cell_overhead;
  c.limit = s.limit.value_or(0);
  c.order_preserve = s.order_preserve;
  c.trace = s.trace.ptr.get();
  c.trace_end = s.trace_end;
  c.delay_corr = to_u32(s.delay_corr);
  c.loss_corr = to_u32(s.loss_corr);
  c.dup_corr = to_u32(s.duplicate_corr);
  c.reorder_corr = to_u32(s.reorder_corr);
  c.corrupt_corr = to_u32(s.corrupt_corr);
  if (s.slot.enabled) compile_slot(s, c);
  return c;
}

void Channel::compile_slot(const NetemSpec& s, Compiled& c) {
  const auto& sl = s.slot;
  if (sl.min_delay_ns < 0 || sl.max_delay_ns < sl.min_delay_ns || sl.max_packets < 0 || sl.max_bytes < 0 ||
      (sl.use_dist && (sl.dist_jitter_ns <= 0 || sl.dist_jitter_ns > std::numeric_limits<std::int32_t>::max()))) {
    throw core::ConfigError("netem \"" + s.to_string() +
                            "\": slot needs 0 <= MIN <= MAX, 0 < JITTER <= 2147483647ns and budgets >= 0");
  }
  if (sl.use_dist && sl.dist != Distribution::Uniform && sl.table.ptr == nullptr) {
    throw core::ConfigError("netem \"" + s.to_string() + "\": slot distribution " + std::string(to_string(sl.dist)) +
                            " has no table loaded (build specs with parse_netem)");
  }
  // get_slot(): slotting is on unless every delay is 0; a 0 budget means INT_MAX.
  c.slot = sl.use_dist ? sl.dist_jitter_ns != 0 : (sl.min_delay_ns | sl.max_delay_ns) != 0;
  c.slot_dist = sl.use_dist;
  c.slot_min_ns = sl.min_delay_ns;
  c.slot_max_ns = sl.max_delay_ns;
  c.slot_table = sl.table.ptr.get();
  c.slot_dist_delay_ns = sl.dist_delay_ns;
  c.slot_dist_jitter_ns = static_cast<std::int32_t>(sl.dist_jitter_ns);
  constexpr std::int64_t kIntMax = std::numeric_limits<std::int32_t>::max();
  c.slot_packets = sl.max_packets != 0 ? sl.max_packets : kIntMax;
  c.slot_bytes = sl.max_bytes != 0 ? sl.max_bytes : kIntMax;
}

void Channel::validate(const NetemSpec& spec) { (void)compile(spec); }

void Channel::validate(const Schedule& schedule) {
  validate_schedule(schedule);
  for (std::size_t i = 0; i < schedule.entries.size(); ++i) {
    try {
      (void)compile(schedule.entries[i].spec);
    } catch (const core::ConfigError& e) {
      throw core::ConfigError("schedule[" + std::to_string(i) + "]: " + e.what());
    }
  }
}

Channel::Channel(NetemSpec spec, std::uint64_t seed) : Channel(Schedule::constant(std::move(spec)), seed, 0) {
  // A fixed spec applies from the first send, whatever its time base: configured "long before".
  apply(next_entry_++, std::numeric_limits<std::int64_t>::min());
}

Channel::Channel(Schedule schedule, std::uint64_t seed, std::int64_t epoch_ns)
    : schedule_(std::move(schedule)), rng_(seed) {
  validate_schedule(schedule_);
  std::uint32_t max_limit = 0;
  for (const auto& e : schedule_.entries) {
    compiled_.push_back(compile(e.spec));
    max_limit = std::max(max_limit, compiled_.back().limit);
    switch_ns_.push_back(epoch_ns + static_cast<std::int64_t>(std::llround(e.t_s * 1e9)));
  }
  // Reserve for the largest limit + 2, but not gigabytes for a huge `limit` that a real stream
  // never fills (on_send() then allocates only if the queue really grows that long).
  constexpr std::size_t kMaxReserve = std::size_t{1} << 16;
  if (max_limit != 0) in_flight_.reserve(std::min(static_cast<std::size_t>(max_limit) + 2, kMaxReserve));
}

const NetemSpec& Channel::active_spec() const noexcept {
  return next_entry_ == 0 ? passthrough_ : schedule_.entries[next_entry_ - 1].spec;
}

void Channel::apply(std::size_t entry, std::int64_t config_ns) noexcept {
  // netem_change(): the new options replace the old ones; packets already queued keep their
  // times (max_release_ns_, in_flight_ persist), the reorder counter restarts, the loss chain
  // restarts in its first state, and init_crandom() seeds each correlation with a fresh draw.
  const NetemSpec& s = schedule_.entries[entry].spec;
  if (s.seed) rng_.reseed(*s.seed);
  c_ = compiled_[entry];
  delay_cor_ = Crnd{rng_.next_u32(), c_.delay_corr};
  loss_cor_ = Crnd{rng_.next_u32(), c_.loss_corr};
  dup_cor_ = Crnd{rng_.next_u32(), c_.dup_corr};
  reorder_cor_ = Crnd{rng_.next_u32(), c_.reorder_corr};
  corrupt_cor_ = Crnd{rng_.next_u32(), c_.corrupt_corr};
  four_ = FourState::TxInGap;
  ge_ = GeState::Good;
  counter_ = 0;
  cursor_ = c_.trace != nullptr ? TraceCursor(c_.trace, c_.trace_end) : TraceCursor();
  // get_slot(): full budgets, the first slot "starts" at configuration time. slot_last_ns_ stays:
  // packets that left through an earlier slot config are still ahead in the queue.
  slot_next_ns_ = config_ns;
  slot_packets_left_ = c_.slot_packets;
  slot_bytes_left_ = c_.slot_bytes;
}

std::uint32_t Channel::crandom(Crnd& st) noexcept {
  // get_crandom(): no correlation -> a plain draw.
  if (st.rho == 0) return rng_.next_u32();
  const std::uint64_t value = rng_.next_u32();
  const std::uint64_t rho = static_cast<std::uint64_t>(st.rho) + 1;
  const std::uint64_t answer = (value * ((1ULL << 32) - rho) + static_cast<std::uint64_t>(st.last) * rho) >> 32;
  st.last = static_cast<std::uint32_t>(answer);
  return st.last;
}

bool Channel::loss_4state() noexcept {
  // loss_4state(): one draw decides the next state; the packet is lost if that state is a loss
  // state. Sums in 64 bits (the kernel's u32 sums could wrap; parse_netem bounds them by 100%).
  const std::uint64_t rnd = rng_.next_u32();
  switch (four_) {
    case FourState::TxInGap:
      if (rnd < c_.a4) {
        four_ = FourState::LostInGap;
        return true;
      }
      if (rnd < static_cast<std::uint64_t>(c_.a1) + c_.a4) {
        four_ = FourState::LostInBurst;
        return true;
      }
      return false;
    case FourState::TxInBurst:
      if (rnd < c_.a5) {
        four_ = FourState::LostInBurst;
        return true;
      }
      return false;
    case FourState::LostInBurst:
      if (rnd < c_.a3) {
        four_ = FourState::TxInBurst;
      } else if (rnd < static_cast<std::uint64_t>(c_.a2) + c_.a3) {
        four_ = FourState::TxInGap;
      } else {
        return true;
      }
      return false;
    case FourState::LostInGap:
      four_ = FourState::TxInGap;
      return false;
  }
  return false;
}

bool Channel::loss_gilb_ell() noexcept {
  // loss_gilb_ell(): first draw moves the chain, second draw decides loss with the probability
  // of the state the packet found on arrival (1-k in Good, 1-h in Bad).
  switch (ge_) {
    case GeState::Good:
      if (rng_.next_u32() < c_.a1) ge_ = GeState::Bad;
      return rng_.next_u32() < c_.a4;
    case GeState::Bad:
      if (rng_.next_u32() < c_.a2) ge_ = GeState::Good;
      return rng_.next_u32() > c_.a3;
  }
  return false;
}

bool Channel::loss_event(const TraceRow* row) noexcept {
  if (row != nullptr && c_.trace->has_lost) return row->lost;
  switch (c_.model) {
    case LossModel::Random:
      return c_.loss != 0 && c_.loss >= crandom(loss_cor_);  // 0 => none, ~0 => all
    case LossModel::FourState:
      return loss_4state();
    case LossModel::GilbertElliott:
      return loss_gilb_ell();
  }
  return false;
}

std::int64_t Channel::packet_time_ns(std::size_t bytes) const noexcept {
  // packet_time_ns(): overhead, then whole cells of cell_size each carrying cell_overhead.
  std::int64_t len = static_cast<std::int64_t>(bytes) + c_.packet_overhead;
  if (len < 0) len = 0;
  if (c_.cell_size != 0) {
    std::int64_t cells = len / c_.cell_size;
    if (len > cells * static_cast<std::int64_t>(c_.cell_size)) ++cells;  // extra cell for the remainder
    len = cells * (static_cast<std::int64_t>(c_.cell_size) + c_.cell_overhead);
    if (len < 0) len = 0;
  }
  const u128 ns = static_cast<u128>(len) * 1'000'000'000ULL / c_.rate_Bps;
  return static_cast<std::int64_t>(ns);
}

std::int64_t Channel::schedule_copy(std::int64_t send_ns, std::size_t bytes, const TraceRow* row,
                                    bool& reordered) noexcept {
  std::int64_t release = send_ns;
  if (c_.gap == 0 || counter_ + 1 < c_.gap || c_.reorder < crandom(reorder_cor_)) {
    std::int64_t delay = 0;
    if (row != nullptr) {
      delay = row->delay_ns;
    } else if (c_.jitter_ns != 0) {
      delay = tabledist(c_.latency_ns, c_.jitter_ns, crandom(delay_cor_), c_.table);
    } else {
      delay = c_.latency_ns;
    }
    std::int64_t now = send_ns;
    if (c_.rate_Bps != 0) {
      // The last packet still queued is the reference point: its release time is a bonus
      // subtracted from this packet's delay, then the serialization time is added.
      if (max_release_ns_ > now) {
        delay = std::max<std::int64_t>(0, delay - (max_release_ns_ - now));
        now = max_release_ns_;
      }
      delay += packet_time_ns(bytes);
    }
    release = now + delay;
    ++counter_;
  } else {
    // Reorder: the packet goes to the head of the queue and leaves at once.
    release = send_ns;
    counter_ = 0;
    reordered = true;
  }
  release = std::max(release, send_ns);  // a negative drawn delay means "now"
  if (c_.order_preserve) release = std::max(release, max_release_ns_);
  max_release_ns_ = std::max(max_release_ns_, release);  // time_to_send: what rate queues behind
  // Reordered packets sit in the qdisc's head queue, which netem_dequeue() empties before it
  // looks at the slots: they leave at once and use no slot budget.
  if (c_.slot && !reordered) release = slot_release(release, send_ns, bytes);
  return release;
}

void Channel::next_slot(std::int64_t now_ns) noexcept {
  std::int64_t d = 0;
  if (!c_.slot_dist) {
    // min + (U * (max - min) >> 32), the widening product as in mul_u64_u32_shr() (older kernels
    // overflowed s64 for ranges above ~2.1 s).
    const u128 span = static_cast<u128>(static_cast<std::uint64_t>(c_.slot_max_ns - c_.slot_min_ns));
    d = c_.slot_min_ns + static_cast<std::int64_t>((span * rng_.next_u32()) >> 32);
  } else {
    // tabledist(dist_delay, dist_jitter, NULL, prng, slot_dist): no correlation state, so a raw
    // draw; `distribution uniform` has no table, i.e. uniform on [delay - jitter, delay + jitter).
    d = tabledist(c_.slot_dist_delay_ns, c_.slot_dist_jitter_ns, rng_.next_u32(), c_.slot_table);
  }
  slot_next_ns_ = now_ns + d;
  slot_packets_left_ = c_.slot_packets;
  slot_bytes_left_ = c_.slot_bytes;
}

std::int64_t Channel::slot_release(std::int64_t due_ns, std::int64_t send_ns, std::size_t bytes) noexcept {
  // The first dequeue that sees this packet at the head of the queue: right after the previous
  // slotted packet left, or at its own send if the link was idle by then. Later wake-ups are the
  // watchdog's, at max(time_to_send, slot start). netem_dequeue() at each wake-up: a slot that
  // started before the packet is due is stale and replaced by one drawn from `now`; the packet
  // leaves once it is due and the slot has started. Three wake-ups at most: after the second,
  // the slot (re)drawn from due_ns or later is not stale, and the third is at its start.
  std::int64_t now = std::max(slot_last_ns_, send_ns);
  for (int wake = 0; wake < 3; ++wake) {
    if (slot_next_ns_ < due_ns) next_slot(now);
    if (due_ns <= now && slot_next_ns_ <= now) break;
    now = std::max(due_ns, slot_next_ns_);
  }
  slot_last_ns_ = now;
  --slot_packets_left_;
  slot_bytes_left_ -= static_cast<std::int64_t>(bytes);
  if (slot_packets_left_ <= 0 || slot_bytes_left_ <= 0) next_slot(now);
  return now;
}

void Channel::track_in_flight(std::int64_t release_ns) noexcept {
  if (c_.limit == 0) return;
  // Capacity was reserved for the largest limit + 2; a push past it only happens after a
  // schedule switch to a smaller limit while the queue is still long.
  in_flight_.push_back(release_ns);
  std::push_heap(in_flight_.begin(), in_flight_.end(), std::greater<>());
}

Decision Channel::on_send(std::int64_t send_ns, std::size_t bytes) noexcept {
  while (next_entry_ < switch_ns_.size() && send_ns >= switch_ns_[next_entry_]) {
    apply(next_entry_, switch_ns_[next_entry_]);
    ++next_entry_;
  }
  ++stats_.sent;
  Decision d;

  // Packets released by now have left the qdisc (its qlen).
  while (!in_flight_.empty() && in_flight_.front() <= send_ns) {
    std::pop_heap(in_flight_.begin(), in_flight_.end(), std::greater<>());
    in_flight_.pop_back();
  }

  int count = 1;
  if (c_.duplicate != 0 && c_.duplicate >= crandom(dup_cor_)) ++count;
  const TraceRow* row = cursor_.active() ? &cursor_.next() : nullptr;
  // With `ecn` the kernel marks CE instead of dropping, but only ECN-capable IP packets; samples
  // here carry no ECN field, so as for a non-ECT packet the loss stands.
  if (loss_event(row)) --count;
  if (count == 0) {
    ++stats_.dropped;
    return d;
  }
  const bool corrupt = c_.corrupt != 0 && c_.corrupt >= crandom(corrupt_cor_);
  if (c_.limit != 0 && in_flight_.size() >= c_.limit) {
    ++stats_.overlimit;
    ++stats_.dropped;
    return d;
  }

  std::int64_t dup_release = 0;
  bool dup_delivered = false, dup_corrupt = false, dup_reordered = false, reordered = false;
  if (count > 1) {
    // The clone re-enters netem from the root before the original is queued: its own loss,
    // corruption and delay draws, no further duplication.
    const TraceRow* row2 = cursor_.active() ? &cursor_.next() : nullptr;
    if (!loss_event(row2)) {
      dup_corrupt = c_.corrupt != 0 && c_.corrupt >= crandom(corrupt_cor_);
      dup_release = schedule_copy(send_ns, bytes, row2, dup_reordered);
      track_in_flight(dup_release);
      dup_delivered = true;
    }
  }
  d.release_ns[0] = schedule_copy(send_ns, bytes, row, reordered);
  d.reordered = reordered || dup_reordered;
  track_in_flight(d.release_ns[0]);
  d.copies = 1;
  d.corrupted_mask = corrupt ? 1 : 0;
  if (dup_delivered) {
    d.release_ns[1] = dup_release;
    d.copies = 2;
    if (dup_corrupt) d.corrupted_mask |= 2;
    ++stats_.duplicated;
  }
  stats_.delivered += d.copies;
  stats_.corrupted += static_cast<std::uint64_t>(corrupt) + static_cast<std::uint64_t>(dup_corrupt && dup_delivered);
  stats_.reordered += static_cast<std::uint64_t>(reordered) + static_cast<std::uint64_t>(dup_reordered);
  return d;
}

}  // namespace teleop::net
