#pragma once
// PID position–position coupling of the low-cost SCARA teleoperator (Cahyadi et al., IJRA 2012,
// seeds 001/004, eq. 13–15), per joint j, on master and slave alike:
//     e_j  = x_remote,d − x_local            (STABILIZING sign; see below)
//     u_j  = kp e_j + ki ∫ e_j dt + kd (ẋ_remote,d − ẋ_local)
// with the remote position/velocity as received (delayed) over the network.
// Sign: eq. 14–15 print e = x_local − x_remote,d. With u a positive actuator input (eq. 13) that is
// positive feedback — the arms run away from each other (tests/unit/control/pid_coupling_test.cpp
// shows it). CouplingSign::AsPrinted keeps the printed law for that comparison only.
// Output: Command.effort[j] is the MOTOR VOLTAGE in V for plant::ScaraPlant (the paper's LabVIEW
// loop wrote the Sabertooth input; with the printed gains as V/rad, V·s/rad, V/(rad·s) a 1 rad error
// asks 5–8 V of 12 V, which matches the hardware; read as N·m/rad they would saturate the 0.74 N·m
// stall torque at 0.1 rad). Gains default to the paper's: link 1 (5, 1, 2), link 2 (8, 2, 3).
// Anti-windup: the integral state is clamped so |ki ∫e| <= integral_limit_V; the output is then
// clamped to ±output_limit_V. Remote invalid (none received yet, stale, rejected): HOLD — no
// integration and zero coupling output (the drive at 0 V brakes the arm through its back-EMF;
// holding with damping is the safety layer's job). Non-finite local/remote data: same as invalid.
#include "teleop/control/controller.hpp"
#include "teleop/plant/scara.hpp"

#include <array>

namespace teleop::control {

struct PidGains {
  double kp = 0.0;  ///< V/rad
  double ki = 0.0;  ///< V/(rad·s)
  double kd = 0.0;  ///< V·s/rad
};

struct PidCouplingGains {
  PidGains link1{5.0, 1.0, 2.0};
  PidGains link2{8.0, 2.0, 3.0};
};

/// FINDING (docs/scara.md §6): on the identified plant (eq. 9 with its 0.049 s dead time in the loop,
/// 15.9 Hz pot filter) the printed gains read in V/rad make joint 2 oscillate (kd = 3 V·s/rad is
/// ~5× the velocity-loop limit ≈ 0.65 set by the dead time). This set, found by a grid search on
/// the same plant for a 0.5 Hz tracking task, is stable on both joints: link 1 (5, 1, 0.8),
/// link 2 (3, 0.6, 0.2). The printed set stays the default (docs/architecture.md: "gains as printed").
inline PidCouplingGains scara_retuned_gains() { return {{5.0, 1.0, 0.8}, {3.0, 0.6, 0.2}}; }

/// Gains for the pair whose slave has the inertia feed-forward (docs/scara.md §6), both sides: link 1
/// (5, 0, 0.8), link 2 (3, 0, 0.3); no integral (it adds phase lag at the 0.5 Hz task).
inline PidCouplingGains scara_follower_gains() { return {{5.0, 0.0, 0.8}, {3.0, 0.0, 0.3}}; }

enum class CouplingSign { Stabilizing, AsPrinted };

/// [R] Model feed-forward of the remote motion (docs/scara.md §6): u += J_ff ẍ_remote,d + B_ff ẋ_remote,d,
/// with J_ff, B_ff the arm's voltage-referred inertia and damping (J Ra/Kt, Ke + B Ra/Kt). Why: with a
/// PD alone, two identical arms give X_s/X_m = C/(Z + C) (Z = the arm's V-to-θ impedance), i.e. the
/// slave is a mass on the coupling spring and overshoots below its resonance (×1.3 at 0.5 Hz for
/// kp = 5 V/rad on joint 1); with the feed-forward it is (C + Ẑ)/(Z + C) ≈ 1. For the follower
/// (slave) only: on both sides the master would lose its own inertia under the operator's hand.
/// ẍ_remote is a first-order filtered difference of the received velocity (accel_filter_hz).
struct PidFeedforward {
  bool enabled = false;
  std::array<double, 2> inertia_V_s2_per_rad{0.0, 0.0};
  std::array<double, 2> damping_V_s_per_rad{0.0, 0.0};
  double accel_filter_hz = 10.0;
};

/// The feed-forward model of a SCARA arm: J_j Ra/Kt (J_1 = p1 + 2 p3 + Jr at θ2 = 0, J_2 = p2 + Jr)
/// and Ke + B Ra/Kt per joint; enabled.
PidFeedforward scara_feedforward(const plant::ScaraParams& p);

struct PidCouplingParams {
  PidCouplingGains gains;
  PidFeedforward feedforward{};
  double integral_limit_V = 6.0;   ///< |ki ∫e| clamp per joint (half the 12 V supply)
  double output_limit_V = 12.0;    ///< |u| clamp per joint (Sabertooth supply)
  CouplingSign sign = CouplingSign::Stabilizing;
};

class PidCoupling : public Controller {
 public:
  /// Keys: "gains.link1.kp" ... "gains.link2.kd" (finite, >= 0), "integral_limit_V", "output_limit_V".
  explicit PidCoupling(const PidCouplingParams& p = {});
  core::Command step(const core::Measurement& local, const core::RemoteView& remote, double dt_s) override;
  void reset() override;

  /// ∫e dt per joint (after clamping), rad·s.
  const std::array<double, 2>& integral() const { return integral_; }
  const PidCouplingParams& params() const { return p_; }

 private:
  PidCouplingParams p_;
  std::array<PidGains, 2> g_;
  std::array<double, 2> integral_{0.0, 0.0};
  std::array<double, 2> accel_{0.0, 0.0}, v_prev_{0.0, 0.0};
  bool have_v_ = false;
};

}  // namespace teleop::control
