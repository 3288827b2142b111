#include "teleop/control/hinf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <Eigen/SVD>

#include "param_key.hpp"
#include "teleop/core/error.hpp"
#include "teleop/control/cantilever_hinf.hpp"
#include "teleop/plant/cantilever.hpp"

using namespace teleop::control;
using namespace teleop::plant;

namespace {
MixedSensitivityWeights weights_for(CantileverAxis axis) {
  return design_weights(axis == CantileverAxis::Y ? 35.0 : 20.0);
}
void print_design(const char* name, const HinfDesign& d) {
  std::printf("[hinf] %s: gamma_min %.4f gamma_used %.4f order %d iterations %d rcond %.2e %.2e %.2e %.2e\n", name,
              d.gamma_min, d.gamma_used, d.order, d.iterations, d.rcond[0], d.rcond[1], d.rcond[2], d.rcond[3]);
  std::printf("[hinf] %s controller poles:", name);
  for (Eigen::Index i = 0; i < d.controller_poles.size(); ++i)
    std::printf(" (%.4g%+.4gj)", d.controller_poles(i).real(), d.controller_poles(i).imag());
  std::printf("\n");
}
}  // namespace

TEST(Hinf, SynthesizedLoopIsStableAndMeetsGammaOnADenseGrid) {
  for (auto axis : {CantileverAxis::Y, CantileverAxis::Z}) {
    const StateSpace G = cantilever_model(axis, CantileverForm::Reconstructed);
    const HinfDesign d = synthesize_hinf(G, weights_for(axis));
    print_design(axis == CantileverAxis::Y ? "y" : "z", d);
    EXPECT_EQ(d.order, 7);
    EXPECT_LT(d.closed_loop_poles.real().maxCoeff(), 0.0);
    const double norm = hinf_norm_on_grid(d.closed_loop, log_grid(1e-4, 1e7, 40000));
    std::printf("[hinf] grid norm %.4f vs gamma_used %.4f\n", norm, d.gamma_used);
    EXPECT_LE(norm, 1.01 * d.gamma_used);
    EXPECT_GT(norm, 0.5 * d.gamma_min);  // the bound is not vacuous
  }
}


TEST(Hinf, WeightsAreEq16To18InBothForms) {
  MixedSensitivityWeights w;  // the paper's numbers: tr 30 ms, ε 1 %, k 1; tr_b 10 ms, ε_b 2 %
  // Reconstructed: |1/W1(0)| = ε, |1/W1(∞)| = k.
  EXPECT_NEAR(1.0 / std::abs(frequency_response(weight_w1(w), 0.0)(0, 0)), 0.01, 1e-12);
  EXPECT_NEAR(1.0 / std::abs(frequency_response(weight_w1(w), 1e9)(0, 0)), 1.0, 1e-6);
  // W1W3 = W1 · W3 has 1/(W1W3)(0) = ε_b.
  const auto w13 = frequency_response(weight_w1(w), 0.0)(0, 0) * frequency_response(weight_w3(w), 0.0)(0, 0);
  EXPECT_NEAR(1.0 / std::abs(w13), 0.02, 1e-12);
  EXPECT_NEAR(weight_w2(w), 3.5, 1e-12);  // δmax/Umax: |KS| <= γ Umax/δmax
  w.form = WeightForm::Printed;            // as printed: DC gain tr/ε = 3 (300 % static error)
  EXPECT_NEAR(1.0 / std::abs(frequency_response(weight_w1(w), 0.0)(0, 0)), 3.0, 1e-12);
  EXPECT_NEAR(weight_w2(w), 10.0 / 35.0, 1e-12);
}

TEST(Hinf, InfeasibleWeightsAreAClearError) {
  // The printed Gy has a RHP zero at +30 rad/s: |W1 S|(30) = |W1(30)| whatever the controller, so
  // γ >= |W1(j30)| ≈ 4.2 for the paper's W1: with gamma_max = 2 there is no solution.
  const StateSpace G = cantilever_model(CantileverAxis::Y, CantileverForm::Printed);
  MixedSensitivityWeights w;
  HinfOptions o;
  o.gamma_max = 2.0;
  EXPECT_EQ(key_of([&] { synthesize_hinf(G, w, o, "y."); }), "y.weights");
  try {
    synthesize_hinf(G, w, o, "y.");
  } catch (const teleop::core::ParamError& e) {
    std::printf("[hinf] infeasible: %s\n", e.what());
  }
  w.u_max_V = 0.0;
  EXPECT_EQ(key_of([&] { synthesize_hinf(G, w, o, "y."); }), "y.weights.u_max_V");
}

TEST(Hinf, TustinMatchesTheBilinearMapOfAFirstOrderLag) {
  // 1/(s + p) -> a (z + 1)/(z (1 + a p) − (1 − a p)),  a = T/2 (hand calculation).
  const double p = 50.0, T = 1e-3, a = T / 2;
  const auto d = discretize_tustin(teleop::plant::tf_to_ss({1.0}, {1.0, p}), T);
  DiscreteSiso k(d);
  // Impulse response of the difference equation vs the direct map.
  std::vector<double> y;
  for (int i = 0; i < 5; ++i) y.push_back(k.step(i == 0 ? 1.0 : 0.0));
  const double c0 = (1 + a * p), c1 = (1 - a * p);
  std::vector<double> ref(5);
  ref[0] = a / c0;
  ref[1] = (a + c1 * ref[0]) / c0;
  for (int i = 2; i < 5; ++i) ref[i] = c1 * ref[i - 1] / c0;
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(y[i], ref[i], 1e-15) << i;
}

TEST(Hinf, StepFiguresByHand) {
  // y: 0, 0.5, 1.05, 1.01, 0.99, 1.0 ... to r = 1: overshoot 5 %, last exit of the 2 % band at
  // k = 2 (1.05), settled from k = 3 -> settling 3 dt.
  std::vector<double> y = {0.0, 0.5, 1.05, 1.01, 0.99, 1.0, 1.0, 1.0, 1.0, 1.0};
  std::vector<double> u = {0.0, -3.0, 2.0};
  const StepFigures f = step_figures(y, u, 0.01, 0.0, 1.0);
  EXPECT_NEAR(f.overshoot_pct, 5.0, 1e-9);
  EXPECT_NEAR(f.settling_s, 0.03, 1e-12);
  EXPECT_TRUE(f.settled);
  EXPECT_NEAR(f.static_error_pct, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(f.peak_u_V, 3.0);
}
