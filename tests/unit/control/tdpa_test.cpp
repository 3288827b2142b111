#include "param_key.hpp"
#include "fixed_delay_link.hpp"
#include "teleop/control/tdpa.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <deque>

#include "teleop/core/rng.hpp"
#include "teleop/plant/contact.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/phantom.hpp"

using namespace teleop;
using namespace teleop::control;

namespace tdpa_test {  // this file's helpers: unity builds batch test files

namespace {

core::Measurement meas(double x, double v) {
  core::Measurement m;
  m.position = core::Vec3(x, 0, 0);
  m.velocity = core::Vec3(v, 0, 0);
  return m;
}

using Link = teleop::control::testing::FixedDelayLink;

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

// ---------------------------------------------------------------- random channel cases
namespace {

// A channel with a base delay, per-sample jitter and loss, delivering the last sample to arrive.
struct JitterLink {
  struct InFlight {
    core::RemoteView v;
    long arrive;
  };
  long base = 0, jitter = 0;
  double loss = 0.0;
  std::deque<InFlight> q;
  core::RemoteView last;
  void push(const Outgoing& o, std::uint64_t seq, long now, core::Rng& rng) {
    if (rng.next_unit() < loss) return;
    core::RemoteView r;
    r.valid = true;
    r.position = o.position;
    r.velocity = o.velocity;
    r.force = o.force;
    r.energy_J = o.energy_J;
    r.seq = seq;
    q.push_back({r, now + base + (jitter > 0 ? static_cast<long>(rng.next_unit() * static_cast<double>(jitter + 1)) : 0)});
  }
  core::RemoteView deliver(long now) {
    for (auto it = q.begin(); it != q.end();) {
      if (it->arrive <= now) {
        last = it->v;  // arrival order, not sequence order: jitter reorders
        it = q.erase(it);
      } else {
        ++it;
      }
    }
    return last;
  }
};

struct Mass3 {
  double m, c;
  core::Vec3 x = core::Vec3::Zero(), v = core::Vec3::Zero();
  void step(const core::Vec3& f, double dt) {
    v += (f - c * v) / m * dt;
    x += v * dt;
  }
};

struct CaseResult {
  double min_obs_J = 1e300;      ///< min over steps and ports of E_obs
  double min_channel_J = 1e300;  ///< min of E_in,m + E_in,s − E_out,m − E_out,s
  double scale_J = 0;            ///< energy scale of the case (max E_in)
};

CaseResult random_case(std::uint64_t seed, bool pc) {
  core::Rng rng(seed);
  auto U = [&](double a, double b) { return a + (b - a) * rng.next_unit(); };
  const double dt = 1e-3;
  TdpaParams p;
  p.kp = core::Vec3(U(10, 3000), U(10, 3000), U(10, 3000));
  p.kd = core::Vec3(U(0, 60), U(0, 60), U(0, 60));
  p.alpha_max = U(0.5, 500);  // often too small: the backstop must hold
  p.output_limit = U(0.5, 50);
  p.passivity_controller = pc;
  TdpaController cm(TdpaRole::Master, p), cs(TdpaRole::Slave, p);
  Mass3 mm{U(0.05, 2), U(0, 2)}, ms{U(0.05, 2), U(0, 2)};
  JitterLink m2s, s2m;
  m2s.base = static_cast<long>(U(0, 300));
  s2m.base = static_cast<long>(U(0, 300));
  m2s.jitter = static_cast<long>(U(0, 40));
  s2m.jitter = static_cast<long>(U(0, 40));
  m2s.loss = s2m.loss = 0.1;
  const double k_op = U(10, 1000), f_op = U(0.2, 3), amp = U(0.005, 0.1);
  const double k_wall = U(0, 2e4), wall = U(0.0, 0.05);
  CaseResult r;
  for (long k = 0; k < 1500; ++k) {
    const double t = static_cast<double>(k) * dt;
    const core::Measurement lm = [&] {
      core::Measurement m;
      m.position = mm.x;
      m.velocity = mm.v;
      return m;
    }();
    core::Measurement ls;
    ls.position = ms.x;
    ls.velocity = ms.v;
    const core::Command um = cm.step(lm, s2m.deliver(k), dt);
    const core::Command us = cs.step(ls, m2s.deliver(k), dt);
    m2s.push(cm.outgoing(lm), static_cast<std::uint64_t>(k + 1), k, rng);
    s2m.push(cs.outgoing(ls), static_cast<std::uint64_t>(k + 1), k, rng);
    const core::Vec3 ref = amp * core::Vec3(std::sin(2 * M_PI * f_op * t), std::cos(2 * M_PI * 0.7 * f_op * t), 0.3);
    core::Vec3 f_wall = core::Vec3::Zero();
    for (int i = 0; i < 3; ++i) f_wall(i) = ms.x(i) > wall ? -k_wall * (ms.x(i) - wall) : 0.0;
    mm.step(um.effort + k_op * (ref - mm.x), dt);
    ms.step(us.effort + f_wall, dt);
    r.min_obs_J = std::min({r.min_obs_J, cm.port().observed_J(), cs.port().observed_J()});
    const double ch = cm.port().energy_in_J() + cs.port().energy_in_J() - cm.port().energy_out_J() -
                      cs.port().energy_out_J();
    r.min_channel_J = std::min(r.min_channel_J, ch);
    r.scale_J = std::max({r.scale_J, cm.port().energy_in_J(), cs.port().energy_in_J()});
  }
  return r;
}

}  // namespace

// 10⁴ random cases: delays 0–300 ms each way, jitter up to 40 ms (reordering), 10 % loss, random
// gains, masses, damper and effort limits (often too small for the damper alone), operator and wall.
TEST(Tdpa, ObservedEnergyNeverNegativeUnderDelayJitterAndLossOverRandomCases) {
  int negative_off = 0;
  double worst_obs = 1e300, worst_ch = 1e300;
  const int cases = 10000;
  for (int c = 0; c < cases; ++c) {
    const CaseResult on = random_case(1000 + static_cast<std::uint64_t>(c), true);
    const double tol = 1e-12 * (1.0 + on.scale_J);
    worst_obs = std::min(worst_obs, on.min_obs_J / (1.0 + on.scale_J));
    worst_ch = std::min(worst_ch, on.min_channel_J / (1.0 + on.scale_J));
    ASSERT_GE(on.min_obs_J, -tol) << "case " << c;
    ASSERT_GE(on.min_channel_J, -2 * tol) << "case " << c;
    if (c < 1000) {  // the same cases without the PC: the observer must see something to correct
      const CaseResult off = random_case(1000 + static_cast<std::uint64_t>(c), false);
      if (off.min_obs_J < -1e-6) ++negative_off;
    }
  }
  std::printf("[tdpa] %d random cases with the PC: worst E_obs %.3g, worst channel energy %.3g (relative to 1 J + "
              "the case's E_in); without the PC %d of the first 1000 cases go below -1 uJ\n",
              cases, worst_obs, worst_ch, negative_off);
  EXPECT_GT(negative_off, 100);
}

TEST(Tdpa, BackstopHoldsWhereTheDamperIsClamped) {
  // alpha_max tiny: the damper alone cannot stop the output; the backstop scales it to what is allowed.
  TdpaPort port(1e-3, true, 1.0);
  const core::Vec3 t = port.step(core::Vec3(3, -2, 1), core::Vec3(1, -1, 1), 1e-3, 1e-3, 1e9);
  EXPECT_NEAR(port.energy_out_J(), 1e-3, 1e-15);
  EXPECT_NEAR(port.observed_J(), 0.0, 1e-15);
  EXPECT_LT(port.beta(), 1.0);
  EXPECT_GT(t.dot(core::Vec3(1, -1, 1)), 0.0);
}

// ---------------------------------------------------------------- MMS: PHANToM master, piezo slave

namespace {

struct MmsResult {
  int breaks = 0;             ///< contact -> free transitions during the hold 3.5–6 s
  double max_pen_m = 0;       ///< max indentation
  double hold_um_N = 0, hold_fe_N = 0;  ///< means 4–5 s: master's rendered force, contact force
  double min_obs_J = 1e300;   ///< min E_obs over both ports
  double channel_J = 0;       ///< E_in,m + E_in,s − E_out,m − E_out,s at the end
  double dissipated_J = 0;
  double rms_m = 0;           ///< slave vs master/a_x (x), after 2 s
  bool diverged = false;
};

enum class MmsScheme { Tdpa, Passivity };

MmsResult run_mms(MmsScheme scheme, int delay, bool contact) {
  const double dt = 1e-3, a_x = 1.2e3;
  plant::PhantomParams mpar = plant::PhantomParams::omni();
  mpar.mass_kg += 0.3;  // the operator's hand (passivity_test)
  plant::PhantomPlant master(mpar);
  MmsTdpaSlaveParams sp;
  sp.tdpa = mms_tdpa_params(TdpaRole::Slave);
  plant::MmsPlant slave(sp.model);
  TdpaController tm(TdpaRole::Master, mms_tdpa_params(TdpaRole::Master));
  MmsTdpaSlave ts(sp);
  PassivityMaster pm(PassivityMasterParams{});
  PassivitySlave ps(PassivitySlaveParams{});
  Controller& cm = scheme == MmsScheme::Tdpa ? static_cast<Controller&>(tm) : pm;
  Controller& cs = scheme == MmsScheme::Tdpa ? static_cast<Controller&>(ts) : ps;
  plant::ContactSurface env(plant::ContactParams{});
  Link m2s(static_cast<std::size_t>(delay)), s2m(static_cast<std::size_t>(delay));
  MmsResult r;
  bool was = false;
  double se = 0;
  int ne = 0, nh = 0;
  for (int k = 0; k < 12000; ++k) {
    const double t = k * dt;
    const core::Measurement mmeas = master.measure(), smeas = slave.measure();
    const core::Command um = cm.step(mmeas, s2m.deliver(), dt);
    const core::Command us = cs.step(smeas, m2s.deliver(), dt);
    m2s.push(cm.outgoing(mmeas), static_cast<std::uint64_t>(k + 1));
    s2m.push(cs.outgoing(smeas), static_cast<std::uint64_t>(k + 1));
    double xr = 0.0;
    if (contact) {
      xr = t < 1 ? 0.0 : t < 3 ? 0.072 * (t - 1) / 2 : t < 6 ? 0.072 : t < 8 ? 0.072 * (1 - (t - 6) / 2) : 0.0;
    } else {
      xr = 0.072 * std::min(1.0, t) * std::sin(2 * M_PI * 0.5 * t);
    }
    const core::Vec3 fh = 100.0 * (core::Vec3(xr, 0, 0) - master.true_position()) - 8.0 * master.true_velocity();
    master.step(um, fh, dt);
    const core::Vec3 ext = contact ? env.effort(t, slave.true_position(), slave.true_velocity()) : core::Vec3::Zero();
    slave.step(us, ext, dt);
    const core::Vec3 xs = slave.true_position();
    if (!xs.allFinite() || xs.cwiseAbs().maxCoeff() >= 99e-6) r.diverged = true;
    if (contact) {
      r.max_pen_m = std::max(r.max_pen_m, env.penetration_m(xs));
      if (t > 3.5 && t < 6.0) {
        const bool in = env.penetration_m(xs) > 0.0;
        if (was && !in) ++r.breaks;
        was = in;
      }
      if (t > 4.0 && t < 5.0) {
        r.hold_um_N += um.effort(0);
        r.hold_fe_N += slave.contact_force_N()(0);
        ++nh;
      }
    }
    if (t > 2.0) {
      const double e = xs(0) - master.true_position()(0) / a_x;
      se += e * e;
      ++ne;
    }
    if (scheme == MmsScheme::Tdpa) {
      r.min_obs_J = std::min({r.min_obs_J, tm.port().observed_J(), ts.tdpa().port().observed_J()});
    }
  }
  if (nh) {
    r.hold_um_N /= nh;
    r.hold_fe_N /= nh;
  }
  r.rms_m = std::sqrt(se / std::max(ne, 1));
  if (scheme == MmsScheme::Tdpa) {
    const Outgoing om = tm.outgoing(master.measure()), os = ts.outgoing(slave.measure());
    r.channel_J = om.energy_J + os.energy_J - om.energy_out_J - os.energy_out_J;
    r.dissipated_J = tm.port().dissipated_J() + ts.tdpa().port().dissipated_J();
  }
  return r;
}

}  // namespace

TEST(Tdpa, MmsHoldsTheContactUnderDelayWithPassiveChannel) {
  std::printf("[tdpa-mms] scheme | one-way | contact: breaks in hold, max penetration, master force / Fe (4-5 s), "
              "min E_obs, channel_J, dissipated | free space: rms\n");
  for (int d : {1, 10, 100, 250}) {
    for (MmsScheme sch : {MmsScheme::Tdpa, MmsScheme::Passivity}) {
      const MmsResult c = run_mms(sch, d, true);
      const MmsResult f = run_mms(sch, d, false);
      std::printf("[tdpa-mms] %-9s | %3d ms | %2d, %.2f um, %.3f N / %.2e N (ratio %.0f), %.2e J, %.3e J, %.3e J | %.2f um%s\n",
                  sch == MmsScheme::Tdpa ? "tdpa" : "passivity", d, c.breaks, c.max_pen_m * 1e6, c.hold_um_N,
                  c.hold_fe_N, c.hold_um_N / c.hold_fe_N, sch == MmsScheme::Tdpa ? c.min_obs_J : 0.0, c.channel_J,
                  c.dissipated_J, f.rms_m * 1e6, c.diverged || f.diverged ? " DIVERGED" : "");
      if (sch == MmsScheme::Tdpa) {
        EXPECT_FALSE(c.diverged) << d;
        EXPECT_FALSE(f.diverged) << d;
        EXPECT_GE(c.min_obs_J, -1e-12) << d;
        EXPECT_GE(f.min_obs_J, -1e-12) << d;
        EXPECT_GE(c.channel_J, -1e-12) << d;
        if (d == 100) {
          EXPECT_EQ(c.breaks, 0);  // holds the object where passivity bounces
          EXPECT_LT(c.hold_um_N, 0.0);  // pushed back
        }
      }
    }
  }
}

}  // namespace tdpa_test
