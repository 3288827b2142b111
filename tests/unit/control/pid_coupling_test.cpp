#include "param_key.hpp"
#include "teleop/control/pid_coupling.hpp"

#include "teleop/core/error.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/scara.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

using namespace teleop;
using namespace teleop::control;

namespace pid_coupling_test {  // this file's helpers: unity builds batch test files

namespace {
core::Measurement at(double x1, double x2, double v1 = 0, double v2 = 0) {
  core::Measurement m;
  m.position << x1, x2, 0;
  m.velocity << v1, v2, 0;
  return m;
}
core::RemoteView remote(double x1, double x2, double v1 = 0, double v2 = 0) {
  core::RemoteView r;
  r.valid = true;
  r.position << x1, x2, 0;
  r.velocity << v1, v2, 0;
  return r;
}

// Fixed transport delay of n cycles each way: a plain ring of samples.
struct Ring {
  explicit Ring(std::size_t n) : buf(n + 1) {}
  core::Measurement push(const core::Measurement& m) {
    buf[head] = m;
    head = (head + 1) % buf.size();
    ++count;
    return buf[head];  // the sample pushed n cycles ago (default-constructed before that)
  }
  bool warmed() const { return count > buf.size() - 1; }
  std::vector<core::Measurement> buf;
  std::size_t head = 0;
  std::size_t count = 0;
};

struct LoopResult {
  double rms_rad;       ///< slave vs master delayed by the transport delay, both joints, last 15 s
  double master_rms_rad;  ///< master vs the operator's reference
};

// Two simulated SCARA arms (default plant, incl. the 0.049 s motor dead time), the master held by
// an OperatorHand following a 0.5 Hz, 0.5 rad sine on both joints, PidCoupling on both sides.
LoopResult run_loop(double delay_s, const PidCouplingParams& pp, double duration_s = 30.0) {
  const double dt = 1e-3;
  plant::ScaraPlant master, slave;
  plant::OperatorHandParams hp;
  hp.reference.kind = plant::ReferenceKind::Sine;
  hp.reference.amplitude = core::Vec3(0.5, 0.5, 0.0);
  hp.reference.frequency_hz = 0.5;
  plant::OperatorHand hand(hp);
  PidCoupling cm(pp), cs(pp);
  const auto n = static_cast<std::size_t>(std::lround(delay_s / dt));
  Ring m2s(n), s2m(n);
  std::vector<core::Vec3> master_hist;
  const auto steps = static_cast<int>(duration_s / dt);
  double se = 0, sem = 0;
  int cnt = 0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const core::Measurement mm = master.measure(), ms = slave.measure();
    const core::Measurement md = m2s.push(mm), sd = s2m.push(ms);
    core::RemoteView at_master, at_slave;
    at_master.valid = s2m.warmed();
    at_master.position = sd.position;
    at_master.velocity = sd.velocity;
    at_slave.valid = m2s.warmed();
    at_slave.position = md.position;
    at_slave.velocity = md.velocity;
    const core::Command um = cm.step(mm, at_master, dt), us = cs.step(ms, at_slave, dt);
    master.step(um, hand.effort(t, master.true_position(), master.true_velocity()), dt);
    slave.step(us, core::Vec3::Zero(), dt);
    master_hist.push_back(master.true_position());
    if (t >= duration_s - 15.0) {
      const core::Vec3 target = master_hist[master_hist.size() - 1 - std::min(n, master_hist.size() - 1)];
      se += (slave.true_position() - target).head<2>().squaredNorm();
      sem += (master.true_position() - hand.reference().sample(t + dt).position).head<2>().squaredNorm();
      ++cnt;
    }
  }
  return {std::sqrt(se / (2.0 * cnt)), std::sqrt(sem / (2.0 * cnt))};
}

// Bound: the tracking error of an ideal follower that lags the master by 0.25 s (0.049 s dead
// time + 10 ms filters + the loop's own lag at ≈ 6 rad/s bandwidth) on a 0.5 rad, 0.5 Hz sine:
// RMS = (0.5/√2)·2 sin(ω·0.25/2) = 0.271 rad. (The operator's sine has RMS 0.354 rad.)
constexpr double kTrackingBoundRad = 0.271;
}  // namespace

TEST(PidCoupling, StabilizingSignPullsTowardTheRemote) {
  PidCoupling c;
  const core::Command u = c.step(at(0.0, 0.0), remote(0.1, -0.2), 1e-3);
  EXPECT_GT(u.effort(0), 0.0);
  EXPECT_LT(u.effort(1), 0.0);
  EXPECT_NEAR(u.effort(0), 5 * 0.1 + 1 * 0.1 * 1e-3, 1e-12);
  EXPECT_NEAR(u.effort(1), 8 * -0.2 + 2 * -0.2 * 1e-3, 1e-12);
  EXPECT_EQ(u.effort(2), 0.0);
  PidCouplingParams printed;
  printed.sign = CouplingSign::AsPrinted;
  PidCoupling p(printed);
  EXPECT_LT(p.step(at(0.0, 0.0), remote(0.1, -0.2), 1e-3).effort(0), 0.0);
}

