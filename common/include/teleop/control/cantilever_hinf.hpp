#pragma once
// Slave-side controller of the 2-DOF piezocantilever (Escareno, Abadie, Rakotondrabe, Piat,
// "H∞-based Position Control of a 2DOF Piezocantilever Using Magnetic Sensors", fig. 8 and
// section IV): per axis the H∞ controller of control/hinf.hpp, Tustin-discretised at the slave
// rate, closes the loop on the Hall estimate (Measurement.position, m):
//     δr_i = clamp(scale_um_per_m · master_position[axis_i], ±ref_limit_i)     (teleoperation)
//     e_i  = δr_i − δ̂_i ,   U_i = clamp(K_i(z) e_i, ±u_max_V)
// The reference is the newest valid remote position (held when the remote view is invalid or
// non-finite); a non-finite measurement enters as e = 0 and U is always finite (no NaN reaches the
// actuator). outgoing() sends the measured tip position mapped back to master coordinates
// (δ̂ / scale), so the master sees where the tip is in its own units.
#include <array>

#include "teleop/control/controller.hpp"
#include "teleop/control/hinf.hpp"
#include "teleop/plant/cantilever.hpp"

namespace teleop::control {

/// The reconstructed weights with the design targets (see CantileverHinfParams).
inline MixedSensitivityWeights design_weights(double delta_max_um) {
  MixedSensitivityWeights w;
  w.tr_s = 0.015;
  w.eps = 0.001;
  w.k = 0.5;
  w.delta_max_um = delta_max_um;
  return w;
}

/// YAML: slave.controller (kind: cantilever_hinf).
struct CantileverHinfParams {
  plant::CantileverForm model = plant::CantileverForm::Reconstructed;  ///< the model designed for
  /// eq. 16–18 with δmax = 35 µm (y) and 20 µm (z). The design targets tr = 15 ms, ε = 0.1 %,
  /// k = 0.5 are tighter than the specs (30 ms, 1 %, 1) because the achievable γ is ≈ 2.4, not
  /// <= 1, and every bound of eq. 15 is relaxed by γ (docs/piezo.md, "weights").
  MixedSensitivityWeights weights_y = design_weights(35.0);
  MixedSensitivityWeights weights_z = design_weights(20.0);
  HinfOptions synthesis{};
  double rate_hz = 10000.0;                ///< the slave rate the controllers are discretised at
  double scale_um_per_m = 350.0;           ///< master metres -> tip µm (±0.1 m -> ±35 µm)
  std::array<int, 2> master_axes{0, 1};    ///< master axis driving tip y, tip z (index-aligned: metrics compare axis i with axis i)
  double ref_limit_y_um = 35.0;
  double ref_limit_z_um = 25.0;
  double u_max_V = 10.0;
};

/// Throws core::ParamError naming the key.
void validate(const CantileverHinfParams& p);

class CantileverHinfSlave : public Controller {
 public:
  /// Synthesises both axes (≈0.5 s each) and discretises them.
  explicit CantileverHinfSlave(const CantileverHinfParams& p);
  /// Uses designs computed before (a cache), e.g. by synthesize_hinf with the same weights.
  CantileverHinfSlave(const CantileverHinfParams& p, HinfDesign y, HinfDesign z);

  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  Outgoing outgoing(const core::Measurement& local) const override;
  void reset() override;
  const char* fault_event() const override { return fault_; }

  const HinfDesign& design_y() const { return dy_; }
  const HinfDesign& design_z() const { return dz_; }
  const Eigen::Vector2d& reference_um() const { return ref_um_; }
  const CantileverHinfParams& params() const { return p_; }

 private:
  void discretize(double dt_s);

  CantileverHinfParams p_;
  HinfDesign dy_, dz_;
  DiscreteSiso ky_, kz_;
  double dt_s_ = 0.0;
  Eigen::Vector2d ref_um_ = Eigen::Vector2d::Zero();
  const char* fault_ = nullptr;
};

/// Closed-loop step of one axis from rest: the plant `pp` (Hall estimate as feedback) under
/// `ctrl`, reference 0 -> r_um at t = 0, for duration_s at the controller's rate. Figures from
/// the TRUE displacement (the paper's laser); y_um/u_V receive the records when non-null.
StepFigures simulate_cantilever_step(const plant::CantileverParams& pp, CantileverHinfSlave& ctrl,
                                     plant::CantileverAxis axis, double r_um, double duration_s,
                                     std::vector<double>* y_um = nullptr, std::vector<double>* u_V = nullptr);

}  // namespace teleop::control
