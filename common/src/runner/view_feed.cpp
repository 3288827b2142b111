#include "teleop/runner/view_feed.hpp"

#include <array>
#include <cmath>
#include <map>
#include <mutex>

#include "teleop/core/error.hpp"
#include "teleop/core/messages.hpp"
#include "teleop/core/time.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/setup/experiment.hpp"

namespace teleop::runner {

const std::vector<std::string>& view_columns() {
  static const std::vector<std::string> c = {"t_s", "t_mono_s", "state", "x0", "x1", "x2", "f0", "u0",
                                             "one_way_ms", "rtt_ms", "r_seq"};
  return c;
}

FeedOptions feed_options(int domain, const std::string& profile, std::uint64_t session, const std::string& interface) {
  FeedOptions o;
  o.session = session;
  if (domain < 0) {
    if (session == 0) throw core::ConfigError("teleop view: give RUN_DIR, --domain N or --session ID");
    setup::ExperimentConfig c;
    c.session_id = session;
    o.domain = setup::effective_domain(c);
  } else {
    if (domain > 229) throw core::ConfigError("--domain " + std::to_string(domain) + ": a DDS domain id is 0..229");
    o.domain = static_cast<std::uint32_t>(domain);
  }
  dds::NetConfig n = dds::parse_net_profile(profile);  // throws naming dds.profile
  if (profile == "peers" || profile == "unicast-peers") {
    throw core::ConfigError("--profile peers: the view takes localhost, lan or default (peers need a list: use lan or a "
                            "run's own config via `teleop run --view`)");
  }
  if (!interface.empty() && !n.localhost_only) n.interface = interface;
  o.cyclone_xml = dds::cyclone_config_xml(n);
  return o;
}

// A named namespace, not an anonymous one: DdsFeed::Impl holds these types, and in a unity build
// (this file included into another) GCC rejects a member of an anonymous-namespace type.
namespace feed_detail {
enum Col { kT, kTMono, kState, kX0, kX1, kX2, kF0, kU0, kOneWay, kRtt, kRSeq, kNCols };
constexpr std::int64_t kHoldBackNs = 50'000'000;  // a row waits this long for echoes that fill it
constexpr std::size_t kRing = 4096;               // samples kept per node for the RTT look-up

struct Echo {
  std::uint64_t seq = 0, echo_seq = 0;
  std::int64_t echo_t_mono_ns = 0, echo_hold_ns = 0;
};

struct Pending {
  std::int64_t t_mono_ns, arrived_ns;
  std::vector<double> row;
};

// One node's samples as the view sees them.
struct NodeFeed {
  std::array<Echo, kRing> ring{};
  std::deque<Pending> pending;
  std::uint64_t last_echo = 0;
  void remember(const core::StateMsg& m) {
    ring[m.hdr.seq % kRing] = {m.hdr.seq, m.hdr.echo_seq, m.hdr.echo_t_mono_ns, m.hdr.echo_hold_ns};
  }
  const Echo* find(std::uint64_t seq) const {
    const Echo& e = ring[seq % kRing];
    return e.seq == seq ? &e : nullptr;
  }
  // The row of this node's cycle at t_ns (the newest first; the sample's own row is the last).
  std::vector<double>* row_at(std::int64_t t_ns) {
    for (auto it = pending.rbegin(); it != pending.rend(); ++it) {
      if (it->t_mono_ns == t_ns) return &it->row;
      if (it->t_mono_ns < t_ns) break;
    }
    return nullptr;
  }
};
}  // namespace feed_detail
using namespace feed_detail;

struct DdsFeed::Impl {
  FeedOptions opt;
  dds::Participant pp;
  dds::Topic<teleop_msg_State> topic;
  dds::Topic<teleop_msg_NetemStats> stats_topic;
  dds::Reader<teleop_msg_State> m_reader, s_reader;
  dds::Reader<teleop_msg_NetemStats> stats_reader;
  mutable std::mutex mu;  // netem / sessions (read by the HTTP threads)
  std::vector<teleop_msg_State> raw;
  std::vector<teleop_msg_NetemStats> raw_stats;
  NodeFeed m, s;
  std::uint64_t followed = 0;
  std::int64_t t0_ns = -1;
  struct Seen {
    std::int64_t first_ns = 0;
    std::uint64_t samples = 0;
  };
  std::map<std::uint64_t, Seen> seen;
  nlohmann::json netem = nlohmann::json::object();

  static std::vector<std::string> names(std::uint64_t session, const char* dir) {
    const std::string base = "teleop/" + (session ? std::to_string(session) : std::string("*")) + "/" + dir;
    return {base, base + ".tx"};  // without / with a relay (setup::partitions_for)
  }

  explicit Impl(FeedOptions o)
      : opt(std::move(o)),
        pp(opt.domain, opt.cyclone_xml),
        topic(pp, "teleop_state"),
        stats_topic(pp, "teleop_netem_stats"),
        m_reader(pp, topic, dds::MonitorQos{256}, names(opt.session, "m2s")),
        s_reader(pp, topic, dds::MonitorQos{256}, names(opt.session, "s2m")),
        stats_reader(pp, stats_topic, dds::MonitorQos{16},
                     {"teleop/" + (opt.session ? std::to_string(opt.session) : std::string("*")) + "/control"}),
        followed(opt.session) {
    raw.reserve(512);
  }

  // Follows the newest session (by first sample) unless one was given.
  bool accept_session(std::uint64_t id, std::int64_t now) {
    std::lock_guard<std::mutex> lk(mu);
    auto [it, fresh] = seen.try_emplace(id, Seen{now, 0});
    ++it->second.samples;
    if (opt.session) return id == opt.session;
    if (fresh && (followed == 0 || now >= seen[followed].first_ns)) {
      followed = id;
      m = NodeFeed{};
      s = NodeFeed{};
      t0_ns = -1;
    }
    return id == followed;
  }

