#include "param_key.hpp"
#include "teleop/control/tdpa.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <deque>

using namespace teleop;
using namespace teleop::control;

namespace {

core::Measurement meas(double x, double v) {
  core::Measurement m;
  m.position = core::Vec3(x, 0, 0);
  m.velocity = core::Vec3(v, 0, 0);
  return m;
}

struct Link {
  explicit Link(std::size_t delay) : n(delay) {}
  std::size_t n;
  std::deque<core::RemoteView> q;
  core::RemoteView last;
  void push(const Outgoing& o, std::uint64_t seq) {
    core::RemoteView r;
    r.valid = true;
    r.position = o.position;
    r.velocity = o.velocity;
    r.force = o.force;
    r.energy_J = o.energy_J;
    r.seq = seq;
    q.push_back(r);
  }
  core::RemoteView deliver() {
    if (q.size() > n) {
      last = q.front();
      q.pop_front();
    }
    return last;
  }
};

// A 1-DOF mass with viscous friction, semi-implicit Euler.
struct Mass {
  double m, c, x = 0, v = 0;
  void step(double f, double dt) {
    v += (f - c * v) / m * dt;
    x += v * dt;
  }
};

struct LoopResult {
  double min_obs_J = 1e300;  ///< min over steps and both ports of E_obs
  double dissipated_J = 0;
  double max_abs_x = 0;
};

// Master (0.5 kg) held by an operator spring following a sine; slave (0.5 kg) pushing on a stiff
// wall at 2 cm; position-position PD coupling through 100 ms each way.
LoopResult run_loop(const TdpaParams& p, double seconds) {
  const double dt = 1e-3;
  TdpaController cm(TdpaRole::Master, p), cs(TdpaRole::Slave, p);
  Mass mm{0.5, 0.5}, ms{0.5, 0.5};
  Link m2s(100), s2m(100);
  LoopResult r;
  const int steps = static_cast<int>(seconds / dt);
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const double ref = 0.05 * std::sin(2 * M_PI * 0.5 * t);
    const double f_hand = 200.0 * (ref - mm.x) - 2.0 * mm.v;
    const double f_wall = ms.x > 0.02 ? -5000.0 * (ms.x - 0.02) : 0.0;
    const core::Command um = cm.step(meas(mm.x, mm.v), s2m.deliver(), dt);
    const core::Command us = cs.step(meas(ms.x, ms.v), m2s.deliver(), dt);
    m2s.push(cm.outgoing(meas(mm.x, mm.v)), k + 1);
    s2m.push(cs.outgoing(meas(ms.x, ms.v)), k + 1);
    mm.step(um.effort[0] + f_hand, dt);
    ms.step(us.effort[0] + f_wall, dt);
    if (k > 300) r.min_obs_J = std::min({r.min_obs_J, cm.port().observed_J(), cs.port().observed_J()});
    r.max_abs_x = std::max({r.max_abs_x, std::abs(mm.x), std::abs(ms.x)});
  }
  r.dissipated_J = cm.port().dissipated_J() + cs.port().dissipated_J();
  return r;
}

TdpaParams loop_params(bool pc) {
  TdpaParams p;
  p.kp = core::Vec3::Constant(400.0);
  p.kd = core::Vec3::Constant(20.0);
  p.passivity_controller = pc;
  p.alpha_max = 1e6;
  p.output_limit = 1e6;
  return p;
}

}  // namespace

TEST(Tdpa, ParamsValidatedNamingTheKey) {
  auto with = [](auto f) {
    TdpaParams p;
    f(p);
    return key_of([&] { TdpaController c(TdpaRole::Slave, p); });
  };
  EXPECT_EQ(with([](TdpaParams& p) { p.kp[0] = -1.0; }), "kp");
  EXPECT_EQ(with([](TdpaParams& p) { p.kd[1] = NAN; }), "kd");
  EXPECT_EQ(with([](TdpaParams& p) { p.force_gain = -1.0; }), "force_gain");
  EXPECT_EQ(with([](TdpaParams& p) { p.alpha_max = 0.0; }), "alpha_max");
  EXPECT_EQ(with([](TdpaParams& p) { p.output_limit = 0.0; }), "output_limit");
  EXPECT_EQ(with([](TdpaParams& p) { p.torque_per_effort = -2.0; }), "torque_per_effort");
  EXPECT_EQ(with([](TdpaParams&) {}), "<no throw>");
}

