#include "teleop/emulator/link.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <array>
#include <atomic>
#include <chrono>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "teleop/core/stats.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/csv_logger.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/realtime.hpp"
#include "teleop/core/time.hpp"
#include "teleop/net/channel.hpp"
#include "teleop/net/delay_line.hpp"
#include "teleop/net/packet_socket.hpp"
#include "teleop/core/rng.hpp"
#include "teleop/setup/experiment.hpp"

namespace teleop::emulator {
namespace {

constexpr std::size_t kMaxSamples = 2'000'000;  // per statistic; beyond it the percentiles use the first ones
constexpr int kMaxBurst = 256;                  // frames read per pass, so that releases are not starved

enum class Fate { Lost = 0, Delivered = 1, Duplicate = 2, Reordered = 3, EmulatorDrop = 4 };

class Forwarder {
 public:
  Forwarder(const char* name, net::PacketSocket& in, net::PacketSocket& out, net::Schedule sched, std::uint64_t seed,
            std::int64_t epoch, const LinkOptions& opt)
      : name_(name),
        in_(in),
        out_(out),
        channel_(std::move(sched), seed, epoch),
        trace_(opt.out_dir + "/link_" + name + ".csv", {"frame", "t_recv_s", "t_release_s", "fate", "bytes", "ethertype"},
               1 << 16, static_cast<int>(opt.flush_ms)),
        epoch_(epoch),
        max_held_(opt.max_held_frames),
        // [virtio_net_hdr][frame]; a GSO super-frame (segmented by the kernel on the way out) can
        // reach 64 KiB. Anything longer is counted, not forwarded.
        frame_cap_(net::PacketSocket::kHeaderBytes + 65535 + 18),
        spin_ns_(static_cast<std::int64_t>(opt.spin_us * 1e3)) {
    line_.reserve(std::min<std::size_t>(max_held_, 1 << 14));
    delay_ms_.reserve(1 << 16);
    late_us_.reserve(1 << 16);
    rx_.resize(frame_cap_ + 1);  // one byte more: a frame that fills it is too big
  }

  // Until stop, end_ns, or a failure of either direction (`halt`, set by whichever fails).
  void run(const std::atomic<bool>& stop, std::atomic<bool>& halt, std::int64_t end_ns) {
    run_loop(stop, halt, end_ns);
    if (failed_) halt.store(true);
  }

  void run_loop(const std::atomic<bool>& stop, const std::atomic<bool>& halt, std::int64_t end_ns) {
    while (!stop.load(std::memory_order_relaxed) && !halt.load(std::memory_order_relaxed)) {
      std::int64_t now = core::mono_ns();
      if (now >= end_ns) break;
      const std::int64_t next = line_.next_release_ns();
      if (next - now > spin_ns_) {
        // Sleep until input, spin_ns before the next release, or 20 ms (to see `stop`).
        const std::int64_t wake = std::min({next - spin_ns_, now + 20'000'000, end_ns});
        const std::int64_t d = std::max<std::int64_t>(0, wake - now);
        timespec ts{static_cast<time_t>(d / 1'000'000'000), static_cast<long>(d % 1'000'000'000)};
        pollfd p{in_.fd(), POLLIN, 0};
        const int r = ::ppoll(&p, 1, &ts, nullptr);
        if (r < 0 && errno != EINTR) {
          failed_ = true;
          spdlog::error("link {}: poll on {} failed: {}", name_, in_.name(), std::strerror(errno));
          break;
        }
      } else if (next > now) {
        // Close to a release: look at the socket without sleeping, then spin to the release.
        if (!read_burst()) break;
        while (core::mono_ns() < next) core::cpu_relax();
      }
      if (!read_burst()) break;
      release_due(core::mono_ns());
      publish_live();
    }
  }

  // The counters for netem_live.json, copied where the main thread can read them (relaxed stores:
  // a few per pass, nothing waits).
  void publish_live() noexcept {
    const auto& st = channel_.stats();
    live_[0].store(st.sent, std::memory_order_relaxed);
    live_[1].store(st.dropped, std::memory_order_relaxed);
    live_[2].store(st.duplicated, std::memory_order_relaxed);
    live_[3].store(st.reordered, std::memory_order_relaxed);
    live_[4].store(released_, std::memory_order_relaxed);
    live_[5].store(overflow_ + too_big_ + send_busy_ + send_errors_, std::memory_order_relaxed);
  }
  nlohmann::json live() const {
    auto v = [&](int i) { return live_[i].load(std::memory_order_relaxed); };
    return {{"received", v(0)}, {"dropped", v(1)}, {"duplicated", v(2)}, {"reordered", v(3)},
            {"released", v(4)}, {"emulator_drops", v(5)},
            {"loss", v(0) ? static_cast<double>(v(1)) / static_cast<double>(v(0)) : 0.0}};
  }