TEST(PidCoupling, DerivativeActsOnRemoteMinusLocalVelocity) {
  PidCouplingParams pp;
  pp.gains.link1 = {0, 0, 2};
  pp.gains.link2 = {0, 0, 3};
  PidCoupling c(pp);
  const core::Command u = c.step(at(0, 0, 0.5, 0.0), remote(0, 0, 1.0, -1.0), 1e-3);
  EXPECT_NEAR(u.effort(0), 2 * 0.5, 1e-12);
  EXPECT_NEAR(u.effort(1), 3 * -1.0, 1e-12);
}

TEST(PidCoupling, IntegralIsClampedAndOutputLimited) {
  PidCoupling c;  // ki link1 = 1, integral_limit_V = 6 -> |∫e| <= 6 rad·s
  for (int k = 0; k < 100000; ++k) c.step(at(0, 0), remote(1.0, 0.0), 1e-3);  // 100 s of 1 rad error
  EXPECT_NEAR(c.integral()[0], 6.0, 1e-12);
  const core::Command u = c.step(at(0, 0), remote(10.0, 0.0), 1e-3);
  EXPECT_DOUBLE_EQ(u.effort(0), 12.0);
  // The clamped integral unwinds as soon as the error changes sign.
  for (int k = 0; k < 1000; ++k) c.step(at(0, 0), remote(-1.0, 0.0), 1e-3);
  EXPECT_NEAR(c.integral()[0], 5.0, 1e-9);
}

TEST(PidCoupling, InvalidRemoteHoldsWithoutIntegrating) {
  PidCoupling c;
  c.step(at(0, 0), remote(0.2, 0.2), 0.1);
  const auto before = c.integral();
  core::RemoteView stale = remote(5.0, 5.0);
  stale.valid = false;
  const core::Command u = c.step(at(0, 0), stale, 0.1);
  EXPECT_EQ(u.effort, core::Vec3::Zero());
  EXPECT_EQ(c.integral(), before);
  const core::Command n = c.step(at(NAN, 0), remote(0.2, 0.2), 0.1);  // garbage local sample
  EXPECT_EQ(n.effort, core::Vec3::Zero());
  c.reset();
  EXPECT_EQ(c.integral()[0], 0.0);
}

TEST(PidCoupling, BadParamsNameTheKey) {
  EXPECT_EQ(key_of([] { PidCouplingParams p; p.gains.link1.kp = NAN; PidCoupling c(p); }), "gains.link1.kp");
  EXPECT_EQ(key_of([] { PidCouplingParams p; p.gains.link2.kd = -1; PidCoupling c(p); }), "gains.link2.kd");
  EXPECT_EQ(key_of([] { PidCouplingParams p; p.gains.link2.ki = INFINITY; PidCoupling c(p); }), "gains.link2.ki");
  EXPECT_EQ(key_of([] { PidCouplingParams p; p.output_limit_V = 0; PidCoupling c(p); }), "output_limit_V");
}

// The closed loop of two SCARA arms at 0, 100 ms and 1 s one-way delay.
TEST(PidCouplingLoop, SlaveTracksAtZeroHundredMsAndOneSecondDelay) {
  PidCouplingParams pp;
  pp.gains = scara_retuned_gains();
  for (double d : {0.0, 0.1, 1.0}) {
    const LoopResult r = run_loop(d, pp);
    std::printf("[ scara loop ] delay %.1f s: slave-vs-delayed-master RMS %.4f rad, master-vs-ref RMS %.4f rad\n", d,
                r.rms_rad, r.master_rms_rad);
    EXPECT_LT(r.rms_rad, kTrackingBoundRad) << "delay " << d;
    EXPECT_LT(r.master_rms_rad, 0.15) << "the operator still moves the master";
  }
}

TEST(PidCouplingLoop, PrintedSignDiverges) {
  PidCouplingParams pp;
  pp.gains = scara_retuned_gains();
  const LoopResult good = run_loop(1.0, pp, 20.0);
  pp.sign = CouplingSign::AsPrinted;
  const LoopResult bad = run_loop(1.0, pp, 20.0);
  std::printf("[ scara loop ] printed sign, 1 s: RMS %.1f rad (stabilizing %.3f)\n", bad.rms_rad, good.rms_rad);
  EXPECT_GT(bad.rms_rad, 10.0 * kTrackingBoundRad);
  EXPECT_GT(bad.rms_rad, 20.0 * good.rms_rad);
}

