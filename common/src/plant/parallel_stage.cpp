#include "teleop/plant/parallel_stage.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

namespace {

constexpr double kSqrt3 = 1.7320508075688772;
// Eq. 15 (rad/s): a1i, a0i (zeros), b1i, b0i (poles).
constexpr double kA1[3] = {110.0, 2009.0, 1005.0};
constexpr double kA0[3] = {1.97e6, 2.24e7, 6.63e7};
constexpr double kB1[3] = {110.0, 519.0, 235.0};
constexpr double kB0[3] = {1.06e6, 9.51e6, 2.23e7};

double beta_sign(const ParallelStageParams& p) { return p.beta_sign == BetaSign::Rotation ? -1.0 : 1.0; }

// Linear inverse map J: ΔL = J [ΔZc, α, β].
Eigen::Matrix3d inverse_jacobian(const ParallelStageParams& p) {
  const double s = beta_sign(p), R = p.R_m;
  Eigen::Matrix3d J;
  J << 1.0, 0.0, s * R,
       1.0, 0.5 * kSqrt3 * R, -0.5 * s * R,
       1.0, -0.5 * kSqrt3 * R, -0.5 * s * R;
  return J;
}

double fastest_link_mode_hz() { return std::sqrt(kB0[2]) / (2.0 * std::numbers::pi); }

}  // namespace

void validate(const ParallelStageParams& p) {
  core::require_range("R_m", p.R_m, 1e-5, 1.0);
  core::require_positive("stroke_m_per_V", p.stroke_m_per_V);
  core::require_positive("lever_b_m", p.lever_b_m);
  core::require_positive("lever_c_m", p.lever_c_m);
  core::require_range("lever_theta_rad", p.lever_theta_rad, 1e-3, std::numbers::pi - 1e-3);
  if (!std::isfinite(p.min_V) || !std::isfinite(p.max_V) || !(p.max_V > p.min_V)) {
    throw core::ParamError("max_V", "must be finite and > min_V");
  }
  core::require_range("bias_V", p.bias_V, p.min_V, p.max_V);
  core::require_positive("rate_hz", p.rate_hz);
  const double min_rate = 10.0 * fastest_link_mode_hz();
  if (p.rate_hz < min_rate) {
    throw core::ParamError("rate_hz", "value " + core::fmt_value(p.rate_hz) + " Hz is too low for the " +
                                          core::fmt_value(fastest_link_mode_hz()) +
                                          " Hz link mode of eq. 15: at least " + core::fmt_value(min_rate) + " Hz");
  }
  core::require_nonnegative("gauge_noise_m", p.gauge_noise_m);
}

double link_gain_m_per_V(const ParallelStageParams& p) {
  return p.lever_b_m / p.lever_c_m * std::sin(p.lever_theta_rad) * p.stroke_m_per_V;
}

Eigen::Vector3d forward_kinematics(const ParallelStageParams& p, const Eigen::Vector3d& dL) {
  const double z = dL.sum() / 3.0;
  return {z, (dL(1) - dL(2)) / (kSqrt3 * p.R_m), beta_sign(p) * (dL(0) - z) / p.R_m};
}

Eigen::Vector3d inverse_kinematics(const ParallelStageParams& p, const Eigen::Vector3d& pose) {
  return inverse_jacobian(p) * pose;
}

Eigen::Vector3d forward_geometric(const ParallelStageParams& p, const Eigen::Vector3d& dL) {
  // Normalised by R, θ0 = 90°, ρ = 1: eq. 4 gives B_i = (cos φi, sin φi, L_i); only ΔL matters
  // (the kinematics is independent of l0, section IV).
  Eigen::Vector3d B[3];
  for (int i = 0; i < 3; ++i) {
    const double phi = 2.0 * std::numbers::pi * i / 3.0;
    B[i] = Eigen::Vector3d(std::cos(phi), std::sin(phi), dL(i) / p.R_m);
  }
  const Eigen::Vector3d C = (B[0] + B[1] + B[2]) / 3.0;                 // eq. 5
  const Eigen::Vector3d ux = (B[0] - C);                                // eq. 6, r = 1
  const Eigen::Vector3d uy = (B[1] - B[2]) / kSqrt3;                    // eq. 7
  const Eigen::Vector3d uz = ux.cross(uy);                              // eq. 8
  // Eq. 11–12: α = atan(u_yk/u_zk), β = atan(u_zi/u_zk) on the normalised body axes.
  const Eigen::Vector3d nz = uz.normalized();
  const Eigen::Vector3d ny = uy.normalized();
  const double a = std::atan2(ny(2), nz(2));
  const double b = std::atan2(nz(0), nz(2));
  return {C(2) * p.R_m, a, p.beta_sign == BetaSign::Rotation ? b : -b};
}

