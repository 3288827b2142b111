// Path-length Dahl model (plant/dahl.hpp): the first-order form's loop keeps its direction and grows
// monotonically with the stroke up to saturation; the second-order form with the printed coefficients
// rings (documented); loops are steady over many cycles, unlike the printed form of eq. 8 integrated
// literally; branch equilibria and rate independence.
#include "teleop/plant/dahl.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "teleop/core/error.hpp"

namespace teleop::plant {
namespace {

constexpr double kPi = std::numbers::pi;

// Loop width of output vs x at x = 0: output at the upward crossing minus at the downward one.
struct LoopProbe {
  double prev_x = 0.0, prev_h = 0.0;
  double up = 0.0, down = 0.0;
  bool have = false;
  void add(double x, double h) {
    if (have && prev_x < 0.0 && x >= 0.0) up = prev_h + (h - prev_h) * (-prev_x) / (x - prev_x);
    if (have && prev_x > 0.0 && x <= 0.0) down = prev_h + (h - prev_h) * (prev_x) / (prev_x - x);
    prev_x = x;
    prev_h = h;
    have = true;
  }
  double width() const { return std::abs(up - down); }
  /// Signed: > 0 when the displacement lags the input (counter-clockwise loop of fig. 5, x_h = −H·w).
  double lag_width() const { return down - up; }
};

// Width of the loop in cycle `c` for a sine of amplitude X at f Hz, stepping dt.
double width_after_cycles(DahlHysteresis& d, double X, double f, int cycles, double dt) {
  LoopProbe probe;
  const int n = static_cast<int>(std::round(cycles / f / dt));
  for (int k = 1; k <= n; ++k) {
    const double t = k * dt;
    const double v = X * 2 * kPi * f * std::cos(2 * kPi * f * (t - 0.5 * dt));  // mid-step velocity
    d.step(v, dt);
    probe.add(X * std::sin(2 * kPi * f * t), d.output_m());
  }
  return probe.width();
}

// Signed loop width of x_h at x = 0 in the last of `cycles` cycles of a 1 Hz sine of amplitude X.
double lag_width(const DahlParams& p, double X, int cycles = 12) {
  DahlHysteresis d(p);
  const double dt = 1e-4;
  LoopProbe probe;
  // Ends a quarter cycle past `cycles`; the window (the last 1.25 cycles) holds one crossing each way.
  const int n = static_cast<int>(std::round((cycles + 0.25) / dt));
  for (int k = 1; k <= n; ++k) {
    const double t = k * dt;
    d.step(X * 2 * kPi * std::cos(2 * kPi * (t - 0.5 * dt)), dt);
    if (k > n - static_cast<int>(std::round(1.25 / dt))) probe.add(X * std::sin(2 * kPi * t), d.output_m());
  }
  return probe.lag_width();
}

const double kStrokes_m[] = {10e-6, 20e-6, 40e-6, 60e-6, 80e-6, 100e-6};

TEST(Dahl, FirstOrderLoopKeepsDirectionAndGrowsMonotonicallyToSaturation) {
  const DahlParams p;  // default: first order, ℓ = 35 µm, H = 12 µm
  ASSERT_EQ(p.form, DahlForm::FirstOrder);
  double prev = 0.0;
  std::printf("[dahl] first order, 1 Hz: loop width at x=0 (+ = displacement lags):");
  for (double X : kStrokes_m) {
    const double w = lag_width(p, X);
    std::printf(" ±%.0f um: %.2f um;", X * 1e6, w * 1e6);
    const double r = X / p.length_scale_m;  // closed form of the steady loop
    EXPECT_NEAR(w, 2 * p.output_scale_m * (1 - (1 + std::tanh(r)) * std::exp(-r)), 1e-3 * p.output_scale_m);
    EXPECT_GT(w, prev) << "stroke " << X;  // same direction, monotone growth
    prev = w;
  }
  std::printf(" saturated %.2f um\n", 2 * DahlHysteresis(p).saturated_half_height_m() * 1e6);
  EXPECT_GT(lag_width(p, 10e-6), 0.0);
  EXPECT_GT(prev, 0.85 * 2 * p.output_scale_m);  // at the ±100 µm travel the loop is near saturation (89 %)
  EXPECT_LT(lag_width(p, 1e-3), 2 * p.output_scale_m + 1e-12);
}

TEST(Dahl, SecondOrderFormWithPrintedCoefficientsRingsAndFlipsDirection) {
  // Why the default is first order: the printed a1 = 0.082 makes the path dynamics a resonator.
  const DahlParams p = DahlParams::second_order_path();
  double wmin = 1, wmax = -1;
  bool monotone = true;
  double prev = -1;
  std::printf("[dahl] second order (printed a1 a2 b0 b1, l = 20 um):");
  for (double X : kStrokes_m) {
    const double w = lag_width(p, X);
    std::printf(" ±%.0f um: %.2f um;", X * 1e6, w * 1e6);
    wmin = std::min(wmin, w);
    wmax = std::max(wmax, w);
    monotone = monotone && w > prev;
    prev = w;
  }
  std::printf("\n");
  EXPECT_LT(wmin, 0.0);  // direction changes with the stroke
  EXPECT_GT(wmax, 0.0);
  EXPECT_FALSE(monotone);
  // ... and its swing exceeds the stated saturated height at some stroke
  EXPECT_GT(wmax, 2 * DahlHysteresis(p).saturated_half_height_m());
}

TEST(Dahl, LoopDoesNotDecayOverManyCycles) {
  DahlParams p = DahlParams::second_order_path();
  DahlHysteresis d(p);
  // Per cycle the transient contracts by e^{-a1/2 · 240 µm/ℓ} = 0.61; by cycle 10 it is < 1 %.
  const double w10 = width_after_cycles(d, 60e-6, 1.0, 10, 1e-4);
  const double w50 = width_after_cycles(d, 60e-6, 1.0, 40, 1e-4);  // cycles 11..50
  const double w200 = width_after_cycles(d, 60e-6, 1.0, 150, 1e-4);  // cycles 51..200
  std::printf("[dahl] path-length form: loop width at x=0 after 10 cycles %.3f um, 50: %.3f um, 200: %.3f um\n",
              w10 * 1e6, w50 * 1e6, w200 * 1e6);
  EXPECT_GT(w10, 2 * d.saturated_half_height_m());  // a real loop
  EXPECT_NEAR(w50, w10, 0.01 * w10);                // and it stays
  EXPECT_NEAR(w200, w10, 0.01 * w10);
}

TEST(Dahl, DisplacementNeverMovesAgainstTheInputAfterAReversal) {
  // Input u up to saturation, then small steps back: u + x_h must move with u at every step.
  const DahlParams p;
  DahlHysteresis d(p);
  for (int k = 0; k < 1000; ++k) d.step(1e-4, 1e-3);  // 100 µm up: saturated
  double prev = 100e-6 + d.output_m();
  double u = 100e-6;
  for (int k = 0; k < 200; ++k) {
    d.step(-1e-6 / 1e-3, 1e-3);  // 1 µm steps down
    u -= 1e-6;
    const double x = u + d.output_m();
    EXPECT_LT(x, prev) << "step " << k;
    prev = x;
  }
}

TEST(Dahl, FirstOrderLoopDoesNotDecay) {
  const DahlParams p;
  DahlHysteresis d(p);
  const double w10 = width_after_cycles(d, 60e-6, 1.0, 10, 1e-4);
  const double w200 = width_after_cycles(d, 60e-6, 1.0, 190, 1e-4);
  EXPECT_GT(w10, 0.5 * 2 * d.saturated_half_height_m());
  EXPECT_NEAR(w200, w10, 1e-3 * w10);
}

TEST(Dahl, PrintedFormIntegratedLiterallyLosesItsLoop) {
  // The flagged literal reading of eq. 8: y' = A_h(sgn) y + B_h·1 in x, y2 = dq/dx continuous in time.
  const DahlParams p = DahlParams::second_order_path();
  double q = 0.0, y2 = 0.0;
  LoopProbe first, last;
  const double X = 60e-6, dt = 1e-4;
  for (int k = 1; k <= 50 * 10000; ++k) {
    const double t = k * dt;
    const double v = X * 2 * kPi * std::cos(2 * kPi * (t - 0.5 * dt));
    const double sg = v > 0 ? 1.0 : -1.0;
    const double dx = v * dt / p.length_scale_m;
    const double dq = y2 * dx;
    const double dy2 = (-p.a2 * q - p.a1 * sg * y2 + 1.0) * dx;
    q += dq;
    y2 += dy2;
    const double h = p.b1 * q + p.b0 * sg * y2;
    (k <= 3 * 10000 ? first : last).add(X * std::sin(2 * kPi * t), h);
  }
  std::printf("[dahl] printed form: width after 3 cycles %.4f, after 50 cycles %.6f (Dahl units)\n",
              first.width(), last.width());
  EXPECT_LT(last.width(), 0.05 * first.width());
}

TEST(Dahl, BranchEquilibriumIsPlusMinusB1OverA2) {
  DahlParams p = DahlParams::second_order_path();
  DahlHysteresis d(p);
  for (int k = 0; k < 80000; ++k) d.step(1e-4, 1e-3);  // 8 mm = 400 path units: e^-16 residual
  EXPECT_NEAR(d.output_m(), -p.output_scale_m * p.b1 / p.a2, 1e-3 * p.output_scale_m);
  for (int k = 0; k < 80000; ++k) d.step(-1e-4, 1e-3);
  EXPECT_NEAR(d.output_m(), p.output_scale_m * p.b1 / p.a2, 1e-3 * p.output_scale_m);
}

TEST(Dahl, FirstOrderBranchEquilibriumIsPlusMinusH) {
  DahlParams p;
  DahlHysteresis d(p);
  for (int k = 0; k < 10000; ++k) d.step(1e-4, 1e-3);  // 1 mm = 40 path units
  EXPECT_NEAR(d.output_m(), -p.output_scale_m, 1e-9 * p.output_scale_m);
  for (int k = 0; k < 10000; ++k) d.step(-1e-4, 1e-3);
  EXPECT_NEAR(d.output_m(), p.output_scale_m, 1e-9 * p.output_scale_m);
}

TEST(Dahl, RateIndependent) {
  for (const DahlParams& p : {DahlParams{}, DahlParams::second_order_path()}) {
    DahlHysteresis slow(p), fast(p);
    const double ws = width_after_cycles(slow, 60e-6, 0.1, 4, 1e-3);
    const double wf = width_after_cycles(fast, 60e-6, 10.0, 4, 1e-6);
    EXPECT_NEAR(ws, wf, 0.01 * ws);
  }
}

TEST(Dahl, ExactStepMatchesRk4Rate) {
  for (const DahlParams& p : {DahlParams{}, DahlParams::second_order_path()}) {
  DahlHysteresis a(p), b(p);
  Eigen::Vector2d w = Eigen::Vector2d::Zero();
  const double v = 3e-4, dt = 1e-3;
  for (int k = 0; k < 100; ++k) {
    const int n = 100;
    const double h = dt / n;
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector2d k1 = b.rate(w, v), k2 = b.rate(w + 0.5 * h * k1, v), k3 = b.rate(w + 0.5 * h * k2, v),
                            k4 = b.rate(w + h * k3, v);
      w += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    a.step(v, dt);
  }
  EXPECT_NEAR(a.state()(0), w(0), 1e-9);
  EXPECT_NEAR(a.state()(1), w(1), 1e-9);
  }
}

TEST(Dahl, DisabledGivesNothing) {
  DahlParams p;
  p.enabled = false;
  DahlHysteresis d(p);
  d.step(1e-3, 1.0);
  EXPECT_EQ(d.output_m(), 0.0);
}

TEST(Dahl, BadParamsNameTheKey) {
  DahlParams p;
  p.a2 = -1;  // validated for either form (the YAML may switch forms)
  try {
    DahlHysteresis d(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "hysteresis.a2");
  }
  p = DahlParams{};
  p.length_scale_m = 0;
  EXPECT_THROW(DahlHysteresis{p}, core::ParamError);
  p = DahlParams{};
  p.output_scale_m = 0.6 * p.length_scale_m;  // 2H > ℓ: would move against the input
  try {
    DahlHysteresis d(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "hysteresis.output_scale_m");
  }
}

}  // namespace
}  // namespace teleop::plant
