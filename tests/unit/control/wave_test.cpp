#include "param_key.hpp"
#include "fixed_delay_link.hpp"
#include "teleop/control/wave.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "teleop/plant/mms.hpp"
#include "teleop/plant/phantom.hpp"

using namespace teleop;
using namespace teleop::control;

namespace wave_test {  // this file's helpers: unity builds batch test files

namespace {

using Link = teleop::control::testing::FixedDelayLink;

core::Measurement meas(const core::Vec3& x, const core::Vec3& v) {
  core::Measurement m;
  m.position = x;
  m.velocity = v;
  return m;
}

struct ChannelRun {
  double min_energy = 1e300;       ///< min over steps of E(k) = master.energy_J + slave.energy_J
  double max_identity_err = 0;     ///< max |E(k) − in-flight(k)| (no filter, no loss, no correction)
  double min_minus_inflight = 1e300;
  double final_energy = 0;
};

// Random master velocity and random slave motion (an arbitrary environment and local loop: the
// wave channel's passivity does not depend on what is connected), constant delays.
ChannelRun run_channel(const WaveParams& p, std::size_t n12, std::size_t n21, int steps, double drop_p, unsigned seed) {
  const double dt = 1e-3;
  WaveMaster m(p);
  WaveSlave s(p);
  Link m2s(n12), s2m(n21);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::bernoulli_distribution drop(drop_p);
  core::Vec3 xm = core::Vec3::Zero(), xs = core::Vec3::Zero();
  ChannelRun r;
  std::uint64_t seq = 0;
  for (int k = 0; k < steps; ++k) {
    const core::Vec3 vm(U(rng), U(rng), U(rng));
    const core::Vec3 vs(U(rng), U(rng), U(rng));
    xm += vm * dt;
    xs += vs * dt;
    (void)m.step(meas(xm, vm), s2m.deliver(drop(rng)), dt);
    (void)s.step(meas(xs, vs), m2s.deliver(drop(rng)), dt);
    ++seq;
    m2s.push(m.outgoing(meas(xm, vm)), seq);
    s2m.push(s.outgoing(meas(xs, vs)), seq);
    const double e = m.energy_J() + s.energy_J();
    const double inflight = m2s.in_flight(dt) + s2m.in_flight(dt);
    r.min_energy = std::min(r.min_energy, e);
    r.max_identity_err = std::max(r.max_identity_err, std::abs(e - inflight));
    r.min_minus_inflight = std::min(r.min_minus_inflight, e - inflight);
    r.final_energy = e;
  }
  return r;
}

}  // namespace

TEST(Wave, ParamsValidatedNamingTheKey) {
  auto with = [](auto f) {
    WaveParams p;
    f(p);
    return key_of([&] { WaveMaster m(p); });
  };
  EXPECT_EQ(with([](WaveParams& p) { p.b[1] = 0.0; }), "b");
  EXPECT_EQ(with([](WaveParams& p) { p.b[0] = NAN; }), "b");
  EXPECT_EQ(with([](WaveParams& p) { p.filter_hz = -1.0; }), "filter_hz");
  EXPECT_EQ(with([](WaveParams& p) { p.drift_gain_per_s = -0.1; }), "drift_gain_per_s");
  EXPECT_EQ(with([](WaveParams& p) { p.kp[2] = -1.0; }), "kp");
  EXPECT_EQ(with([](WaveParams& p) { p.kd[0] = INFINITY; }), "kd");
  EXPECT_EQ(with([](WaveParams& p) { p.output_limit = 0.0; }), "output_limit");
  EXPECT_EQ(with([](WaveParams& p) { p.torque_per_effort = 0.0; }), "torque_per_effort");
  EXPECT_EQ(key_of([] { WaveSlave s(WaveParams{}); }), "<no throw>");
}

// Passivity with a constant delay T1 (m2s), T2 (s2m), N&S 1991 §III: the channel's energy
// E(k) = Σ_j P_m(j) dt + Σ_j P_s'(j) dt (P_m = F_m ẋ_m into the channel at the master, P_s' = −F_s ẋ_sd
// at the slave; each node's energy_J) equals the wave energy in transit,
// Σ_{last T1} u_m² dt/2 + Σ_{last T2} v_s² dt/2, hence E(k) >= 0 at every step, for any input.
TEST(Wave, ConstantDelayChannelIsPassiveForARandomInput) {
  WaveParams p;
  p.b = core::Vec3(0.3, 2.0, 50.0);
  const ChannelRun r = run_channel(p, 250, 137, 20000, 0.0, 7);
  EXPECT_GE(r.min_energy, -1e-12);
  EXPECT_LT(r.max_identity_err, 1e-9) << "energy in the channel = energy of the waves in transit";
  EXPECT_GT(r.final_energy, 0.0);
}

// The same criterion rejects a channel that is not passive: transmitting the master velocity and the
// slave force themselves with the same delays (the naive force-reflecting coupling) and the same
// kind of random input generates energy: Σ (F_m ẋ_m − F_s ẋ_sd) dt goes negative.
TEST(Wave, NaiveDelayedForceVelocityChannelIsNotPassive) {
  const double dt = 1e-3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const std::size_t n = 250;
  std::deque<double> vel(n, 0.0), force(n, 0.0);
  double e = 0, e_min = 0;
  for (int k = 0; k < 20000; ++k) {
    const double vm = U(rng), fs = U(rng);
    vel.push_back(vm);
    force.push_back(fs);
    const double xd_sd = vel.front(), fm = force.front();  // delayed by n
    vel.pop_front();
    force.pop_front();
    e += (fm * vm - fs * xd_sd) * dt;
    e_min = std::min(e_min, e);
  }
  EXPECT_LT(e_min, -0.01);  // a random walk of ±0.5 mJ steps: ~0.07 J after 2e4 steps; rounding is ~1e-15
}

// Wave filter, drift correction and lost samples (the held value re-used): the receivers' budget
// keeps E(k) >= energy in transit >= 0.
TEST(Wave, FilterDriftCorrectionAndLossStayPassive) {
  WaveParams p;
  p.b = core::Vec3::Constant(0.5);
  p.filter_hz = 5.0;
  p.drift_gain_per_s = 2.0;
  const ChannelRun r = run_channel(p, 100, 60, 20000, 0.1, 11);
  EXPECT_GE(r.min_energy, -1e-12);
  EXPECT_GE(r.min_minus_inflight, -1e-9);
}

TEST(Wave, ReceiverSpendsOnlyWhatArrived) {
  const double dt = 1e-3;
  WaveReceiver rx(0.0);
  const core::Vec3 w(1.0, -2.0, 0.5);
  EXPECT_TRUE(rx.step(w, true, core::Vec3::Zero(), dt).isApprox(w));
  // The same sample again (nothing new arrived): no energy to spend, nothing passes.
  EXPECT_TRUE(rx.step(w, false, core::Vec3::Zero(), dt).isZero());
  // A correction larger than the budget is clipped to it.
  const core::Vec3 big = rx.step(w, true, core::Vec3::Constant(10.0), dt);
  EXPECT_NEAR(std::abs(big[0]), 1.0, 1e-12);
  EXPECT_NEAR(rx.reservoir()[0], 0.0, 1e-15);
}

// Statics: slave blocked at 0, master displaced and held: the wave coupling settles with the slave
// pushing and the master feeling the same force (F_m = F_s, N&S 1991 §III: force reflection at rest).
TEST(Wave, StaticContactReflectsTheSlaveForce) {
  const double dt = 1e-3;
  WaveParams p;
  p.b = core::Vec3::Constant(1.0);
  p.kp = core::Vec3::Constant(20.0);
  p.kd = core::Vec3::Constant(1.0);
  WaveMaster m(p);
  WaveSlave s(p);
  Link m2s(50), s2m(50);
  core::Vec3 xm = core::Vec3::Zero();
  core::Command cm, cs;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * dt;
    const core::Vec3 vm = t < 1.0 ? core::Vec3(0.1, 0, 0) : core::Vec3::Zero();
    xm += vm * dt;
    cm = m.step(meas(xm, vm), s2m.deliver(), dt);
    cs = s.step(meas(core::Vec3::Zero(), core::Vec3::Zero()), m2s.deliver(), dt);
    m2s.push(m.outgoing(meas(xm, vm)), k + 1);
    s2m.push(s.outgoing(meas(core::Vec3::Zero(), core::Vec3::Zero())), k + 1);
  }
  const double fs = cs.effort[0];    // slave effort, towards the master's displacement
  const double fm = -cm.effort[0];   // master's force on the channel (it feels −F_m)
  EXPECT_GT(fs, 0.01);
  EXPECT_NEAR(fm, fs, 1e-3 * fs);
  EXPECT_GE(m.energy_J() + s.energy_J(), 0.0);
}

