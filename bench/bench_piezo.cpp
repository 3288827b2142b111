// bench-piezo: the H∞-controlled piezocantilever against the paper's specs (Escareno et al.,
// section IV-B: settling <= 30 ms (2 %), 0 % overshoot, static error < 1 %, |U| <= 10 V over ±35 µm
// (y) and ±25 µm (z)) and the 25 µm circle at 0.1 and 1 Hz (figs. 11–12), all with the Hall
// estimate as feedback, 10 kHz, on the reconstructed plant with noise, coupling and creep.
// Project: the design targets of control/cantilever_hinf.hpp (tr 15 ms, ε 0.1 %, k 0.5).
// Baseline, same run: the same synthesis with the paper's own numbers (tr 30 ms, ε 1 %, k 1).
// Exit 1 when a target is missed on the project design: settling <= 30 ms, overshoot < 1 %,
// static error < 1 %, |U| <= 10 V for y ±35 µm and z ±20 µm; circle rms error < 0.5 µm at 0.1 Hz.
// (z ±25 µm is the static limit of the reconstructed Gz and saturates: shown, not a target;
// docs/piezo.md.)
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "teleop/control/cantilever_hinf.hpp"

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
  bool json = false;
  app.add_flag("--json", json, "end with one JSON line");
  CLI11_PARSE(app, argc, argv);

  control::CantileverHinfParams proj;
  control::CantileverHinfParams base;
  base.weights_y = control::MixedSensitivityWeights{};
  base.weights_z = control::MixedSensitivityWeights{};
  base.weights_z.delta_max_um = 20.0;
  control::CantileverHinfSlave kp(proj), kb(base);
  std::printf("bench-piezo: gamma project y %.3f z %.3f (order %d/%d), baseline y %.3f z %.3f\n",
              kp.design_y().gamma_used, kp.design_z().gamma_used, kp.design_y().order, kp.design_z().order,
              kb.design_y().gamma_used, kb.design_z().gamma_used);
  std::printf("%-9s %-8s %10s %10s %10s %8s %7s\n", "design", "step", "settle_ms", "overshoot%", "static%", "peakU_V", "target");
  bool ok = true;
  std::string js = "{\"bench\":\"piezo\",\"project\":{";
  std::string jb = "\"baseline\":{";
  std::string jr = "\"ratio\":{";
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
      auto& k = d == 0 ? kp : kb;
      const control::StepFigures f = control::simulate_cantilever_step(plant::CantileverParams{}, k, c.axis, c.r, 0.3);
      const bool met = f.settled && f.settling_s <= 0.030 && f.overshoot_pct < 1.0 && f.static_error_pct < 1.0 &&
                       f.peak_u_V <= 10.0;
      if (d == 0 && c.target && !met) ok = false;
      std::printf("%-9s %-8s %10.1f %10.2f %10.3f %8.2f %7s\n", d == 0 ? "project" : "baseline", name,
                  f.settled ? f.settling_s * 1e3 : INFINITY, f.overshoot_pct, f.static_error_pct, f.peak_u_V,
                  !c.target || d == 1 ? "-" : met ? "met" : "MISSED");
      char buf[200];
      std::snprintf(buf, sizeof buf, "\"%s\":{\"settling_ms\":%.2f,\"overshoot_pct\":%.3f,\"static_pct\":%.4f,\"peak_V\":%.3f},",
                    name, f.settled ? f.settling_s * 1e3 : -1.0, f.overshoot_pct, f.static_error_pct, f.peak_u_V);
      (d == 0 ? js : jb) += buf;
    }
  }
  for (double fhz : {0.1, 1.0}) {
    const double ep = circle_rms_um(kp, fhz), eb = circle_rms_um(kb, fhz);
    const bool target = fhz < 0.5;
    if (target && !(ep < 0.5)) ok = false;
    std::printf("circle 25 um at %.1f Hz: rms error project %.3f um, baseline %.3f um, ratio %.3f%s\n", fhz, ep, eb,
                eb > 0 ? ep / eb : 0.0, target ? (ep < 0.5 ? "  (target < 0.5 um: met)" : "  (target < 0.5 um: MISSED)") : "");
    char buf[80];
    std::snprintf(buf, sizeof buf, "\"circle_%.1fHz_um\":%.4f,", fhz, ep);
    js += buf;
    std::snprintf(buf, sizeof buf, "\"circle_%.1fHz_um\":%.4f,", fhz, eb);
    jb += buf;
    std::snprintf(buf, sizeof buf, "\"circle_%.1fHz\":%.4f,", fhz, eb > 0 ? ep / eb : 0.0);
    jr += buf;
  }
  js.back() = '}';
  jb.back() = '}';
  jr.back() = '}';
  if (json) std::printf("%s,%s,%s}\n", js.c_str(), jb.c_str(), jr.c_str());
  std::printf("targets: %s\n", ok ? "met" : "NOT met");
  return ok ? 0 : 1;
}
