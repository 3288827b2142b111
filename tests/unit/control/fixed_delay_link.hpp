#pragma once
// A test double for the transport between two controllers: a fixed delay of n cycles (what is
// pushed now is delivered n pushes later), holding the last delivered sample between deliveries as
// the node's remote view does; a delivery can be dropped (the view keeps the previous sample).
#include <cstddef>
#include <cstdint>
#include <deque>

#include "teleop/control/controller.hpp"
#include "teleop/core/types.hpp"

namespace teleop::control::testing {

struct FixedDelayLink {
  explicit FixedDelayLink(std::size_t delay) : n(delay) {}
  std::size_t n;
  std::deque<core::RemoteView> q;
  core::RemoteView last;  // held between deliveries, like the node's remote view
  void push(const Outgoing& o, std::uint64_t seq) {
    core::RemoteView r;
    r.valid = true;
    r.position = o.position;
    r.velocity = o.velocity;
    r.force = o.force;
    r.wave = o.wave;
    r.energy_J = o.energy_J;
    r.seq = seq;
    q.push_back(r);
  }
  core::RemoteView deliver(bool drop = false) {
    if (q.size() > n) {
      const core::RemoteView r = q.front();
      q.pop_front();
      if (!drop) last = r;
    }
    return last;
  }
  // Wave energy of the samples sent and not yet delivered (dt/2 Σ w²).
  double in_flight(double dt) const {
    double e = 0;
    for (const auto& r : q) e += 0.5 * dt * r.wave.squaredNorm();
    return e;
  }
};

}  // namespace teleop::control::testing