TEST(Wave, InvalidRemoteRendersADamper) {
  WaveParams p;
  p.b = core::Vec3::Constant(0.4);
  WaveMaster m(p);
  core::RemoteView none;  // valid = false
  const core::Command c = m.step(meas(core::Vec3::Zero(), core::Vec3(1.0, -0.5, 0.0)), none, 1e-3);
  EXPECT_NEAR(c.effort[0], -0.4, 1e-12);
  EXPECT_NEAR(c.effort[1], 0.2, 1e-12);
}

// ---- MMS wave slave (channel in master units; factory_mms.cpp, docs/schemes.md) ----------------

TEST(Wave, MmsSlaveParamsValidatedNamingTheKey) {
  MmsWaveSlaveParams p;
  p.a_x = 0.0;
  EXPECT_EQ(key_of([&] { MmsWaveSlave s(p); }), "a_x");
  p = MmsWaveSlaveParams{};
  p.a_f = -1.0;
  EXPECT_EQ(key_of([&] { MmsWaveSlave s(p); }), "a_f");
  p = MmsWaveSlaveParams{};
  p.wave.b = core::Vec3::Zero();
  EXPECT_EQ(key_of([&] { MmsWaveSlave s(p); }), "b");
}

// The slave's port is the plain WaveSlave fed x^m = a_x y_s, ẋ^m = a_x x̂̇_s; its PD effort comes back
// to the stage divided by a_f, and the D/A command stays in 0–10 V.
TEST(Wave, MmsSlaveScalesIntoMasterUnits) {
  MmsWaveSlaveParams p;
  p.wave.b = core::Vec3::Constant(5.0);
  p.wave.kp = core::Vec3::Constant(2500.0);
  p.wave.kd = core::Vec3::Constant(50.0);
  MmsWaveSlave s(p);
  WaveSlave ref(p.wave);
  core::Measurement local;
  local.position = core::Vec3(2e-6, 0.0, -1e-6);
  local.effort = core::Vec3::Constant(plant::dac_command_V(p.model, 0.0));
  core::RemoteView r;
  r.valid = true;
  r.seq = 1;
  r.position = core::Vec3(3e-3, 0.0, 0.0);  // master 3 mm = slave 2.5 µm: x_sd starts there
  r.wave = core::Vec3(0.01, 0.0, -0.02);
  const core::Command c = s.step(local, r, 1e-3);
  core::Measurement scaled = local;
  scaled.position = p.a_x * local.position;
  scaled.velocity = p.a_x * s.estimator().velocity();
  const core::Command cr = ref.step(scaled, r, 1e-3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(s.pd_force_N()[i] * p.a_f, cr.effort[i], 1e-12 * (1.0 + std::abs(cr.effort[i])));
    EXPECT_GE(c.effort[i], 0.0);
    EXPECT_LE(c.effort[i], 10.0);
  }
  EXPECT_GT(s.pd_force_N()[0], 0.0);  // x_sd ahead of the slave: push towards it
  EXPECT_DOUBLE_EQ(s.outgoing(local).energy_J, ref.energy_J());
  EXPECT_TRUE(s.outgoing(local).wave.isApprox(ref.wave_out()));
  EXPECT_TRUE(s.outgoing(local).position.isApprox(local.position));  // slave SI in the logs
}