  // Busy-poll mode: one pass without sleeping. false: stop (failure).
  bool poll_once() {
    if (!read_burst()) return false;
    release_due(core::mono_ns());
    publish_live();
    return true;
  }

  nlohmann::json summary() const {
    const auto& st = channel_.stats();
    return {{"mode", "link"},
            {"interface_in", in_.name()},
            {"interface_out", out_.name()},
            {"received", st.sent},
            {"dropped", st.dropped},
            {"duplicated", st.duplicated},
            {"reordered", st.reordered},
            {"released", released_},
            {"held_at_exit", line_.size()},
            {"overflow", overflow_},
            {"too_big", too_big_},
            {"send_busy", send_busy_},
            {"send_errors", send_errors_},
            {"bytes_in", bytes_in_},
            {"delay_ms", core::to_json(core::percentile_summary(delay_ms_))},
            {"release_late_us", core::to_json(core::percentile_summary(late_us_))},
            {"netem", channel_.active_spec().to_string()}};
  }

  void close_trace() { trace_.close(); }
  bool failed() const noexcept { return failed_; }

 private:
  struct Held {
    std::uint32_t buf = 0;
    std::uint64_t frame = 0;
    std::int64_t release_ns = 0;
  };

  std::uint32_t take_buffer() {
    if (!free_.empty()) {
      const std::uint32_t i = free_.back();
      free_.pop_back();
      return i;
    }
    if (bufs_.size() >= max_held_) return UINT32_MAX;
    bufs_.emplace_back();
    bufs_.back().reserve(2048);  // grows to the largest frame it carries, then is reused
    return static_cast<std::uint32_t>(bufs_.size() - 1);
  }

  // Reads what is waiting (at most kMaxBurst frames). false: the interface failed.
  bool read_burst() {
    for (int k = 0; k < kMaxBurst; ++k) {
      const net::RecvResult r = in_.recv(rx_);
      if (r.status == net::IoStatus::WouldBlock) return true;
      const std::int64_t now = core::mono_ns();
      const double t_recv = core::ns_to_s(now - epoch_);
      ++frames_;
      if (r.status == net::IoStatus::Down || r.status == net::IoStatus::Error) {
        spdlog::error("link {}: reading {} failed: {}", name_, in_.name(), std::strerror(in_.errno_value()));
        failed_ = true;
        return false;
      }
      if (r.status == net::IoStatus::TooBig || r.length > frame_cap_) {
        ++too_big_;
        trace_.log({static_cast<double>(frames_), t_recv, NAN, static_cast<double>(Fate::EmulatorDrop),
                    static_cast<double>(r.length), 0.0});
        continue;
      }
      if (r.length < net::PacketSocket::kHeaderBytes) continue;  // cannot happen with PACKET_VNET_HDR
      const std::size_t eth_bytes = r.length - net::PacketSocket::kHeaderBytes;
      bytes_in_ += eth_bytes;
      const std::span<const std::uint8_t> frame(rx_.data(), r.length);
      const double et = static_cast<double>(net::ethertype_of(frame.subspan(net::PacketSocket::kHeaderBytes)));
      // Wire bytes as netem's rate sees them: the frame (the Ethernet FCS/preamble are `rate`
      // overhead words, as under tc).
      const net::Decision d = channel_.on_send(now, eth_bytes);
      if (d.lost()) {
        trace_.log({static_cast<double>(frames_), t_recv, NAN, static_cast<double>(Fate::Lost),
                    static_cast<double>(eth_bytes), et});
        continue;
      }
      const auto rel = d.releases();
      for (std::size_t c = 0; c < rel.size(); ++c) {
        const std::uint32_t b = take_buffer();
        if (b == UINT32_MAX) {
          ++overflow_;
          trace_.log({static_cast<double>(frames_), t_recv, NAN, static_cast<double>(Fate::EmulatorDrop),
                      static_cast<double>(eth_bytes), et});
          continue;
        }
        bufs_[b].assign(frame.begin(), frame.end());
        line_.push(rel[c], Held{b, frames_, rel[c]});
        if (delay_ms_.size() < kMaxSamples) delay_ms_.push_back(static_cast<double>(rel[c] - now) * 1e-6);
        const Fate f = c == 1 ? Fate::Duplicate : (d.reordered ? Fate::Reordered : Fate::Delivered);
        trace_.log({static_cast<double>(frames_), t_recv, core::ns_to_s(rel[c] - epoch_), static_cast<double>(f),
                    static_cast<double>(eth_bytes), et});
      }
      // A copy due now (delay 0) goes out before the next frame is read: no extra pass.
      release_due(core::mono_ns());
    }
    return true;
  }