// Documents the finding behind scara_retuned_gains(): the printed gains, read in V/rad, are not
// stable on joint 2 of the identified plant (its 0.049 s dead time is in the loop).
TEST(PidCouplingLoop, PrintedGainsOscillateOnTheIdentifiedPlant) {
  const LoopResult r = run_loop(0.0, PidCouplingParams{}, 20.0);
  std::printf("[ scara loop ] printed gains (5,1,2)/(8,2,3), 0 s: RMS %.3f rad\n", r.rms_rad);
  EXPECT_GT(r.rms_rad, kTrackingBoundRad);
}

// ---------------------------------------------------------------- fidelity study (docs/scara.md §6)
namespace {

enum class Structure { Voltage, CurrentLoop };

struct Study {
  double amp_m[2] = {0, 0}, amp_s[2] = {0, 0};  ///< peak |θ| over the last 10 s
  double rms_now = 0;                           ///< slave vs master at the same instant, both joints
  double lag_s = 0;                             ///< the shift of the master that best explains the slave
  double rms_lag = 0;                           ///< slave vs master delayed by lag_s
  double ratio(int j) const { return amp_s[j] / amp_m[j]; }
};

// Master held by the example's hand (2 N·m/rad, 0.05 N·m·s/rad) on a 0.5 Hz sine of 0.5 / 0.3 rad
// (examples/scara_pid.yaml), delay `delay_s` each way, 20 s; the coupling's output is the motor
// voltage (Voltage) or the current reference of the paper's inner current loop (CurrentLoop:
// V = 2.3522 (u − I_meas), u read in A).
Study study(const plant::ScaraParams& sp, const PidCouplingParams& pp, Structure st, double delay_s = 0.0,
            const PidCouplingParams* slave_pp = nullptr) {
  const double dt = 1e-3;
  plant::ScaraPlant master(sp), slave(sp);
  plant::OperatorHandParams hp;
  hp.reference.kind = plant::ReferenceKind::Sine;
  hp.reference.amplitude = core::Vec3(0.5, 0.3, 0.0);
  hp.reference.frequency_hz = 0.5;
  plant::OperatorHand hand(hp);
  PidCoupling cm(pp), cs(slave_pp ? *slave_pp : pp);
  const auto n = static_cast<std::size_t>(std::lround(delay_s / dt));
  Ring m2s(n), s2m(n);
  std::vector<core::Vec3> hm, hs;
  const int steps = 20000;
  auto drive = [st](const core::Command& u, const core::Measurement& m) {
    if (st == Structure::Voltage) return u;
    core::Command v;
    for (int j = 0; j < 2; ++j) v.effort(j) = std::clamp(2.3522 * (u.effort(j) - m.effort(j)), -12.0, 12.0);
    return v;
  };
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const core::Measurement mm = master.measure(), ms = slave.measure();
    const core::Measurement md = m2s.push(mm), sd = s2m.push(ms);
    core::RemoteView at_m, at_s;
    at_m.valid = s2m.warmed();
    at_m.position = sd.position;
    at_m.velocity = sd.velocity;
    at_s.valid = m2s.warmed();
    at_s.position = md.position;
    at_s.velocity = md.velocity;
    master.step(drive(cm.step(mm, at_m, dt), mm), hand.effort(t, master.true_position(), master.true_velocity()), dt);
    slave.step(drive(cs.step(ms, at_s, dt), ms), core::Vec3::Zero(), dt);
    hm.push_back(master.true_position());
    hs.push_back(slave.true_position());
  }
  Study r;
  const int from = steps - 10000;
  for (int k = from; k < steps; ++k) {
    for (int j = 0; j < 2; ++j) {
      r.amp_m[j] = std::max(r.amp_m[j], std::abs(hm[k](j)));
      r.amp_s[j] = std::max(r.amp_s[j], std::abs(hs[k](j)));
    }
  }
  auto rms_at = [&](int shift) {
    double s = 0;
    for (int k = from; k < steps; ++k) s += (hs[k] - hm[k - shift]).head<2>().squaredNorm();
    return std::sqrt(s / (2.0 * (steps - from)));
  };
  r.rms_now = rms_at(0);
  r.rms_lag = r.rms_now;
  for (int shift = 1; shift <= 1500; ++shift) {
    const double e = rms_at(shift);
    if (e < r.rms_lag) {
      r.rms_lag = e;
      r.lag_s = shift * dt;
    }
  }
  return r;
}

void print_study(const char* name, const Study& s) {
  std::printf("[ scara study ] %-58s | amp m %.3f/%.3f s %.3f/%.3f | ratio %.2f/%.2f | rms %.3f | lag %.3f s rms %.3f\n",
              name, s.amp_m[0], s.amp_m[1], s.amp_s[0], s.amp_s[1], s.ratio(0), s.ratio(1), s.rms_now, s.lag_s,
              s.rms_lag);
}

}  // namespace

