// Passivity-based bilateral scheme (control/passivity.hpp) closed in-process, no DDS: PHANToM
// master + operator hand, MMS slave + micro-object, optional fixed one-way delay (ring buffer).
#include "teleop/control/passivity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <functional>
#include <numbers>
#include <optional>

#include "teleop/core/error.hpp"
#include "teleop/plant/contact.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/phantom.hpp"

namespace teleop::control {
namespace {

using core::Vec3;
constexpr double kDt = 1e-3;

struct Sample {
  Outgoing out;
  std::uint64_t seq = 0;
};

// A fixed delay of `d` cycles: what is pushed at cycle k is seen at cycle k + d (d ≥ 1).
class DelayLine {
 public:
  explicit DelayLine(int d) : d_(d) {}
  void push(const Sample& s) { q_.push_back(s); }
  std::optional<Sample> front_ready() {
    while (static_cast<int>(q_.size()) > d_) {
      last_ = q_.front();
      q_.pop_front();
    }
    return last_;
  }

 private:
  int d_;
  std::deque<Sample> q_;
  std::optional<Sample> last_;
};

core::RemoteView view(const std::optional<Sample>& s, int delay) {
  core::RemoteView v;
  if (!s) return v;
  v.valid = true;
  v.age_s = delay * kDt;
  v.position = s->out.position;
  v.velocity = s->out.velocity;
  v.force = s->out.force;
  v.wave = s->out.wave;
  v.seq = s->seq;
  return v;
}

struct Result {
  double rms_err_m = 0, max_err_m = 0;     ///< slave vs scaled master (true positions), after 2 s
  double max_pen_m = 0;                    ///< max indentation into the object
  double max_slave_abs_m = 0, max_master_v = 0;
  double hold_ratio = 0;                   ///< master force / transmitted f_s during the hold
  double hold_fs_N = 0, hold_fe_N = 0, hold_um_N = 0;
  double max_um_N = 0;
  std::optional<std::uint64_t> fault_sample;
  std::uint64_t fault_injected_sample = 0;
  double spike_N = 0;                      ///< max |f_s − Fe| within 100 ms after the injected fault
  double max_abs_fs_minus_fe_before = 0;
  bool diverged = false;
  double hold_press_m = 0;  ///< mean x_m/a_x − surface over the hold window
  double max_err_after_m = 0;  ///< max |x_s − x_m/a_x| (x axis) after Scenario::after_s
  double last_contact_s = -1;  ///< last time the slave touched the object
  int contact_breaks = 0;   ///< contact -> free transitions during the hold (3.5–6 s): bouncing
  double hold_v_rms = 0;    ///< master speed rms during the hold (m/s)
};

struct Scenario {
  std::function<Vec3(double)> hand_ref;
  std::optional<plant::ContactParams> contact;
  std::optional<plant::FaultSpec> primary_fault;
  int delay = 1;
  double duration_s = 12.0;
  // A firm pen grip: 100 N/m, 8 N·s/m (human arm damping is a few to ~20 N·s/m). With 2 N·s/m the
  // undelayed contact bounces (12 contact breaks in the hold, measured): the force loop's gain
  // K_e a_f K_s / a_x ≈ 83 N·s/m needs the hand's damping (docs/schemes.md).
  double k_hand = 100.0, b_hand = 8.0, hand_mass_kg = 0.3;
  double hold_t0 = 4.0, hold_t1 = 5.0;  ///< averaging window of the hold_* results
  double after_s = 1e9;                 ///< start of the max_err_after_m window
  std::function<void(PassivitySlaveParams&)> slave_tweak;  ///< optional parameter change
};

Result run(const Scenario& su) {
  // The operator's grasping hand moves rigidly with the stylus: its mass adds to the device's
  // (plant/operator.hpp's note). 0.3 kg: fingers, hand and part of the forearm in a pen grip.
  plant::PhantomParams mpar = plant::PhantomParams::omni();
  mpar.mass_kg += su.hand_mass_kg;
  plant::PhantomPlant master(mpar);
  PassivitySlaveParams sp;
  if (su.slave_tweak) su.slave_tweak(sp);
  plant::MmsPlant slave(sp.model);
  if (su.primary_fault) slave.inject_primary_fault(*su.primary_fault);
  PassivityMaster mc(PassivityMasterParams{});
  PassivitySlave sc(sp);
  std::optional<plant::ContactSurface> env;
  if (su.contact) env.emplace(*su.contact);
  DelayLine m2s(su.delay), s2m(su.delay);
  Result r;
  double se = 0, sv = 0;
  int ne = 0, nh = 0, nv = 0;
  bool was_in_contact = false;
  const int n = static_cast<int>(std::lround(su.duration_s / kDt));
  const bool trace = std::getenv("PASSIVITY_TRACE") != nullptr;  // debugging aid only
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    const core::Measurement mm = master.measure();
    const core::Measurement sm = slave.measure();
    const core::Command cm = mc.step(mm, view(s2m.front_ready(), su.delay), kDt);
    const core::Command cs = sc.step(sm, view(m2s.front_ready(), su.delay), kDt);
    m2s.push(Sample{mc.outgoing(mm), static_cast<std::uint64_t>(k)});
    s2m.push(Sample{sc.outgoing(sm), static_cast<std::uint64_t>(k)});
    if (sc.sensor_fault_detected_this_step() && !r.fault_sample) r.fault_sample = sc.estimator().sensing().fault_detected_sample();
    // plants
    const Vec3 xr = su.hand_ref(t);
    const Vec3 fh = su.k_hand * (xr - master.true_position()) - su.b_hand * master.true_velocity();
    master.step(cm, fh, kDt);
    const Vec3 ext = env ? env->effort(t, slave.true_position(), slave.true_velocity()) : Vec3::Zero();
    slave.step(cs, ext, kDt);
    // metrics
    const Vec3 xs = slave.true_position(), xmd = master.true_position() / sp.a_x;
    if (!xs.allFinite() || !master.true_position().allFinite()) {
      r.diverged = true;
      break;
    }
    r.max_slave_abs_m = std::max(r.max_slave_abs_m, xs.cwiseAbs().maxCoeff());
    r.max_master_v = std::max(r.max_master_v, master.true_velocity().norm());
    r.max_um_N = std::max(r.max_um_N, master.applied_force_N().norm());
    if (t > 2.0) {
      const double e = (xs - xmd)(0);
      se += e * e;
      ++ne;
      r.max_err_m = std::max(r.max_err_m, std::abs(e));
    }
    if (env) r.max_pen_m = std::max(r.max_pen_m, env->penetration_m(xs));
    if (env && t > 3.5 && t < 6.0) {
      const bool in_contact = env->penetration_m(xs) > 0.0;
      if (was_in_contact && !in_contact) ++r.contact_breaks;
      was_in_contact = in_contact;
      sv += master.true_velocity().squaredNorm();
      ++nv;
    }
    if (trace && k % 50 == 0) {
      std::printf("dac %.5f t %.3f xm %.2f mm xmd %.2f xs %.2f um vs %.1f vhat %.1f um/s Fe %.2e fs %.2e um %.3f fhs %.2e fhat %.2e\n", cs.effort(0), t,
                  master.true_position()(0) * 1e3, xmd(0) * 1e6, xs(0) * 1e6, slave.true_velocity()(0) * 1e6,
                  sc.estimator().velocity()(0) * 1e6, slave.contact_force_N()(0), sc.outgoing(slave.measure()).force(0),
                  master.applied_force_N()(0), slave.hysteresis_force_N()(0), sc.estimator().hysteresis_N()(0));
    }
    const double fs = sc.outgoing(slave.measure()).force(0), fe = slave.contact_force_N()(0);
    if (su.primary_fault) {
      if (r.fault_injected_sample == 0 && t + kDt >= su.primary_fault->t_s) r.fault_injected_sample = static_cast<std::uint64_t>(k + 1);
      if (t + kDt >= su.primary_fault->t_s && t < su.primary_fault->t_s + 0.1) r.spike_N = std::max(r.spike_N, std::abs(fs - fe));
      if (t > 3.0 && t + kDt < su.primary_fault->t_s) r.max_abs_fs_minus_fe_before = std::max(r.max_abs_fs_minus_fe_before, std::abs(fs - fe));
    }
    if (t > su.hold_t0 && t < su.hold_t1) {  // contact hold window
      r.hold_fs_N += fs;
      r.hold_fe_N += fe;
      r.hold_um_N += cm.effort(0);
      if (env) r.hold_press_m += xmd(0) - env->params().surface_m;
      ++nh;
    }
    if (env && env->penetration_m(xs) > 0.0) r.last_contact_s = t;
    if (t >= su.after_s) r.max_err_after_m = std::max(r.max_err_after_m, std::abs((xs - xmd)(0)));
  }
  r.rms_err_m = ne ? std::sqrt(se / ne) : 0;
  r.hold_v_rms = nv ? std::sqrt(sv / nv) : 0;
  if (nh) {
    r.hold_fs_N /= nh;
    r.hold_fe_N /= nh;
    r.hold_um_N /= nh;
    r.hold_press_m /= nh;
    r.hold_ratio = r.hold_um_N / r.hold_fs_N;
  }
  if (r.max_slave_abs_m >= 99e-6 || r.max_master_v > 2.0) r.diverged = true;
  return r;
}

Vec3 free_space_ref(double t) {
  // ±72 mm at 0.5 Hz on x (-> ±60 µm on the slave, fig. 13), a smaller 0.3 Hz motion on y.
  const double ramp = std::min(1.0, t / 1.0);
  return Vec3(0.072 * ramp * std::sin(2 * std::numbers::pi * 0.5 * t), 0.024 * ramp * std::sin(2 * std::numbers::pi * 0.3 * t), 0.0);
}

Vec3 contact_ref(double t) {
  // Approach, press and hold (3–6 s) beyond the object at +20 µm (master 24 mm), release.
  double x;
  if (t < 1.0) x = 0.0;
  else if (t < 3.0) x = 0.072 * (t - 1.0) / 2.0;
  else if (t < 6.0) x = 0.072;
  else if (t < 8.0) x = 0.072 * (1.0 - (t - 6.0) / 2.0);
  else x = 0.0;
  return Vec3(x, 0, 0);
}

TEST(Passivity, FreeSpaceSlaveFollowsTheScaledMaster) {
  Scenario su;
  su.hand_ref = free_space_ref;
  const Result r = run(su);
  std::printf("[passivity] free space, no delay: slave peak |x| %.1f um, tracking rms %.3f um, max %.3f um, "
              "master peak force %.3f N\n",
              r.max_slave_abs_m * 1e6, r.rms_err_m * 1e6, r.max_err_m * 1e6, r.max_um_N);
  EXPECT_FALSE(r.diverged);
  EXPECT_GT(r.max_slave_abs_m, 50e-6);  // the ±60 µm motion of fig. 13
  // "Almost perfect" (fig. 13): master and slave curves coincide at the plot's scale (±60 µm over
  // ~10 cm of paper): a line width ≈ 1 % of the range. Bound: rms ≤ 1 µm (1.7 % of the amplitude).
  EXPECT_LT(r.rms_err_m, 1e-6);
  EXPECT_LT(r.max_um_N, 0.2);  // free space: the operator feels only the 0.1 N·s/m damping
}

TEST(Passivity, ContactForceIsFedBackWithTheSignAndScaleOfAf) {
  Scenario su;
  su.hand_ref = contact_ref;
  su.contact = plant::ContactParams{};
  const Result r = run(su);
  const double KeAf = 10.0 * 1e3;
  // Static bound: δ = K_s λ Δ/(k_e + K_s λ) with Δ ≤ 80 mm / a_x − 20 µm = 46.7 µm -> 0.46 µm;
  // dynamic: at impact the sliding term pushes with K_s ẋ_md ≤ 10 · 30 µm/s = 3e-4 N -> 3 µm.
  std::printf("[passivity] contact: max indentation %.3f um; hold: Fe %.3e N, f_s %.3e N, master force %.3f N, "
              "ratio u_m/f_s %.1f (−K_e·a_f = %.0f), master peak force %.3f N, contact breaks in hold %d\n",
              r.max_pen_m * 1e6, r.hold_fe_N, r.hold_fs_N, r.hold_um_N, r.hold_ratio, -KeAf, r.max_um_N,
              r.contact_breaks);
  EXPECT_FALSE(r.diverged);
  EXPECT_GT(r.hold_fe_N, 0.0);
  EXPECT_GT(r.hold_fs_N, 0.0);                              // slave pushes +x: f_s > 0
  EXPECT_LT(r.hold_um_N, 0.0);                              // the operator is pushed back (−x)
  EXPECT_NEAR(r.hold_ratio, -KeAf, 0.05 * KeAf);            // scale K_e·a_f (damping is ~0 at rest)
  EXPECT_NEAR(r.hold_fs_N, r.hold_fe_N, 0.3 * r.hold_fe_N + 2e-5);
  EXPECT_LT(r.max_pen_m, 4e-6);
  EXPECT_EQ(r.contact_breaks, 0);  // a steady press, no bouncing
}

// Press 20 µm into the object (master at a_x·40 µm = 48 mm against the surface at 20 µm) from 3 s,
// hold to 9 s, retreat to 0 by 10 s. A stiff grip keeps the master where the hand puts it.
Vec3 press_ref(double t) {
  const double xp = 1.2e3 * 40e-6;
  double x = 0.0;
  if (t < 1.0) x = 0.0;
  else if (t < 3.0) x = xp * (t - 1.0) / 2.0;
  else if (t < 9.0) x = xp;
  else if (t < 10.0) x = xp * (1.0 - (t - 9.0));
  return Vec3(x, 0, 0);
}

TEST(Passivity, StaticContactForceIsFeltAndReleaseRecoversPromptly) {
  Scenario su;
  su.hand_ref = press_ref;
  su.contact = plant::ContactParams{};
  su.k_hand = 2000.0;  // 0.1 mm of grip deflection per 0.2 N rendered
  su.b_hand = 30.0;
  su.hold_t0 = 7.0;  // settled: 4 s into the hold
  su.hold_t1 = 9.0;
  su.duration_s = 13.0;
  // Release = the last contact; the bound is checked from 1 s after it (computed below).
  Result r = run(su);
  ASSERT_GT(r.last_contact_s, 9.0);
  su.after_s = r.last_contact_s + 1.0;
  r = run(su);  // deterministic: the same run, now with the window
  const double KeAf = 1e4;
  std::printf("[passivity] static press %.2f um into the object (held 3-9 s; mean 7-9 s): Fe %.3e N, f_s %.3e N, "
              "master renders %.4f N vs -K_e a_f Fe = %.4f N (error %.1f %%); released at %.3f s, max |x_s - x_md| "
              "from 1 s after release %.3f um\n",
              r.hold_press_m * 1e6, r.hold_fe_N, r.hold_fs_N, r.hold_um_N, -KeAf * r.hold_fe_N,
              100.0 * (r.hold_um_N / (-KeAf * r.hold_fe_N) - 1.0), r.last_contact_s, r.max_err_after_m * 1e6);
  EXPECT_FALSE(r.diverged);
  EXPECT_NEAR(r.hold_press_m, 20e-6, 1e-6);
  EXPECT_GT(r.hold_fe_N, 1e-5);  // a real static force: K_s λ Δ ≈ 2e-5 N
  EXPECT_NEAR(r.hold_um_N, -KeAf * r.hold_fe_N, 0.1 * KeAf * r.hold_fe_N);
  EXPECT_LT(r.max_err_after_m, 2e-6);

  // Before (reported): the fixed 4e-5 N band, no drift tracking, λ = 0.1 everywhere.
  su.slave_tweak = [](PassivitySlaveParams& sp) {
    sp.estimator.redundant_force.zero_band_N = 4e-5;
    sp.estimator.redundant_force.drift_tracking_hz = 0;
    sp.lambda_free = 0;
    sp.surface_memory_s = 0;
  };
  const Result old = run(su);
  std::printf("[passivity] same press with the fixed band, no drift tracking, lambda 0.1 everywhere: Fe %.3e N, "
              "master renders %.4f N vs %.4f N; max |x_s - x_md| from 1 s after release %.3f um\n",
              old.hold_fe_N, old.hold_um_N, -KeAf * old.hold_fe_N, old.max_err_after_m * 1e6);
}

TEST(Passivity, PrimarySensorFaultSwitchesToSecondary) {
  Scenario su;
  su.hand_ref = contact_ref;
  su.contact = plant::ContactParams{};
  su.primary_fault = plant::FaultSpec{plant::FaultKind::BiasJump, 4.5, std::numeric_limits<double>::infinity(), 5e-4};
  const Result r = run(su);
  ASSERT_TRUE(r.fault_sample.has_value());
  const long lag = static_cast<long>(*r.fault_sample) - static_cast<long>(r.fault_injected_sample);
  std::printf("[passivity] primary bias jump 5e-4 N injected at sample %llu, detected at sample %llu (lag %ld); "
              "max |f_s - Fe| within 100 ms %.2e N (before the fault %.2e N)\n",
              static_cast<unsigned long long>(r.fault_injected_sample), static_cast<unsigned long long>(*r.fault_sample),
              lag, r.spike_N, r.max_abs_fs_minus_fe_before);
  EXPECT_GE(lag, 0);
  EXPECT_LE(lag, 2);
  // The 5e-4 N jump never reaches f_s; what remains is the sensor switch through the smoothing
  // filter: bounded by 5e-5 N (≈3σ capacitive noise + primary drift/quantisation), 10 % of the fault.
  EXPECT_LT(r.spike_N, 5e-5);
  EXPECT_FALSE(r.diverged);
}

TEST(Passivity, DelayOutcomeIsReported) {
  // Not asserted: the scheme has no delay compensation (the paper names wave variables as the fix).
  for (int d : {10, 100}) {
    for (int contact = 0; contact < 2; ++contact) {
      Scenario su;
      su.delay = d;
      su.hand_ref = contact ? contact_ref : free_space_ref;
      if (contact) su.contact = plant::ContactParams{};
      const Result r = run(su);
      const char* verdict = r.diverged ? "DIVERGED"
                            : (contact && (r.contact_breaks > 0 || r.hold_v_rms > 5e-3)) ? "LIMIT CYCLE (bouncing on the object)"
                                                                                         : "stable";
      std::printf("[passivity] one-way delay %3d ms, %s: %s; slave peak %.1f um, tracking rms %.2f um (vs undelayed "
                  "master), max indentation %.2f um, contact breaks in hold %d, master speed rms in hold %.1f mm/s, "
                  "master peak force %.2f N\n",
                  d, contact ? "contact   " : "free space", verdict, r.max_slave_abs_m * 1e6, r.rms_err_m * 1e6,
                  r.max_pen_m * 1e6, r.contact_breaks, r.hold_v_rms * 1e3, r.max_um_N);
    }
  }
  SUCCEED();
}

TEST(Passivity, InvalidRemoteHoldsAndRendersNothing) {
  PassivitySlaveParams sp;
  PassivitySlave sc(sp);
  plant::MmsPlant slave(sp.model);
  core::RemoteView none;
  for (int k = 0; k < 2000; ++k) slave.step(sc.step(slave.measure(), none, kDt), Vec3::Zero(), kDt);
  EXPECT_LT(slave.true_position().cwiseAbs().maxCoeff(), 0.5e-6);
  PassivityMaster mc(PassivityMasterParams{});
  core::Measurement m;
  m.velocity = Vec3(0.1, 0, 0);
  core::RemoteView bad;
  bad.force = Vec3(1, 1, 1);  // not valid: must be ignored
  EXPECT_NEAR(mc.step(m, bad, kDt).effort(0), -0.01, 1e-12);  // only the damping
  EXPECT_NEAR(mc.outgoing(m).wave(0), 0.1, 1e-12);             // r_m = λ·0 + ẋ
}

TEST(Passivity, ReEngagementKeepsTheHysteresisCopy) {
  // The node resets the controller on (re-)engagement; the stage's hysteresis state persists, so
  // the compensator's copy must too (docs/schemes.md, "through teleop run").
  PassivitySlaveParams sp;
  PassivitySlave sc(sp);
  plant::MmsPlant slave(sp.model);
  core::RemoteView rv;
  rv.valid = true;
  for (int k = 0; k < 1500; ++k) {  // drive the slave to +30 um: the Dahl state leaves zero
    rv.position = Vec3(0.036 * std::min(1.0, k / 1000.0), 0, 0);
    rv.velocity = Vec3(k < 1000 ? 0.036 : 0.0, 0, 0);
    slave.step(sc.step(slave.measure(), rv, kDt), Vec3::Zero(), kDt);
  }
  const Vec3 before = sc.estimator().hysteresis_N();
  ASSERT_GT(std::abs(before(0)), 1e-5);
  EXPECT_NEAR(sc.estimator().hysteresis_N()(0), slave.hysteresis_force_N()(0), 1e-6);
  sc.reset();
  EXPECT_EQ(sc.estimator().hysteresis_N()(0), before(0));
  for (int k = 0; k < 2000; ++k) slave.step(sc.step(slave.measure(), rv, kDt), Vec3::Zero(), kDt);
  EXPECT_NEAR(slave.true_position()(0), 30e-6, 1.5e-6);  // no offset after re-engagement
}

TEST(Passivity, ValidationNamesTheKey) {
  PassivitySlaveParams sp;
  sp.a_x = 0;
  try {
    PassivitySlave s(sp);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "a_x");
  }
  sp = PassivitySlaveParams{};
  sp.model.damping_ratio = 0;
  EXPECT_THROW(PassivitySlave{sp}, core::ParamError);
  PassivityMasterParams mp;
  mp.a_f = -1;
  EXPECT_THROW(PassivityMaster{mp}, core::ParamError);
}

}  // namespace
}  // namespace teleop::control
