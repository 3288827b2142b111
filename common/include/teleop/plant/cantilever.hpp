#pragma once
// 2-DOF piezocantilever of Escareno, Abadie, Rakotondrabe, Piat, "H∞-based Position Control of a
// 2DOF Piezocantilever Using Magnetic Sensors", eq. 9–10 (δ in µm, U in V, s in rad/s):
//     δ_i = G_i(s) U_i + b_i,   i ∈ {y, z}                                             (eq. 9)
//     Gy(s) = −0.4329 (s − 6863)(s + 30)(s² + 1.19 s + 4.96e7) / ((s + 2913)(s + 27)(s² + 457 s + 1.5e7))
//     Gz(s) =  kz     (s + 6838)(s + 39)(s² − 3304 s + 2.17e7) / ((s + 1063)(s + 35)(s² + 92 s + 1.5e7))
// RECONSTRUCTED (form = reconstructed, the default) from eq. 10 as printed, which has (s − 30) in
// Gy and kz = 1.78 in Gz: the printed Gy has a right-half-plane zero at +30 rad/s (no loop can
// settle in 30 ms through it, and its DC gain is negative: −3.75 µm/V), the printed Gz has a DC
// gain of 18.5 µm/V, i.e. ±185 µm at ±10 V against the stated ±25 µm (section IV-B: the ranges are
// "taken from Fig. 4 ... when applying inputs of ±10 V"). Reconstructed: (s + 30), and kz = 0.2411
// so that Gz(0) = 2.5 µm/V (±25 µm at ±10 V; a decimal shift, 0.178, would give ±18.5 µm and could
// not track the paper's own 25 µm circle). Gy(0) = 3.75 µm/V (±37.5 µm, the paper states ±35 µm).
// form = printed keeps eq. 10 verbatim. docs/piezo.md discusses both.
// Realisation: a cascade of first/second-order sections (plant/lti.hpp), discretised EXACTLY by
// zero-order hold at the slave period; the rate must give >= 10 samples per period of the fastest
// mode (616 Hz: >= 6.2 kHz; the slave runs at 10 kHz, a 1 kHz loop cannot hold the modes).
// Input: Command.effort[0] = Uy, effort[1] = Uz in V, saturated to ±u_max_V (10 V); non-finite
// commands are applied as 0 V. `external` (V) is an input-referred voltage disturbance added after
// the saturation (no contact environment is modelled for this device).
// Lumped disturbance b_i (eq. 9: creep, coupling, part of the hysteresis), our model:
//     b_y = k_yz δz_lin + c_y,   ċ_y = (κ δy_lin − c_y)/τ_creep   (same for z with k_zy)
// a linear cross-coupling plus a first-order creep that drifts by κ (3 %) of the displacement over
// τ_creep (1 s). Sensing: the Hall sensors (plant/hall_sensor.hpp) read B at the end of each step;
// Measurement.position = the Hall estimate (δ̂y, δ̂z, 0) in METRES through the inverse with the
// coefficients the plant was calibrated with (`estimator`); when the inverse has no root in the
// workspace the last valid estimate is held (estimate_valid() says so). Measurement.effort = the
// applied voltages. No velocity sensor (velocity = 0).
#include <Eigen/Core>

#include "teleop/plant/hall_sensor.hpp"
#include "teleop/plant/lti.hpp"
#include "teleop/plant/plant.hpp"

namespace teleop::plant {

enum class CantileverForm { Reconstructed, Printed };
enum class CantileverAxis { Y, Z };

/// Gi(s) of eq. 10 in the given form, as a cascade of sections (µm per V).
StateSpace cantilever_model(CantileverAxis axis, CantileverForm form);
/// Highest natural frequency among the poles of Gy and Gz (Hz): |λ|max / 2π.
double cantilever_fastest_mode_hz(CantileverForm form);
/// The samples per period of the fastest mode the rate must give.
inline constexpr double kCantileverMinSamplesPerMode = 10.0;
/// Reconstructed Gz(0): the stated ±25 µm at ±10 V.
inline constexpr double kGzDcGainReconstructed_um_per_V = 2.5;

/// YAML: disturbance: {coupling_yz, coupling_zy, creep_fraction, creep_time_constant_s}
struct CantileverDisturbance {
  double coupling_yz = 0.02;   ///< µm of b_y per µm of δz
  double coupling_zy = 0.02;
  double creep_fraction = 0.03;
  double creep_time_constant_s = 1.0;
};

/// YAML: slave.device.plant (kind: cantilever).
struct CantileverParams {
  CantileverForm form = CantileverForm::Reconstructed;  ///< YAML: reconstructed | printed
  double rate_hz = 10000.0;                             ///< slave period = 1/rate_hz
  double u_max_V = 10.0;
  CantileverDisturbance disturbance{};
  HallSensorParams hall{};
  HallCoefficients estimator{};  ///< coefficients the inverse uses (a calibration's result)
  HallWorkspace workspace{};
};

/// Throws core::ParamError naming the key ("rate_hz", "u_max_V", "disturbance.creep_time_constant_s",
/// "hall.noise_mT", "estimator.F", ...).
void validate(const CantileverParams& p);

class CantileverPlant : public Plant {
 public:
  explicit CantileverPlant(const CantileverParams& p);

  /// Advances by dt_s (re-discretises if dt_s differs from the last period: exact either way).
  void step(const core::Command& u, const core::Vec3& external, double dt_s) override;
  core::Measurement measure() const override { return meas_; }
  core::Vec3 true_position() const override;  ///< (δy, δz, 0) in m
  core::Vec3 true_velocity() const override { return core::Vec3::Zero(); }
  int dof() const override { return 2; }

  const Eigen::Vector2d& true_delta_um() const { return delta_um_; }
  const Eigen::Vector2d& estimate_um() const { return est_um_; }
  const Eigen::Vector2d& field_mT() const { return field_mT_; }
  const Eigen::Vector2d& applied_V() const { return u_V_; }
  const Eigen::Vector2d& disturbance_um() const { return b_um_; }
  bool estimate_valid() const { return est_valid_; }
  HallSensor& hall() { return hall_; }
  const CantileverParams& params() const { return p_; }
  double time_s() const { return t_; }

 private:
  void sense(double t_s);

  CantileverParams p_;
  LtiSystem gy_;
  LtiSystem gz_;
  HallSensor hall_;
  double t_ = 0.0;
  Eigen::Vector2d creep_um_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d delta_um_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d b_um_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d est_um_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d field_mT_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d u_V_ = Eigen::Vector2d::Zero();
  bool est_valid_ = true;
  core::Measurement meas_{};
};

}  // namespace teleop::plant