TEST(Tdpa, PortBooksEnergyBySignAndThePcDissipatesTheExcess) {
  const double dt = 1e-3;
  TdpaPort off(1e6, false, 2.0);
  // Network delivers 2 * (3 * 1) W for 1 ms with nothing received: E_out = 6 mJ, E_obs = −6 mJ.
  core::Vec3 t = off.step(core::Vec3(3, 0, 0), core::Vec3(1, 0, 0), 0.0, dt, 1e9);
  EXPECT_DOUBLE_EQ(t[0], 3.0);
  EXPECT_NEAR(off.energy_out_J(), 6e-3, 1e-15);
  EXPECT_NEAR(off.observed_J(), -6e-3, 1e-15);
  // Absorbing (effort against the motion) books E_in.
  (void)off.step(core::Vec3(-1, 0, 0), core::Vec3(1, 0, 0), 0.0, dt, 1e9);
  EXPECT_NEAR(off.energy_in_J(), 2e-3, 1e-15);

  TdpaPort on(1e6, true, 2.0);
  // 4 mJ available from the peer: the PC lets 4 of the 6 mJ out and dissipates 2.
  t = on.step(core::Vec3(3, 0, 0), core::Vec3(1, 0, 0), 4e-3, dt, 1e9);
  EXPECT_NEAR(on.energy_out_J(), 4e-3, 1e-12);
  EXPECT_NEAR(on.observed_J(), 0.0, 1e-12);
  EXPECT_NEAR(on.dissipated_J(), 2e-3, 1e-12);
  EXPECT_NEAR(t[0], 2.0, 1e-9);  // τ' = τ − α ẋ, α = 2e-3 / (2 * 1 * 1e-3) = 1
}

// With 100 ms each way, the uncompensated PD position-position coupling generates energy (the
// observed energy of a port goes negative by far more than rounding); with the PC on, E_obs never
// goes below zero (tolerance 1 µJ) at either port and the PC reports the energy it dissipated.
TEST(Tdpa, ObservedEnergyStaysNonNegativeWhereTheUncompensatedCouplingGoesNegative) {
  const LoopResult off = run_loop(loop_params(false), 20.0);
  const LoopResult on = run_loop(loop_params(true), 20.0);
  std::printf("uncompensated: min E_obs %.4g J, max |x| %.3g m; TDPA: min E_obs %.3g J, dissipated %.4g J, max |x| %.3g m\n",
              off.min_obs_J, off.max_abs_x, on.min_obs_J, on.dissipated_J, on.max_abs_x);
  EXPECT_LT(off.min_obs_J, -0.01) << "the delayed coupling must be active here, or the test proves nothing";
  EXPECT_GE(on.min_obs_J, -1e-6);
  EXPECT_GT(on.dissipated_J, 0.0);
  EXPECT_EQ(run_loop(loop_params(false), 20.0).dissipated_J, 0.0);
  EXPECT_LT(on.max_abs_x, 0.2) << "bounded";
}

TEST(Tdpa, PositionForceMasterReflectsTheSlaveEffort) {
  TdpaParams p;
  p.coupling = TdpaCoupling::PositionForce;
  p.force_gain = 0.5;
  p.passivity_controller = false;
  TdpaController m(TdpaRole::Master, p);
  core::RemoteView r;
  r.valid = true;
  r.force = core::Vec3(2.0, -1.0, 0.0);
  const core::Command c = m.step(meas(0.0, 0.0), r, 1e-3);
  EXPECT_DOUBLE_EQ(c.effort[0], -1.0);
  EXPECT_DOUBLE_EQ(c.effort[1], 0.5);
}