  void release_due(std::int64_t now) {
    Held h;
    while (line_.pop_due(now, h)) {
      const std::int64_t t = core::mono_ns();
      const net::IoStatus s = out_.send(bufs_[h.buf]);
      if (s == net::IoStatus::Ok) {
        ++released_;
        if (late_us_.size() < kMaxSamples) late_us_.push_back(static_cast<double>(t - h.release_ns) * 1e-3);
      } else if (s == net::IoStatus::WouldBlock) {
        ++send_busy_;  // the device queue is full: the frame is lost, as on a real link
      } else if (s == net::IoStatus::TooBig) {
        ++too_big_;
      } else {
        ++send_errors_;
        if (send_errors_ == 1 || send_errors_ % 1000 == 0) {
          spdlog::warn("link {}: sending on {} failed ({} so far): {}", name_, out_.name(), send_errors_,
                       std::strerror(out_.errno_value()));
        }
      }
      free_.push_back(h.buf);
    }
  }

  const char* name_;
  net::PacketSocket& in_;
  net::PacketSocket& out_;
  net::Channel channel_;
  core::CsvLogger trace_;
  net::DelayLine<Held> line_;
  std::vector<std::vector<std::uint8_t>> bufs_;
  std::vector<std::uint32_t> free_;
  std::vector<std::uint8_t> rx_;
  std::vector<double> delay_ms_, late_us_;
  std::int64_t epoch_;
  std::size_t max_held_, frame_cap_;
  std::int64_t spin_ns_;
  std::uint64_t frames_ = 0, released_ = 0, overflow_ = 0, too_big_ = 0, send_busy_ = 0, send_errors_ = 0,
                bytes_in_ = 0;
  bool failed_ = false;
  std::array<std::atomic<std::uint64_t>, 6> live_{};
};

// The netem words of a schedule, for the start-up line.
std::string schedule_words(const net::Schedule& sc) {
  std::string w;
  for (const auto& e : sc.entries) w += (w.empty() ? "" : " | ") + fmt::format("t={}s: {}", e.t_s, e.spec.to_string());
  return w;
}

// netem_live.json: the counters so far (the web view shows them; link mode has no DDS participant
// for the relay's teleop_netem_stats topic).
void write_live(const Forwarder& m2s, const Forwarder& s2m, const std::string& out_dir, std::int64_t epoch) {
  nlohmann::json lj{{"mode", "link"}, {"t_s", core::ns_to_s(core::mono_ns() - epoch)}, {"m2s", m2s.live()}, {"s2m", s2m.live()}};
  core::write_file_atomic(out_dir + "/netem_live.json", lj.dump() + "\n");
}

// Forwards both directions until `stop` or `end`: one thread each, or (busy_poll) one thread for
// both, never sleeping, at SCHED_OTHER: the nodes' SCHED_FIFO threads preempt it the moment they
// wake, so it only takes otherwise idle CPU time. Meanwhile this thread writes netem_live.json
// every 0.5 s.
void forward_frames(Forwarder& m2s, Forwarder& s2m, const LinkOptions& opt, std::int64_t end, std::int64_t epoch,
                    std::atomic<bool>& stop) {
  std::atomic<bool> halt{false};
  std::atomic<int> forwarding{opt.busy_poll ? 1 : 2};
  std::vector<std::thread> ts;
  if (opt.busy_poll) {
    ts.emplace_back([&] {
      sched_param sp{};
      (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
      while (!stop.load(std::memory_order_relaxed) && core::mono_ns() < end) {
        if (!m2s.poll_once() || !s2m.poll_once()) break;
        core::cpu_relax();
      }
      --forwarding;
    });
  } else {
    ts.emplace_back([&] {
      m2s.run(stop, halt, end);
      --forwarding;
    });
    ts.emplace_back([&] {
      s2m.run(stop, halt, end);
      --forwarding;
    });
  }
  for (int k = 0; forwarding.load() > 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (k % 10 == 9) write_live(m2s, s2m, opt.out_dir, epoch);
  }
  for (auto& t : ts) t.join();
  write_live(m2s, s2m, opt.out_dir, epoch);
}

}  // namespace

int run_link(const LinkOptions& opt, std::atomic<bool>& stop) {
  core::require_range("spin_us", opt.spin_us, 0.0, 1000.0);
  core::require_range("duration_s", opt.duration_s, 0.0, 1e7);
  core::require_range("max_held_frames", static_cast<double>(opt.max_held_frames), 1.0, 1e7);
  if (opt.if_master == opt.if_slave) {
    throw core::ConfigError("link: the master side and the slave side are the same interface '" + opt.if_master +
                            "' (give two interfaces: --link MASTER_IF,SLAVE_IF)");
  }
  net::Channel::validate(opt.m2s);
  net::Channel::validate(opt.s2m);
  net::PacketSocket a(opt.if_master), b(opt.if_slave);
  // Only once everything is known to be valid: a refused start leaves no directory behind.
  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) throw core::ConfigError("--out " + opt.out_dir + ": cannot create directory: " + ec.message());