// ---------------------------------------------------------------- MMS free-motion overshoot study

namespace {

struct Overshoot {
  double master_peak_m = 0, slave_peak_m = 0;  ///< peak |y| (slave units) in 0–2.5 s
  double drift_m = 0;                          ///< y_s − y_m/a_x at 4 s
};

// The contact trace's free y phase: one 0.5 Hz cycle of ±30 mm (±25 µm at the slave) in 0–2 s, then
// rest; operator hand 100 N/m, 8 N·s/m, 0.3 kg; `delay` cycles each way.
Overshoot wave_mms_free(WaveParams w, int delay) {
  const double dt = 1e-3, a_x = 1.2e3;
  plant::PhantomParams mp = plant::PhantomParams::omni();
  mp.mass_kg += 0.3;
  plant::PhantomPlant master(mp);
  MmsWaveSlaveParams sp;
  sp.wave = w;
  plant::MmsPlant slave(sp.model);
  WaveMaster wm(w);
  MmsWaveSlave ws(sp);
  std::deque<core::RemoteView> m2s, s2m;
  core::RemoteView lm, ls;
  auto push = [](std::deque<core::RemoteView>& q, const Outgoing& o, std::uint64_t seq) {
    core::RemoteView r;
    r.valid = true;
    r.position = o.position;
    r.velocity = o.velocity;
    r.force = o.force;
    r.wave = o.wave;
    r.energy_J = o.energy_J;
    r.seq = seq;
    q.push_back(r);
  };
  auto pop = [delay](std::deque<core::RemoteView>& q, core::RemoteView& last) {
    while (static_cast<int>(q.size()) > delay) {
      last = q.front();
      q.pop_front();
    }
    return last;
  };
  Overshoot r;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * dt;
    const core::Measurement mm = master.measure(), sm = slave.measure();
    const core::Command um = wm.step(mm, pop(s2m, ls), dt);
    const core::Command us = ws.step(sm, pop(m2s, lm), dt);
    push(m2s, wm.outgoing(mm), static_cast<std::uint64_t>(k + 1));
    push(s2m, ws.outgoing(sm), static_cast<std::uint64_t>(k + 1));
    const double yr = t < 2.0 ? 0.030 * std::sin(2 * M_PI * 0.5 * t) : 0.0;
    const core::Vec3 fh = 100.0 * (core::Vec3(0, yr, 0) - master.true_position()) - 8.0 * master.true_velocity();
    master.step(um, fh, dt);
    slave.step(us, core::Vec3::Zero(), dt);
    if (t < 2.5) {
      r.master_peak_m = std::max(r.master_peak_m, std::abs(master.true_position()(1)) / a_x);
      r.slave_peak_m = std::max(r.slave_peak_m, std::abs(slave.true_position()(1)));
    }
  }
  r.drift_m = slave.true_position()(1) - master.true_position()(1) / a_x;
  return r;
}

