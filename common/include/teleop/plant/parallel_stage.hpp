#pragma once
// 3-DOF in-parallel piezo micromotion manipulator of "A Three-Degrees-of-Freedom Micromotion
// In-Parallel Actuated Manipulator" (Lee & Arjunan, IEEE Trans. Robotics and Automation, 1991):
// base pin joints at radius R, platform ball joints at radius r, 120° apart, three piezo-driven
// extensible links; freedoms ΔZc, α (about X), β (about Y). Special configuration θ0 = 90°
// (R = r, section IV), the one the paper recommends. Derivations: docs/piezo.md.
//
// Kinematics (linearised, lengths in m, angles in rad):
//   forward (eq. 16, β with the sign of eq. 9–12):  ΔZc = (ΔL1 + ΔL2 + ΔL3)/3,
//            α = (ΔL2 − ΔL3)/(√3 R),  β = −(ΔL1 − ΔZc)/R
//   inverse (eq. 17, same convention):  ΔL1 = ΔZc − R β,  ΔL2,3 = ΔZc + R β/2 ± (√3/2) R α
// The printed eq. 16c/17 use β = +(ΔL1 − ΔZc)/R: eq. 17 IS the inverse of eq. 16 as printed, but
// both have β opposite to the rotation matrix eq. 9 and to eq. 11–12 applied to eq. 4–8 (link 1
// rising tilts the normal towards −X: β < 0, as in Table II's link-1 entry, β = −0.0227°).
// BetaSign::Printed keeps the printed sign. forward_geometric() evaluates eq. 3–12 without the
// small-angle step (ball joints eq. 4, centroid eq. 5, body axes eq. 6–8, angles eq. 11–12);
// inverse_geometric() inverts it by Newton steps with the linear inverse as the Jacobian.
// Static force map (eq. 18, from virtual work Fᵀ δL = Tx α + Ty β + Fz ΔZc):
//   [F1 F2 F3]ᵀ = J⁻ᵀ [Fz, Tx/R, Ty/R]ᵀ, J the linear inverse above; with BetaSign::Printed this is
//   eq. 18 exactly, [[0, 2/3, 1/3], [1/√3, −1/3, 1/3], [−1/√3, −1/3, 1/3]] on [Tx/R, Ty/R, Fz].
// Link (fig. 2–3, eq. 14–15, Table I): y_q = stroke · D(s) · (V − bias_V), ΔL = (b/c) y_q sin θ_link,
//   stroke 13.5 µm per 100 V (TOKIN NLA 2×3×18), b = 5 mm, c = 18 mm, θ_link = 60°,
//   D(s) = ∏ (s² + a1i s + a0i)/(s² + b1i s + b0i) · ∏ b0i/a0i   (eq. 15 with its DC gain set to 1).
// The coefficients are rad/s (a0i, b0i match the listed poles/zeros read as Hz: e.g.
// |−8.7739 ± j163.899| Hz · 2π = 1031 rad/s, 1031² = 1.06e6 = b01); eq. 15's K = 5.93e−5 gives
// 0.77 µm/V in mm units, 5.7× the piezo's 13.5 µm/100 V: the stroke sets the DC gain instead.
// R = 5.465 mm: from Table II's link-1 analytical entry (α = 0, β = −0.0227° for 100 V) with ΔL from
// eq. 14: R = (2/3) ΔL / |β| (the paper does not give R; docs/piezo.md).
// Input: Command.effort[i] = piezo voltage of link i, clamped to [min_V, max_V] (0–150 V, the
// linear range); non-finite -> bias. Sensing: strain gauge per link (ΔL with white noise),
// Measurement.position = (ΔZc, R α, R β) in METRES through the linear forward map (the angles
// normalised by R as eq. 16–17 print them, so one position scale fits all three axes),
// Measurement.effort = the applied voltages. ZOH-exact link dynamics at the rate (>= 10 samples per
// period of the 750 Hz mode).
#include <Eigen/Core>
#include <cstdint>

#include "teleop/plant/force_sensors.hpp"
#include "teleop/plant/lti.hpp"
#include "teleop/plant/plant.hpp"