TEST(PidCouplingLoop, PrintedGainsSensitivityToModellingChoices) {
  const PidCouplingParams printed{};
  struct V {
    const char* name;
    std::function<void(plant::ScaraParams&)> f;
    Structure st;
  };
  const std::vector<V> vs = {
      {"identified plant (dead time 49 ms in the drive, 15.9 Hz pot)", [](plant::ScaraParams&) {}, Structure::Voltage},
      {"no dead time (input 0, current sensor 0)", [](plant::ScaraParams& p) { p.motor.input_delay_s = 0; p.motor.current_sensor_delay_s = 0; }, Structure::Voltage},
      {"half the dead time (24.5 ms)", [](plant::ScaraParams& p) { p.motor.input_delay_s = 0.0245; }, Structure::Voltage},
      {"pot filter 500 Hz (15.9 Hz)", [](plant::ScaraParams& p) { p.pot_filter_hz = 500; }, Structure::Voltage},
      {"velocity filter 100 Hz (10 Hz)", [](plant::ScaraParams& p) { p.velocity_filter_hz = 100; }, Structure::Voltage},
      {"ideal converters (no ADC/DAC quantisation)", [](plant::ScaraParams& p) { p.adc_bits = 0; p.dac_bits = 0; }, Structure::Voltage},
      {"cascade: coupling -> inner current loop (2.3522 V/A)", [](plant::ScaraParams&) {}, Structure::CurrentLoop},
      {"cascade, no dead time", [](plant::ScaraParams& p) { p.motor.input_delay_s = 0; p.motor.current_sensor_delay_s = 0; }, Structure::CurrentLoop},
  };
  std::vector<Study> out;
  for (const V& v : vs) {
    plant::ScaraParams sp;
    v.f(sp);
    out.push_back(study(sp, printed, v.st));
    print_study(v.name, out.back());
  }
  // The identified plant oscillates with the printed gains (joint 2 far beyond the 0.3 rad reference)...
  EXPECT_GT(out[0].amp_s[1], 3 * 0.3);
  // ... and without the dead time in the loop it does not (a bounded 1.35x, no limit cycle).
  EXPECT_LT(out[1].amp_s[1], 2.0 * 0.3);
  EXPECT_LT(out[1].rms_lag, 0.2 * out[0].rms_lag);
}

TEST(PidCouplingLoop, ZeroDelayFollowerTracksAtUnitAmplitude) {
  // examples/scara_pid.yaml's task (0.5 Hz, 0.5 / 0.3 rad, hand 2 N·m/rad) at zero delay.
  PidCouplingParams retuned;
  retuned.gains = scara_retuned_gains();
  const Study before = study(plant::ScaraParams{}, retuned, Structure::Voltage);
  print_study("retuned gains, PD(+I) only (the example before)", before);
  PidCouplingParams master, slave;
  master.gains = slave.gains = scara_follower_gains();
  slave.feedforward = scara_feedforward(plant::ScaraParams{});
  slave.feedforward.damping_V_s_per_rad = {0.0, 0.0};  // inertia only (docs/scara.md §6)
  const Study after = study(plant::ScaraParams{}, master, Structure::Voltage, 0.0, &slave);
  print_study("follower gains + slave inertia feed-forward", after);
  PidCouplingParams with_b = slave;
  with_b.feedforward = scara_feedforward(plant::ScaraParams{});
  print_study("  ... with the damping feed-forward too", study(plant::ScaraParams{}, master, Structure::Voltage, 0.0, &with_b));
  PidCouplingParams no_ff = slave;
  no_ff.feedforward.enabled = false;
  print_study("  ... follower gains without feed-forward", study(plant::ScaraParams{}, master, Structure::Voltage, 0.0, &no_ff));
  for (double d : {0.1, 1.0}) {
    const Study s = study(plant::ScaraParams{}, master, Structure::Voltage, d, &slave);
    std::printf("[ scara study ] follower + feed-forward at %.1f s one-way: ratio %.2f/%.2f, rms vs master delayed by "
                "the measured lag (%.3f s) %.3f rad\n", d, s.ratio(0), s.ratio(1), s.lag_s, s.rms_lag);
    EXPECT_LT(s.amp_s[0], 3 * 0.5) << d;  // no limit cycle
    EXPECT_LT(s.amp_s[1], 3 * 0.3) << d;
  }
  EXPECT_GT(before.ratio(0), 1.2);  // the 1.34 (0.72 vs 0.54 rad on joint 1)
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(after.ratio(j), 1.0, 0.1) << "joint " << j;
  }
  EXPECT_LT(after.rms_lag, 0.5 * before.rms_lag);
}

}  // namespace pid_coupling_test