WaveParams mms_wave_defaults() {  // examples/mms_wave.yaml
  WaveParams w;
  w.b = core::Vec3::Constant(5.0);
  w.filter_hz = 5.0;
  w.kp = core::Vec3::Constant(2500.0);
  w.kd = core::Vec3::Constant(50.0);
  w.output_limit = 10.0;
  return w;
}

}  // namespace

TEST(Wave, MmsFreeMotionOvershootComesFromTheUndampedReflection) {
  // docs/schemes.md "wave for the micromanipulation setup": with F_s ≈ 0 (free motion) the slave end
  // reflects, ẋ_sd(t) = 2 ẋ_m(t − T) − ẋ_sd(t − 2T): a start/stop excites the undamped 1/(4T) mode.
  std::printf("[wave-mms] free y cycle (±25 um ref), variant | master peak | slave peak | ratio | drift at 4 s (um)\n");
  struct V {
    std::string name;
    WaveParams w;
    int delay;
  };
  std::vector<V> vs;
  vs.push_back({"example (b 5, filter 5 Hz), 1 ms", mms_wave_defaults(), 1});
  vs.push_back({"example, 100 ms", mms_wave_defaults(), 100});
  for (double b : {1.0, 2.0, 10.0, 20.0}) {
    WaveParams w = mms_wave_defaults();
    w.b = core::Vec3::Constant(b);
    vs.push_back({"b " + std::to_string(static_cast<int>(b)) + ", 100 ms", w, 100});
  }
  for (double f : {0.0, 2.0, 20.0}) {
    WaveParams w = mms_wave_defaults();
    w.filter_hz = f;
    vs.push_back({"filter " + std::to_string(static_cast<int>(f)) + " Hz, 100 ms", w, 100});
  }
  for (double d : {1.0, 5.0}) {
    WaveParams w = mms_wave_defaults();
    w.drift_gain_per_s = d;
    vs.push_back({"drift gain " + std::to_string(static_cast<int>(d)) + " 1/s, 100 ms", w, 100});
  }
  std::vector<double> ratio;
  for (const V& v : vs) {
    const Overshoot o = wave_mms_free(v.w, v.delay);
    ratio.push_back(o.slave_peak_m / o.master_peak_m);
    std::printf("[wave-mms] %-32s | %6.2f | %6.2f | %.3f | %+.2f\n", v.name.c_str(), o.master_peak_m * 1e6,
                o.slave_peak_m * 1e6, ratio.back(), o.drift_m * 1e6);
  }
  EXPECT_LT(ratio[0], 1.1);   // no delay: no reflection mode in the operator's band
  EXPECT_GT(ratio[1], 1.2);   // 100 ms: the overshoot of the issue
  EXPECT_GT(ratio[2], ratio[1]);  // a smaller impedance reflects more (b 1)
  EXPECT_LT(ratio[5], ratio[1]);  // a larger one less (b 20)
}

}  // namespace wave_test