Eigen::Vector3d inverse_geometric(const ParallelStageParams& p, const Eigen::Vector3d& pose) {
  const Eigen::Matrix3d J = inverse_jacobian(p);
  Eigen::Vector3d dL = J * pose;
  const Eigen::Vector3d scale(1.0, 1.0 / p.R_m, 1.0 / p.R_m);
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector3d r = pose - forward_geometric(p, dL);
    // Residual in length units (angles × R) against the pose's own size.
    if (r.cwiseQuotient(scale).norm() <= 1e-15 * std::max(1e-12, pose.cwiseQuotient(scale).norm())) return dL;
    dL += J * r;
  }
  const Eigen::Vector3d r = pose - forward_geometric(p, dL);
  if (r.cwiseQuotient(scale).norm() <= 1e-12 * std::max(1e-12, pose.cwiseQuotient(scale).norm())) return dL;
  throw core::ParamError("pose", "the geometric inverse kinematics did not converge (pose outside the "
                                 "linearised range?)");
}

Eigen::Vector3d link_forces(const ParallelStageParams& p, const Eigen::Vector3d& w) {
  // Virtual work: Fᵀ J q = [Fz, Tx, Ty] q  =>  F = J⁻ᵀ [Fz, Tx, Ty].
  const Eigen::Vector3d g(w(2), w(0), w(1));
  return inverse_jacobian(p).transpose().partialPivLu().solve(g);
}

double platform_tilt_rad(double alpha, double beta) {
  return std::acos(std::clamp(std::cos(alpha) * std::cos(beta), -1.0, 1.0));
}

bool in_workspace(const ParallelStageParams& p, const Eigen::Vector3d& pose) {
  if (!pose.allFinite()) return false;
  const Eigen::Vector3d dL = inverse_kinematics(p, pose);
  const double g = link_gain_m_per_V(p);
  for (int i = 0; i < 3; ++i) {
    const double v = p.bias_V + dL(i) / g;
    if (v < p.min_V || v > p.max_V) return false;
  }
  return true;
}

Eigen::Vector3d pose_to_metres(const ParallelStageParams& p, const Eigen::Vector3d& pose) {
  return {pose(0), p.R_m * pose(1), p.R_m * pose(2)};
}
Eigen::Vector3d pose_from_metres(const ParallelStageParams& p, const Eigen::Vector3d& m) {
  return {m(0), m(1) / p.R_m, m(2) / p.R_m};
}

StateSpace link_dynamics() {
  double dc = 1.0;
  for (int i = 0; i < 3; ++i) dc *= kB0[i] / kA0[i];
  StateSpace s = second_order_section(kA1[0], kA0[0], kB1[0], kB0[0]);
  s = series(s, second_order_section(kA1[1], kA0[1], kB1[1], kB0[1]));
  s = series(s, second_order_section(kA1[2], kA0[2], kB1[2], kB0[2]));
  s.C *= dc;
  s.D *= dc;
  return s;
}

namespace {
const ParallelStageParams& validated(const ParallelStageParams& p) {
  validate(p);
  return p;
}
}  // namespace

ParallelStagePlant::ParallelStagePlant(const ParallelStageParams& p)
    : p_(validated(p)),
      links_{LtiSystem(link_dynamics(), 1.0 / p.rate_hz), LtiSystem(link_dynamics(), 1.0 / p.rate_hz),
             LtiSystem(link_dynamics(), 1.0 / p.rate_hz)},
      rng_(p.seed),
      v_(Eigen::Vector3d::Constant(p.bias_V)) {
  meas_.effort = v_;
}

Eigen::Vector3d ParallelStagePlant::true_pose() const { return forward_kinematics(p_, dL_); }
core::Vec3 ParallelStagePlant::true_position() const { return pose_to_metres(p_, true_pose()); }

void ParallelStagePlant::step(const core::Command& u, const core::Vec3& /*external: no contact model*/, double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  const double g = link_gain_m_per_V(p_);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dt_s - links_[i].dt_s()) > 1e-12 * dt_s) {
      const Eigen::VectorXd x = links_[i].state();
      links_[i] = LtiSystem(link_dynamics(), dt_s);
      links_[i].set_state(x);
    }
    const double v = std::isfinite(u.effort(i)) ? u.effort(i) : p_.bias_V;
    v_(i) = std::clamp(v, p_.min_V, p_.max_V);
    const double du = v_(i) - p_.bias_V;
    dL_(i) = g * (p_.dynamics ? links_[i].step(du) : du);
  }
  t_ += dt_s;
  Eigen::Vector3d gauge = dL_;
  if (p_.gauge_noise_m > 0.0) {
    for (int i = 0; i < 3; ++i) gauge(i) += p_.gauge_noise_m * rng_.normal();
  }
  meas_.t_s = t_;
  meas_.position = pose_to_metres(p_, forward_kinematics(p_, gauge));
  meas_.velocity.setZero();
  meas_.effort = v_;
}

}  // namespace teleop::plant