namespace teleop::plant {

enum class BetaSign { Rotation, Printed };

/// YAML: slave.device.plant (kind: parallel_stage).
struct ParallelStageParams {
  double R_m = 5.465e-3;             ///< base/platform radius (R = r, θ0 = 90°)
  BetaSign beta_sign = BetaSign::Rotation;  ///< YAML: rotation | printed
  double stroke_m_per_V = 13.5e-6 / 100.0;
  double lever_b_m = 5e-3;           ///< Table I
  double lever_c_m = 18e-3;
  double lever_theta_rad = 1.0471975511965976;  ///< 60°
  double bias_V = 75.0;              ///< rest voltage: ΔL = 0 mid-stroke
  double min_V = 0.0;
  double max_V = 150.0;
  double rate_hz = 10000.0;
  double gauge_noise_m = 1e-9;       ///< strain-gauge noise (std, on ΔL)
  std::uint64_t seed = 31;
  bool dynamics = true;              ///< false: quasi-static links (DC gain only)
};

void validate(const ParallelStageParams& p);

/// ΔL per volt of the link (m/V): (b/c) sin θ_link · stroke.
double link_gain_m_per_V(const ParallelStageParams& p);

/// Pose (ΔZc [m], α [rad], β [rad]) from link extensions ΔL (m), linear (eq. 16).
Eigen::Vector3d forward_kinematics(const ParallelStageParams& p, const Eigen::Vector3d& dL_m);
/// ΔL (m) for a pose, linear (eq. 17).
Eigen::Vector3d inverse_kinematics(const ParallelStageParams& p, const Eigen::Vector3d& pose);
/// Eq. 3–12 evaluated exactly for θ0 = 90° (ball joints at the ends of vertical links).
Eigen::Vector3d forward_geometric(const ParallelStageParams& p, const Eigen::Vector3d& dL_m);
/// Newton inverse of forward_geometric (to 1e-15 relative); throws core::ParamError("pose") if it
/// does not converge in 50 steps.
Eigen::Vector3d inverse_geometric(const ParallelStageParams& p, const Eigen::Vector3d& pose);
/// Link forces (N) for the platform wrench (Tx [N·m], Ty [N·m], Fz [N]) (eq. 18).
Eigen::Vector3d link_forces(const ParallelStageParams& p, const Eigen::Vector3d& Tx_Ty_Fz);
/// The tilt of the platform normal from vertical (rad): acos(cos α cos β) (Table II's "angle of rotation").
double platform_tilt_rad(double alpha, double beta);
/// Whether the pose's link extensions are inside the voltage range (|V − bias| reachable).
bool in_workspace(const ParallelStageParams& p, const Eigen::Vector3d& pose);

/// (ΔZc, α, β) <-> (ΔZc, R α, R β): the pose in the measurement's metres.
Eigen::Vector3d pose_to_metres(const ParallelStageParams& p, const Eigen::Vector3d& pose);
Eigen::Vector3d pose_from_metres(const ParallelStageParams& p, const Eigen::Vector3d& m);

/// Link dynamics D(s) of eq. 15 with unit DC gain (sections, rad/s).
StateSpace link_dynamics();

class ParallelStagePlant : public Plant {
 public:
  explicit ParallelStagePlant(const ParallelStageParams& p);
  void step(const core::Command& u, const core::Vec3& external, double dt_s) override;
  core::Measurement measure() const override { return meas_; }
  core::Vec3 true_position() const override;  ///< true pose (ΔZc, R α, R β), m
  Eigen::Vector3d true_pose() const;          ///< (ΔZc [m], α [rad], β [rad])
  core::Vec3 true_velocity() const override { return core::Vec3::Zero(); }
  int dof() const override { return 3; }
  const Eigen::Vector3d& link_extension_m() const { return dL_; }
  const Eigen::Vector3d& applied_V() const { return v_; }
  const ParallelStageParams& params() const { return p_; }

 private:
  ParallelStageParams p_;
  LtiSystem links_[3];
  SensorRng rng_;
  Eigen::Vector3d dL_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_;
  double t_ = 0.0;
  core::Measurement meas_{};
};

}  // namespace teleop::plant
