#pragma once
// Hall-effect position sensing of the 2-DOF piezocantilever of Escareno, Abadie, Rakotondrabe, Piat,
// "H∞-based Position Control of a 2DOF Piezocantilever Using Magnetic Sensors", eq. 7–8 and
// section III (calibration). A 1 mm³ magnet at the tip, two orthogonal HAL401 sensors.
//
// Sensor model (eq. 7), δ in µm, B in mT:
//     By = A δy + B δz + C δy δz + D,      Bz = E δy + F δz + G δy δz + H
// Inversion (replaces the printed eq. 8, whose α1…α5 we do not rely on; derivation in docs/piezo.md):
//     from By: δy = (p − B δz)/(A + C δz),  p = By − D,  q = Bz − H;
//     substituted into Bz:  a2 δz² + a1 δz + a0 = 0 with
//         a2 = C F − B G,   a1 = A F − B E + G p − C q,   a0 = E p − A q.
//     The root kept is δz = −2 a0 / (a1 + sgn(a1) √(a1² − 4 a2 a0)): the one that tends to the
//     linear solution −a0/a1 as a2 → 0 (the other one goes to infinity); it must lie inside the
//     workspace, otherwise the other root is tried, and if neither is inside the estimate is
//     invalid (HallEstimate::valid = false, never a NaN).
// Calibration (section III-B): a parametrised pattern over the workspace (a boustrophedon raster
// here: fig. 7 is a raster-like sweep), at each point the MEAN of 20 samples of the reference
// displacement (laser, with its own noise) and of B, then nonlinear least squares for A…H
// (Levenberg–Marquardt, Eigen unsupported) on the residuals of eq. 7.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "teleop/plant/force_sensors.hpp"

namespace teleop::plant {

/// A…H of eq. 7. Units: A, B, E, F in mT/µm; C, G in mT/µm²; D, H in mT.
/// Defaults: our synthetic sensor (the paper prints no values), see docs/piezo.md.
struct HallCoefficients {
  double A = 0.12, B = 0.006, C = 4e-4, D = 2.0;
  double E = -0.005, F = 0.09, G = 3e-4, H = -1.2;

  Eigen::Matrix<double, 8, 1> as_vector() const;
  static HallCoefficients from_vector(const Eigen::Matrix<double, 8, 1>& v);
};

/// Throws core::ParamError ("A".."H" with `prefix`) when an entry is not finite or the Jacobian
/// of eq. 7 at the origin, [[A, B], [E, F]], is singular (the sensor would not see a direction).
void validate(const HallCoefficients& c, const std::string& prefix = "");

/// Eq. 7: B = (By, Bz) in mT for the tip displacement (µm).
Eigen::Vector2d hall_field_mT(const HallCoefficients& c, double dy_um, double dz_um);

/// Where the inversion accepts a root: |δy| <= y_half_um, |δz| <= z_half_um.
struct HallWorkspace {
  double y_half_um = 45.0;
  double z_half_um = 35.0;
};

struct HallEstimate {
  bool valid = false;
  double y_um = 0.0;
  double z_um = 0.0;
};

/// Closed-form inverse of eq. 7 (header comment). Invalid (valid = false, y = z = 0) when the field
/// is not finite, the discriminant is negative, or no root lies in the workspace.
HallEstimate hall_invert(const HallCoefficients& c, const Eigen::Vector2d& B_mT, const HallWorkspace& ws = {});

/// YAML: hall: {coefficients: {A..H}, noise_mT, seed}
struct HallSensorParams {
  HallCoefficients coefficients{};
  double noise_mT = 0.02;  ///< white noise std per sample and per axis
  std::uint64_t seed = 21;
};

/// The two sensors: eq. 7 plus seeded white noise.
class HallSensor {
 public:
  explicit HallSensor(const HallSensorParams& p);
  Eigen::Vector2d read(double dy_um, double dz_um);
  const HallSensorParams& params() const { return p_; }

 private:
  HallSensorParams p_;
  SensorRng rng_;
};

/// YAML: calibration: {points_y, points_z, y_half_um, z_half_um, samples_per_point, laser_noise_um, seed}
struct CalibrationPattern {
  int points_y = 9;
  int points_z = 7;
  double y_half_um = 35.0;
  double z_half_um = 25.0;
  int samples_per_point = 20;     ///< section III-B: the mean of 20 samples per point
  double laser_noise_um = 0.01;   ///< Keyence LC2420: 10 nm resolution
  std::uint64_t seed = 5;
};

/// Throws core::ParamError naming the key ("points_y", "samples_per_point", ...; at least 2 × 2
/// points: fewer cannot determine the 4 coefficients per axis).
void validate(const CalibrationPattern& p);

/// The reference displacements of the pattern (µm), in the order they are visited (boustrophedon).
std::vector<Eigen::Vector2d> calibration_points(const CalibrationPattern& p);

/// One pattern point after averaging: mean laser displacement (µm) and mean field (mT).
struct CalibrationSample {
  Eigen::Vector2d delta_um = Eigen::Vector2d::Zero();
  Eigen::Vector2d field_mT = Eigen::Vector2d::Zero();
};

/// Runs the pattern on `sensor` (the tip assumed settled at each point; the laser adds its noise).
std::vector<CalibrationSample> collect_calibration(HallSensor& sensor, const CalibrationPattern& p);

struct CalibrationResult {
  HallCoefficients coefficients{};
  int points = 0;
  int lm_iterations = 0;
  double field_rms_mT = 0.0;       ///< RMS residual of eq. 7 on the samples
  double position_rms_um = 0.0;    ///< RMS |δ̂ − δ| of the fitted inverse on the samples
  double position_max_um = 0.0;
};

/// Levenberg–Marquardt fit of A…H to the samples (start: A = F = 1, the rest 0 — eq. 7 is linear
/// in A…H, so LM converges from there; the start is not a guess of the answer).
/// Throws core::ParamError("calibration.points") with fewer than 4 samples or when the samples do
/// not determine A…H (rank of [δy, δz, δyδz, 1] < 4, e.g. all on one line).
CalibrationResult fit_hall(const std::vector<CalibrationSample>& samples, const HallWorkspace& ws = {});

}  // namespace teleop::plant