  void ingest(const core::StateMsg& x, NodeFeed& own, const NodeFeed& peer, std::int64_t now) {
    if (t0_ns < 0) t0_ns = x.hdr.t_mono_ns;
    std::vector<double> row(kNCols, NAN);
    row[kT] = core::ns_to_s(x.hdr.t_mono_ns - t0_ns);
    row[kTMono] = static_cast<double>(x.hdr.t_mono_ns) * 1e-9;  // as the CSV's t_mono_s
    row[kState] = static_cast<double>(x.node_state);
    for (int i = 0; i < 3; ++i) row[kX0 + i] = x.position[static_cast<std::size_t>(i)];
    row[kF0] = x.force[0];
    row[kRSeq] = static_cast<double>(x.hdr.echo_seq);
    own.remember(x);
    own.pending.push_back({x.hdr.t_mono_ns, now, std::move(row)});
    // A new echo: this node accepted the peer's sample echo_seq in its cycle t_recv.
    if (x.hdr.echo_seq == 0 || x.hdr.echo_seq == own.last_echo || x.hdr.echo_t_mono_ns <= 0) return;
    own.last_echo = x.hdr.echo_seq;
    const std::int64_t t_recv = x.hdr.t_mono_ns - x.hdr.echo_hold_ns;
    std::vector<double>* at = own.row_at(t_recv);
    if (!at) return;  // that cycle's sample never reached the view (or is already out)
    (*at)[kOneWay] = static_cast<double>(t_recv - x.hdr.echo_t_mono_ns) * 1e-6;
    if (const Echo* r = peer.find(x.hdr.echo_seq); r && r->echo_seq > 0 && r->echo_t_mono_ns > 0) {
      (*at)[kRtt] = static_cast<double>(t_recv - r->echo_t_mono_ns - r->echo_hold_ns) * 1e-6;
    }
  }

  static void emit(NodeFeed& f, std::int64_t now, std::vector<std::vector<double>>& out) {
    while (!f.pending.empty() && (now - f.pending.front().arrived_ns >= kHoldBackNs || f.pending.size() > 512)) {
      out.push_back(std::move(f.pending.front().row));
      f.pending.pop_front();
    }
  }

  void poll(std::vector<std::vector<double>>& mo, std::vector<std::vector<double>>& so) {
    const std::int64_t now = core::mono_ns();
    // An RTT looks up the peer's sample that the echo names: both nodes' rings are filled with this
    // batch before any echo is resolved.
    raw.clear();
    const std::size_t n_master = m_reader.take_all(raw);
    s_reader.take_all(raw);
    std::vector<core::StateMsg> xs;
    xs.reserve(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      xs.push_back(dds::from_dds(raw[i]));
      if (!accept_session(xs.back().hdr.session_id, now)) {
        xs.back().hdr.seq = 0;  // not followed
        continue;
      }
      (i < n_master ? m : s).remember(xs.back());  // both rings first: an echo may point into this batch
    }
    for (std::size_t i = 0; i < xs.size(); ++i) {
      if (xs[i].hdr.seq == 0) continue;
      if (i < n_master) ingest(xs[i], m, s, now);
      else ingest(xs[i], s, m, now);
    }
    emit(m, now, mo);
    emit(s, now, so);
    raw_stats.clear();
    stats_reader.take_all(raw_stats);
    std::lock_guard<std::mutex> lk(mu);
    for (const auto& r : raw_stats) {
      const core::NetemStatsMsg st = dds::from_dds(r);
      if (followed && st.session_id != followed) continue;
      netem[st.direction == 0 ? "m2s" : "s2m"] = {
          {"seq", st.seq},
          {"received", st.received},
          {"dropped", st.dropped},
          {"duplicated", st.duplicated},
          {"reordered", st.reordered},
          {"released", st.released},
          {"loss", st.received ? static_cast<double>(st.dropped) / static_cast<double>(st.received) : 0.0},
          {"delay_mean_ms", st.delay_mean_ms},
          {"delay_max_ms", st.delay_max_ms},
          {"t_mono_s", static_cast<double>(st.t_mono_ns) * 1e-9}};
    }
  }
};

DdsFeed::DdsFeed(FeedOptions opt) : impl_(std::make_unique<Impl>(std::move(opt))) {}
DdsFeed::~DdsFeed() = default;

void DdsFeed::poll(std::vector<std::vector<double>>& master, std::vector<std::vector<double>>& slave) {
  impl_->poll(master, slave);
}

nlohmann::json DdsFeed::netem() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->netem;
}

nlohmann::json DdsFeed::sessions() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  nlohmann::json all = nlohmann::json::array();
  for (const auto& [id, s] : impl_->seen) {
    all.push_back({{"session", std::to_string(id)}, {"samples", s.samples}, {"first_seen_mono_s", s.first_ns * 1e-9}});
  }
  return {{"domain", impl_->opt.domain},
          {"followed", impl_->followed ? nlohmann::json(std::to_string(impl_->followed)) : nlohmann::json(nullptr)},
          {"requested", impl_->opt.session ? nlohmann::json(std::to_string(impl_->opt.session)) : nlohmann::json(nullptr)},
          {"seen", all}};
}

std::uint64_t DdsFeed::session() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->followed;
}

std::uint32_t DdsFeed::domain() const { return impl_->opt.domain; }

}  // namespace teleop::runner
