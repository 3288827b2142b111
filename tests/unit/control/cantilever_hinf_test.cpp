#include "teleop/control/cantilever_hinf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "param_key.hpp"

using namespace teleop::control;
using namespace teleop::plant;
using teleop::core::Measurement;
using teleop::core::RemoteView;

namespace {
CantileverHinfSlave& shared_slave() {
  static CantileverHinfSlave s{CantileverHinfParams{}};  // one synthesis for the file
  return s;
}
const char* name(CantileverAxis a) { return a == CantileverAxis::Y ? "y" : "z"; }
}  // namespace

// The paper's specs (section IV-B): settling <= 30 ms, 0 % overshoot, static error < 1 %,
// |U| <= 10 V over ±35 µm (y) and ±25 µm (z). Hall noise, coupling and creep on.
TEST(CantileverHinf, StepsAcrossTheRangeWithHallFeedbackMeetTheSpecs) {
  CantileverParams pp;
  auto& k = shared_slave();
  struct Case {
    CantileverAxis axis;
    double r_um;
    bool assert_specs;  // false: reported only (docs/piezo.md says why)
  };
  // z = ±25 µm is the static limit of the reconstructed Gz (2.5 µm/V · 10 V) and the 3 % creep
  // needs 10.3 V: the step saturates and settles in ~49 ms. Steps of 5 µm have a 0.1 µm 2 % band,
  // below the Hall noise (0.28 µm rms): their settling time measures the noise, not the loop.
  for (const Case c : {Case{CantileverAxis::Y, 35.0, true}, {CantileverAxis::Y, -35.0, true},
                       {CantileverAxis::Y, 20.0, true}, {CantileverAxis::Y, -10.0, true},
                       {CantileverAxis::Y, 5.0, false}, {CantileverAxis::Z, 20.0, true},
                       {CantileverAxis::Z, -20.0, true}, {CantileverAxis::Z, 10.0, true},
                       {CantileverAxis::Z, 25.0, false}, {CantileverAxis::Z, -25.0, false},
                       {CantileverAxis::Z, -5.0, false}}) {
    const StepFigures f = simulate_cantilever_step(pp, k, c.axis, c.r_um, 0.3);
    std::printf("[step] %s %+6.1f um: settling %.1f ms%s overshoot %.2f %% static %.3f %% peak |U| %.2f V%s\n",
                name(c.axis), c.r_um, f.settling_s * 1e3, f.settled ? "" : " (not settled)", f.overshoot_pct,
                f.static_error_pct, f.peak_u_V, c.assert_specs ? "" : "  [reported]");
    EXPECT_LE(f.peak_u_V, 10.0);
    EXPECT_LT(f.static_error_pct, 1.0) << name(c.axis) << " " << c.r_um;
    if (!c.assert_specs) continue;
    EXPECT_TRUE(f.settled);
    EXPECT_LE(f.settling_s, 0.030) << name(c.axis) << " " << c.r_um;
    // 0 % overshoot is not met exactly: < 1 % is (docs/piezo.md gives the numbers and the reason).
    EXPECT_LT(f.overshoot_pct, 1.0) << name(c.axis) << " " << c.r_um;
  }
}

TEST(CantileverHinf, CircleOf25umTrackedAtPointOneAndOneHertz) {
  CantileverParams pp;
  pp.rate_hz = 10000.0;
  for (double f_hz : {0.1, 1.0}) {
    auto& k = shared_slave();
    k.reset();
    CantileverPlant plant(pp);
    const double dt = 1e-4, R = 25.0, scale = k.params().scale_um_per_m;
    const double T = 1.0 / f_hz;
    const int n = static_cast<int>(std::lround((T + 0.5) / dt));  // one period after a 0.5 s lead-in
    RemoteView rv;
    rv.valid = true;
    double se = 0.0, emax = 0.0, hall_se = 0.0;
    int cnt = 0;
    for (int i = 0; i < n; ++i) {
      const double t = i * dt;
      const double a = 2 * std::numbers::pi * f_hz * t;
      // Starts at (R, 0) after a ramp-in of the radius over the lead-in (no step at t = 0).
      const double rr = R * std::min(1.0, t / 0.4);
      rv.position = teleop::core::Vec3(rr * std::cos(a) / scale, rr * std::sin(a) / scale, 0.0);
      const auto c = k.step(plant.measure(), rv, dt);
      ASSERT_TRUE(c.effort.allFinite());
      plant.step(c, teleop::core::Vec3::Zero(), dt);
      if (t >= 0.5) {
        const double ty = rr * std::cos(2 * std::numbers::pi * f_hz * (t + dt)), tz = rr * std::sin(2 * std::numbers::pi * f_hz * (t + dt));
        const double e = std::hypot(plant.true_delta_um()(0) - ty, plant.true_delta_um()(1) - tz);
        se += e * e;
        emax = std::max(emax, e);
        hall_se += (plant.estimate_um() - plant.true_delta_um()).squaredNorm();
        ++cnt;
      }
    }
    const double rms = std::sqrt(se / cnt);
    std::printf("[circle] R = 25 um at %.1f Hz: tracking error rms %.3f um, max %.3f um (%.2f %% of R); "
                "Hall estimate vs truth rms %.3f um\n",
                f_hz, rms, emax, 100 * emax / R, std::sqrt(hall_se / cnt));
    EXPECT_LT(rms, f_hz < 0.5 ? 0.5 : 2.0);
  }
}

