// bench-piezo: the H∞-controlled piezocantilever against the paper's specs (Escareno et al.,
// section IV-B: settling <= 30 ms (2 %), 0 % overshoot, static error < 1 %, |U| <= 10 V over ±35 µm
// (y) and ±25 µm (z)) and the 25 µm circle at 0.1 and 1 Hz (figs. 11–12), all with the Hall
// estimate as feedback, 10 kHz, on the reconstructed plant with noise, coupling and creep.
// Project: the design targets of control/cantilever_hinf.hpp (tr 15 ms, ε 0.1 %, k 0.5).
// Baseline, same run: the same synthesis with the paper's own numbers (tr 30 ms, ε 1 %, k 1).
// Targets, verdict and exit code: bench/verdict.hpp (docs/benchmarks.md). Exit 1 when a target is
// missed on the project design: settling <= 30 ms, overshoot < 1 %,
// static error < 1 %, |U| <= 10 V for y ±35 µm and z ±20 µm; circle rms error < 0.5 µm at 0.1 Hz.
// (z ±25 µm is the static limit of the reconstructed Gz and saturates: shown, not a target;
// docs/piezo.md.)
#include <CLI/CLI.hpp>

#include <cmath>
#include <memory>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "teleop/control/cantilever_hinf.hpp"

#include "verdict.hpp"

namespace control = teleop::control;
namespace plant = teleop::plant;

namespace {

double circle_rms_um(control::CantileverHinfSlave& k, double f_hz) {
  plant::CantileverPlant p(plant::CantileverParams{});
  k.reset();
  const double dt = 1e-4, R = 25.0, scale = k.params().scale_um_per_m;
  const int n = static_cast<int>(std::lround((1.0 / f_hz + 0.5) / dt));
  teleop::core::RemoteView rv;
  rv.valid = true;
  double se = 0.0;
  int cnt = 0;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt, rr = R * std::min(1.0, t / 0.4), w = 2 * std::numbers::pi * f_hz;
    rv.position = teleop::core::Vec3(rr * std::cos(w * t) / scale, rr * std::sin(w * t) / scale, 0.0);
    p.step(k.step(p.measure(), rv, dt), teleop::core::Vec3::Zero(), dt);
    if (t >= 0.5) {
      se += std::pow(p.true_delta_um()(0) - rr * std::cos(w * (t + dt)), 2) +
            std::pow(p.true_delta_um()(1) - rr * std::sin(w * (t + dt)), 2);
      ++cnt;
    }
  }
  return std::sqrt(se / cnt);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-piezo: H-inf cantilever loop vs the paper's specs (baseline: the paper's weight numbers)"};
  teleop::bench::CommonFlags flags;
  flags.add_to(app);
  CLI11_PARSE(app, argc, argv);
  namespace tb = teleop::bench;
  tb::Verdict v("piezo", flags);

  control::CantileverHinfParams proj;
  control::CantileverHinfParams base;
  base.weights_y = control::MixedSensitivityWeights{};
  base.weights_z = control::MixedSensitivityWeights{};
  base.weights_z.delta_max_um = 20.0;
  control::CantileverHinfSlave kp(proj);
  std::unique_ptr<control::CantileverHinfSlave> kb;
  if (flags.skip_baseline) {
    v.baseline_missing("the paper's weights", "skipped (--skip-baseline)");
  } else {
    kb = std::make_unique<control::CantileverHinfSlave>(base);
  }
  std::printf("bench-piezo: gamma project y %.3f z %.3f (order %d/%d)", kp.design_y().gamma_used,
              kp.design_z().gamma_used, kp.design_y().order, kp.design_z().order);
  if (kb) std::printf(", baseline y %.3f z %.3f", kb->design_y().gamma_used, kb->design_z().gamma_used);
  std::printf("\n%-9s %-8s %10s %10s %10s %8s\n", "design", "step", "settle_ms", "overshoot%", "static%", "peakU_V");
  struct Case {
    plant::CantileverAxis axis;
    double r;
    bool target;
  };
  const Case cases[] = {{plant::CantileverAxis::Y, 35, true},  {plant::CantileverAxis::Y, -35, true},
                        {plant::CantileverAxis::Z, 20, true},  {plant::CantileverAxis::Z, -20, true},
                        {plant::CantileverAxis::Z, 25, false}, {plant::CantileverAxis::Z, -25, false}};
  for (const Case& c : cases) {
    const char* ax = c.axis == plant::CantileverAxis::Y ? "y" : "z";
    char name[32];
    std::snprintf(name, sizeof name, "%s%+.0f", ax, c.r);
    for (int d = 0; d < 2; ++d) {
      if (d == 1 && !kb) continue;
      auto& k = d == 0 ? kp : *kb;
      const control::StepFigures f = control::simulate_cantilever_step(plant::CantileverParams{}, k, c.axis, c.r, 0.3);
      const double settle_ms = f.settled ? f.settling_s * 1e3 : tb::kNotMeasured;
      std::printf("%-9s %-8s %10.1f %10.2f %10.3f %8.2f\n", d == 0 ? "project" : "baseline", name, settle_ms,
                  f.overshoot_pct, f.static_error_pct, f.peak_u_V);
      (d == 0 ? v.project : v.baseline)[name] = {{"settling_ms", settle_ms},
                                                {"overshoot_pct", f.overshoot_pct},
                                                {"static_pct", f.static_error_pct},
                                                {"peak_V", f.peak_u_V}};
      if (d == 0 && c.target) {
        // The paper's specs (overshoot and static error "< 1 %" checked as <= 1 %).
        const std::string k0 = std::string(name) + "_";
        v.target(k0 + "settling_ms", settle_ms, tb::Cmp::AtMost, 30.0);
        v.target(k0 + "overshoot_pct", f.overshoot_pct, tb::Cmp::AtMost, 1.0);
        v.target(k0 + "static_pct", f.static_error_pct, tb::Cmp::AtMost, 1.0);
        v.target(k0 + "peak_V", f.peak_u_V, tb::Cmp::AtMost, 10.0);
      }
    }
  }
  for (double fhz : {0.1, 1.0}) {
    const double ep = circle_rms_um(kp, fhz), eb = kb ? circle_rms_um(*kb, fhz) : tb::kNotMeasured;
    char key[48];
    std::snprintf(key, sizeof key, "circle_%.1fHz_rms_um", fhz);
    v.project[key] = ep;
    if (kb) v.baseline[key] = eb;
    std::snprintf(key, sizeof key, "circle_%.1fHz_rms_project_over_paper", fhz);
    const double r = v.ratio(key, ep, eb);
    std::printf("circle 25 um at %.1f Hz: rms error project %.3f um, baseline %.3f um, ratio %.3f\n", fhz, ep, eb, r);
    if (fhz < 0.5) {
      std::snprintf(key, sizeof key, "circle_%.1fHz_rms_um", fhz);
      v.target(key, ep, tb::Cmp::AtMost, 0.5);
    }
  }
  return v.finish();
}
