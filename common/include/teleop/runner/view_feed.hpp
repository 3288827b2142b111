#pragma once
// The live view's DDS feed (`teleop view --domain N`, `teleop run --view`): a separate DDS
// participant with monitoring readers (best-effort, keep-last, no deadline, no acknowledgements:
// dds::MonitorQos) on the nodes' own `teleop_state` writes — partition `teleop/<session>/m2s` or
// `.../m2s.tx` for the master, `s2m` / `s2m.tx` for the slave (setup::partitions_for) — and on the
// relay's `teleop_netem_stats` (partition `teleop/<session>/control`, 10 Hz).
//
// Which run: `session` when given; otherwise the readers use the wildcard `teleop/*/...` and the
// feed follows the newest session seen on the domain (the one whose first sample came last; the
// others are listed in sessions()). Each run picks its domain from its session id unless
// dds.domain_id is set (setup::effective_domain), so `--session ID` alone also names the domain.
//
// Every State sample becomes one row in the view's columns (view_columns(), as the CSV mode):
// position, force and state straight from the sample; the receiver's one-way delay and RTT are
// reconstructed from the echo fields exactly as the receiving node computes them (node.cpp):
//   one_way(receiver) = t_recv - remote.t_mono        with t_recv = t_pub - echo_hold
//   rtt(receiver)     = t_recv - remote.echo_t_mono - remote.echo_hold
// (same-host clocks), put in the row of the receiver's cycle t_recv, where its CSV has them. A
// row is emitted 50 ms after its sample arrived, so that a later sample's echo can still fill it.
#include <cstdint>
#include <deque>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace teleop::runner {

/// Columns of the view's rows, CSV and DDS modes alike; the slave's rows get "err" appended.
const std::vector<std::string>& view_columns();

struct FeedOptions {
  std::uint32_t domain = 0;
  std::string cyclone_xml;    ///< the participant's Cyclone XML (a dds.profile's)
  std::uint64_t session = 0;  ///< 0 = follow the newest session seen
};

/// `teleop view --domain N --profile P --session ID`: domain -1 = the session's own domain
/// (setup::effective_domain; needs a session); profile one of dds::parse_net_profile's names
/// (localhost, lan, default; `interface` pins a NIC). Throws core::ConfigError naming the flag.
FeedOptions feed_options(int domain, const std::string& profile, std::uint64_t session, const std::string& interface = "");

class DdsFeed {
 public:
  /// Creates the participant and the readers; throws std::runtime_error on a DDS failure.
  explicit DdsFeed(FeedOptions opt);
  ~DdsFeed();
  DdsFeed(const DdsFeed&) = delete;
  DdsFeed& operator=(const DdsFeed&) = delete;
  /// Appends the rows that are complete (never blocks). Rows of a node are in publication order.
  void poll(std::vector<std::vector<double>>& master, std::vector<std::vector<double>>& slave);
  /// The latest emulator statistics, {"m2s": {...}, "s2m": {...}} (empty object when no relay).
  nlohmann::json netem() const;
  /// Sessions seen on the domain (id, samples, first seen), and the one followed.
  nlohmann::json sessions() const;
  std::uint64_t session() const;
  std::uint32_t domain() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace teleop::runner