  core::RealtimeOptions rto;
  rto.priority = opt.priority;
  const core::RealtimeReport rt = core::apply_realtime(rto);  // the forwarding threads inherit it
  if (!rt.warning.empty()) spdlog::warn("netem link: {}", rt.warning);
  const core::CpuLatencyRequest cpu_latency(opt.cpu_latency_us);  // held until the emulator returns
  if (!cpu_latency.warning().empty()) spdlog::warn("netem link: {}", cpu_latency.warning());

  const std::int64_t epoch = core::mono_ns();
  const std::int64_t end = opt.duration_s > 0 ? epoch + core::s_to_ns(opt.duration_s) : core::kNeverNs;
  Forwarder m2s("m2s", a, b, opt.m2s, opt.seed_m2s, epoch, opt);
  Forwarder s2m("s2m", b, a, opt.s2m, opt.seed_s2m, epoch, opt);
  spdlog::info("netem link: {} -> {} [{}], {} -> {} [{}]{}", a.name(), b.name(), schedule_words(opt.m2s), b.name(),
               a.name(), schedule_words(opt.s2m),
               opt.duration_s > 0 ? fmt::format(", for {} s", opt.duration_s) : std::string(", until SIGINT/SIGTERM"));
  forward_frames(m2s, s2m, opt, end, epoch, stop);
  m2s.close_trace();
  s2m.close_trace();
  nlohmann::json nj;
  nj["mode"] = "link";
  nj["m2s"] = m2s.summary();
  nj["s2m"] = s2m.summary();
  nj["policy"] = rt.policy_string();
  nj["spin_us"] = opt.spin_us;
  nj["busy_poll"] = opt.busy_poll;
  nj["anchor"] = "arrival";
  core::write_file_atomic(opt.out_dir + "/netem.json", nj.dump(2) + "\n");
  return m2s.failed() || s2m.failed() ? 1 : 0;
}

LinkOptions make_link_options(const LinkRequest& req) {
  const auto comma = req.link.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 == req.link.size()) {
    throw core::ConfigError("--link: '" + req.link + "' must be MASTER_SIDE_IF,SLAVE_SIDE_IF (two interface names)");
  }
  LinkOptions opt;
  opt.m2s = opt.s2m = net::parse_schedule({{0.0, ""}});  // no network section: a plain wire
  opt.if_master = req.link.substr(0, comma);
  opt.if_slave = req.link.substr(comma + 1);
  if (!req.config.empty()) {
    std::vector<std::string> all = req.sets;
    for (auto& o : setup::netem_overrides(req.m2s_words, req.s2m_words)) all.push_back(std::move(o));
    const auto cfg = setup::load_experiment(req.config, all);
    if (cfg.network.enabled) {
      opt.m2s = cfg.network.m2s;
      opt.s2m = cfg.network.s2m;
    }
    opt.seed_m2s = setup::channel_seed(cfg, true);
    opt.seed_s2m = setup::channel_seed(cfg, false);
    opt.flush_ms = cfg.log_flush_ms;
  } else {
    if (!req.sets.empty()) {
      throw core::ConfigError("--set: needs --config (in link mode without a config, give --netem-m2s/--netem-s2m)");
    }
    auto parse = [](const char* flag, const std::string& words) {
      try {
        const auto sched = net::parse_schedule({{0.0, words}});
        net::Channel::validate(sched);
        return sched;
      } catch (const core::ConfigError& e) {
        throw core::ConfigError(std::string(flag) + ": " + e.what());
      }
    };
    opt.m2s = parse("--netem-m2s", req.m2s_words);
    opt.s2m = parse("--netem-s2m", req.s2m_words);
  }
  if (req.seed) {
    std::uint64_t state = *req.seed;  // one stream: the two directions draw different seeds
    opt.seed_m2s = core::splitmix64(state);
    opt.seed_s2m = core::splitmix64(state);
  }
  return opt;
}

}  // namespace teleop::emulator
