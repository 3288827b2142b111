#include "teleop/control/cantilever_hinf.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::control {

void validate(const CantileverHinfParams& p) {
  validate(p.weights_y, "weights_y.");
  validate(p.weights_z, "weights_z.");
  core::require_positive("rate_hz", p.rate_hz);
  const double f = plant::cantilever_fastest_mode_hz(p.model);
  if (p.rate_hz < plant::kCantileverMinSamplesPerMode * f) {
    throw core::ParamError("rate_hz", "value " + core::fmt_value(p.rate_hz) + " Hz is too low for the " +
                                          core::fmt_value(f) + " Hz mode: at least " +
                                          core::fmt_value(plant::kCantileverMinSamplesPerMode * f) + " Hz");
  }
  core::require_range("scale_um_per_m", p.scale_um_per_m, -1e9, 1e9);
  for (int i = 0; i < 2; ++i) {
    if (p.master_axes[static_cast<std::size_t>(i)] < 0 || p.master_axes[static_cast<std::size_t>(i)] > 2) {
      throw core::ParamError("master_axes", "entries must be 0, 1 or 2");
    }
  }
  core::require_positive("ref_limit_y_um", p.ref_limit_y_um);
  core::require_positive("ref_limit_z_um", p.ref_limit_z_um);
  core::require_range("u_max_V", p.u_max_V, 1e-3, 200.0);
}

namespace {
const CantileverHinfParams& validated(const CantileverHinfParams& p) {
  validate(p);
  return p;
}
}  // namespace

CantileverHinfSlave::CantileverHinfSlave(const CantileverHinfParams& p)
    : CantileverHinfSlave(
          validated(p),
          synthesize_hinf(plant::cantilever_model(plant::CantileverAxis::Y, p.model), p.weights_y, p.synthesis, "y."),
          synthesize_hinf(plant::cantilever_model(plant::CantileverAxis::Z, p.model), p.weights_z, p.synthesis, "z.")) {}

CantileverHinfSlave::CantileverHinfSlave(const CantileverHinfParams& p, HinfDesign y, HinfDesign z)
    : p_(validated(p)), dy_(std::move(y)), dz_(std::move(z)) {
  discretize(1.0 / p_.rate_hz);
}

void CantileverHinfSlave::discretize(double dt_s) {
  ky_ = DiscreteSiso(discretize_tustin(dy_.controller, dt_s));
  kz_ = DiscreteSiso(discretize_tustin(dz_.controller, dt_s));
  dt_s_ = dt_s;
}

core::Command CantileverHinfSlave::step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) {
  fault_ = nullptr;
  if (std::isfinite(dt_s) && dt_s > 0.0 && std::abs(dt_s - dt_s_) > 1e-9 * dt_s) {
    // The node runs at another period than configured: rediscretise once (exact Tustin at the new
    // period), keeping no state: the loop restarts from rest.
    discretize(dt_s);
    fault_ = "cantilever_hinf: period differs from rate_hz, controllers rediscretised";
  }
  if (remote.valid) {
    const double ry = p_.scale_um_per_m * remote.position(p_.master_axes[0]);
    const double rz = p_.scale_um_per_m * remote.position(p_.master_axes[1]);
    if (std::isfinite(ry)) ref_um_(0) = std::clamp(ry, -p_.ref_limit_y_um, p_.ref_limit_y_um);
    if (std::isfinite(rz)) ref_um_(1) = std::clamp(rz, -p_.ref_limit_z_um, p_.ref_limit_z_um);
  }
  const double ey = ref_um_(0) - local.position(0) * 1e6;
  const double ez = ref_um_(1) - local.position(1) * 1e6;
  if (!std::isfinite(ey) || !std::isfinite(ez)) fault_ = "cantilever_hinf: non-finite measurement";
  core::Command c;
  const double uy = ky_.step(ey), uz = kz_.step(ez);
  c.effort(0) = std::isfinite(uy) ? std::clamp(uy, -p_.u_max_V, p_.u_max_V) : 0.0;
  c.effort(1) = std::isfinite(uz) ? std::clamp(uz, -p_.u_max_V, p_.u_max_V) : 0.0;
  c.effort(2) = 0.0;
  return c;
}

Outgoing CantileverHinfSlave::outgoing(const core::Measurement& local) const {
  Outgoing o;
  o.position.setZero();
  if (p_.scale_um_per_m != 0.0) {
    o.position(p_.master_axes[0]) = local.position(0) * 1e6 / p_.scale_um_per_m;
    o.position(p_.master_axes[1]) = local.position(1) * 1e6 / p_.scale_um_per_m;
  }
  o.force = local.force;
  return o;
}

void CantileverHinfSlave::reset() {
  ky_.reset();
  kz_.reset();
  ref_um_.setZero();
  fault_ = nullptr;
}

StepFigures simulate_cantilever_step(const plant::CantileverParams& pp, CantileverHinfSlave& ctrl,
                                     plant::CantileverAxis axis, double r_um, double duration_s,
                                     std::vector<double>* y_um, std::vector<double>* u_V) {
  plant::CantileverParams p = pp;
  p.rate_hz = ctrl.params().rate_hz;
  plant::CantileverPlant plant(p);
  ctrl.reset();
  const double dt = 1.0 / p.rate_hz;
  const int i = axis == plant::CantileverAxis::Y ? 0 : 1;
  core::RemoteView remote;
  remote.valid = true;
  remote.position(ctrl.params().master_axes[static_cast<std::size_t>(i)]) = r_um / ctrl.params().scale_um_per_m;
  std::vector<double> y, u;
  const auto n = static_cast<std::size_t>(std::llround(duration_s / dt));
  y.reserve(n);
  u.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const core::Command c = ctrl.step(plant.measure(), remote, dt);
    plant.step(c, core::Vec3::Zero(), dt);
    y.push_back(plant.true_delta_um()(i));
    u.push_back(plant.applied_V()(i));
  }
  const StepFigures f = step_figures(y, u, dt, 0.0, r_um);
  if (y_um) *y_um = std::move(y);
  if (u_V) *u_V = std::move(u);
  return f;
}

}  // namespace teleop::control
