#pragma once
// `teleop view RUN_DIR [--port PORT]` and `teleop run --view [PORT]`: a web page on localhost with
// live plots of a run (master and slave position, tracking error, one-way delay both ways, RTT,
// node states and faults, force where the setup has one, the emulator's statistics when written).
// Data comes from the run directory's CSV logs as the nodes flush them (metrics::CsvTail): the
// viewer shares nothing with the control loops but the page cache, so it cannot slow them; a
// finished run directory is shown the same way (static). HTTP: cpp-httplib (Debian
// libcpp-httplib-dev); plots: dygraphs (Debian libjs-dygraphs, served from
// /usr/share/javascript/dygraphs); data: a JSON endpoint (/api/samples) the page loads first, then
// server-sent events (/events) carrying the new rows.
//
// Endpoints: GET /  (the page), /api/samples?since_master=I&since_slave=J&step=K (rows with index
// > I / J, every K-th, columns named in "columns"), /api/status (states, faults, counts,
// setup traits, netem.json when present), /events (SSE, every 50 ms: new rows every `step`-th).
#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "teleop/runner/view_feed.hpp"

namespace teleop::runner {

class ViewServer {
 public:
  /// `port` 0 = any free port. Reads RUN_DIR/config.yaml when present (units, scale, force).
  /// With `feed`, rows come from DDS (view_feed.hpp) instead of RUN_DIR's logs; RUN_DIR may then
  /// be empty (no config: scale 1, three axes).
  ViewServer(std::string run_dir, int port, std::optional<FeedOptions> feed = std::nullopt);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;
  /// Binds 127.0.0.1 and serves from background threads; throws core::ConfigError (exit 2) when
  /// the port cannot be bound or dygraphs is not installed.
  void start();
  void stop();
  int port() const;
  std::string url() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// `teleop view RUN_DIR [--port PORT]` (logs) or `teleop view --domain N ...` (`feed`: DDS; RUN_DIR
/// optional, for its config.yaml): serves until `stop` (SIGINT/SIGTERM). Returns the exit code.
int run_view(const std::string& run_dir, int port, const std::atomic<bool>& stop,
             std::optional<FeedOptions> feed = std::nullopt);

}  // namespace teleop::runner