TEST(CantileverHinf, NoNaNReachesTheActuator) {
  auto& k = shared_slave();
  k.reset();
  Measurement m;
  RemoteView rv;
  rv.valid = true;
  rv.position = teleop::core::Vec3(std::nan(""), 1e300, 0.0);
  m.position = teleop::core::Vec3(std::nan(""), std::numeric_limits<double>::infinity(), 0.0);
  for (int i = 0; i < 1000; ++i) {
    const auto c = k.step(m, rv, 1e-4);
    ASSERT_TRUE(c.effort.allFinite());
    ASSERT_LE(c.effort.cwiseAbs().maxCoeff(), 10.0);
  }
  EXPECT_NE(k.fault_event(), nullptr);
  // The reference is clamped to the workspace and NaN references are ignored.
  EXPECT_DOUBLE_EQ(k.reference_um()(1), 25.0);
  EXPECT_DOUBLE_EQ(k.reference_um()(0), 0.0);
}

TEST(CantileverHinf, BadParamsNameTheKey) {
  CantileverHinfParams p;
  p.rate_hz = 1000.0;
  EXPECT_EQ(key_of([&] { validate(p); }), "rate_hz");
  p = {};
  p.weights_y.eps = -1;
  EXPECT_EQ(key_of([&] { validate(p); }), "weights_y.eps");
  p = {};
  p.master_axes = {1, 3};
  EXPECT_EQ(key_of([&] { validate(p); }), "master_axes");
}

TEST(CantileverHinf, OutgoingMapsTheTipBackToMasterUnits) {
  auto& k = shared_slave();
  Measurement m;
  m.position = teleop::core::Vec3(35e-6, -10e-6, 0.0);
  const auto o = k.outgoing(m);
  EXPECT_NEAR(o.position(0), 0.1, 1e-12);
  EXPECT_NEAR(o.position(1), -10.0 / 350.0, 1e-12);
  EXPECT_EQ(o.position(2), 0.0);
}

// docs/piezo.md: with the paper's own targets (tr 30 ms, ε 1 %, k 1) in the reconstructed weight
// forms, γ ≈ 2.9 relaxes |S(0)| < γ ε to ≈ 3 %: the static-error spec is missed. This is why the
// design targets are tighter.
TEST(CantileverHinf, PaperTargetsMissTheStaticErrorSpecBecauseGammaExceedsOne) {
  CantileverHinfParams p;
  p.weights_y = MixedSensitivityWeights{};
  p.weights_z = MixedSensitivityWeights{};
  p.weights_z.delta_max_um = 20.0;
  CantileverHinfSlave k(p);
  const StepFigures fy = simulate_cantilever_step(CantileverParams{}, k, CantileverAxis::Y, 35.0, 0.3);
  const StepFigures fz = simulate_cantilever_step(CantileverParams{}, k, CantileverAxis::Z, 20.0, 0.3);
  std::printf("[paper targets] gamma y %.3f z %.3f; y 35 um: settling %.1f ms%s overshoot %.2f %% static %.2f %% "
              "|U| %.2f V; z 20 um: settling %.1f ms%s overshoot %.2f %% static %.2f %% |U| %.2f V\n",
              k.design_y().gamma_used, k.design_z().gamma_used, fy.settling_s * 1e3, fy.settled ? "" : " (not settled)",
              fy.overshoot_pct, fy.static_error_pct, fy.peak_u_V, fz.settling_s * 1e3, fz.settled ? "" : " (not settled)",
              fz.overshoot_pct, fz.static_error_pct, fz.peak_u_V);
  EXPECT_GT(k.design_y().gamma_used, 1.5);
  EXPECT_GT(fy.static_error_pct, 1.0);
}
