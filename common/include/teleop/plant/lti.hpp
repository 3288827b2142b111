#pragma once
// Generic linear time-invariant blocks, shared by the plants (SCARA motors, piezo, MMS):
//  - continuous state space  ẋ = A x + B u,  y = C x + D u  (Eigen, dynamic size);
//  - exact zero-order-hold discretisation through the matrix exponential of the block matrix
//      exp([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]]   (Van Loan 1978), so Ad = e^{AT},
//      Bd = ∫0^T e^{Aσ} dσ B — exact for piecewise-constant inputs, no inversion of A needed;
//  - transfer function -> state space in controllable canonical form;
//  - a pure dead time e^{-sτ} as a ring of samples (τ rounded to a whole number of periods).
// docs/architecture.md "Plant": LTI parts are discretised exactly (ZOH via the matrix exponential).
#include <Eigen/Core>
#include <complex>
#include <cstddef>
#include <vector>

namespace teleop::plant {

/// Continuous-time state space. Sizes: A n×n, B n×m, C p×n, D p×m (n may be 0: a static gain D).
struct StateSpace {
  Eigen::MatrixXd A;
  Eigen::MatrixXd B;
  Eigen::MatrixXd C;
  Eigen::MatrixXd D;
  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols() > 0 ? B.cols() : D.cols()); }
  int outputs() const { return static_cast<int>(C.rows() > 0 ? C.rows() : D.rows()); }
};

/// Discrete-time state space x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k], period dt_s.
struct DiscreteStateSpace {
  Eigen::MatrixXd Ad;
  Eigen::MatrixXd Bd;
  Eigen::MatrixXd C;
  Eigen::MatrixXd D;
  double dt_s = 0.0;
};

/// Throws core::ParamError ("A", "B", "C", "D") unless the sizes agree and every entry is finite.
void validate(const StateSpace& sys);

/// Exact ZOH discretisation (block matrix exponential, see the header comment). dt_s > 0.
DiscreteStateSpace discretize_zoh(const StateSpace& sys, double dt_s);

/// G(s) = (num[0] s^m + ... + num[m]) / (den[0] s^n + ... + den[n]), coefficients in DESCENDING
/// powers of s, m <= n (proper), den[0] != 0. Controllable canonical form (states are the
/// derivatives of the internal variable, x1 = v, x2 = v', ...): A is the companion matrix with the
/// last row −[a_n, ..., a_1] (after normalising den[0] = 1), B = e_n, C from the numerator minus the
/// feed-through D = b_0 (only non-zero when m = n). Keys: "num", "den".
StateSpace tf_to_ss(const std::vector<double>& num, const std::vector<double>& den);

/// Steady-state gain G(0) = D − C A⁻¹ B. Throws core::ParamError("A") when A is singular (a pure
/// integrator has no DC gain).
Eigen::MatrixXd dc_gain(const StateSpace& sys);


/// Series connection: u -> a -> b -> y (y = b(a(u))). a.outputs() must equal b.inputs().
/// State order [x_a; x_b]. Keys: "a", "b".
StateSpace series(const StateSpace& a, const StateSpace& b);

/// Biproper first-order section (s + z)/(s + p), one state, well scaled (no large entries).
StateSpace first_order_section(double z, double p);
/// Biproper second-order section (s² + a1 s + a0)/(s² + b1 s + b0), b0 > 0, realised with the
/// states x1 = ω v, x2 = v' (ω = √b0, v'' + b1 v' + b0 v = u), so the entries scale with ω and not
/// ω² (the companion form of a 600 Hz mode carries 1.5e7: the Riccati solvers lose digits on it).
StateSpace second_order_section(double a1, double a0, double b1, double b0);

/// G(jω) = C (jωI − A)⁻¹ B + D, all outputs × inputs, at ω in rad/s.
Eigen::MatrixXcd frequency_response(const StateSpace& sys, double w_rad_s);

/// A discretised LTI system with its state, stepped at a fixed period.
class LtiSystem {
 public:
  /// Discretises `sys` (validated) at dt_s; the state starts at zero.
  LtiSystem(const StateSpace& sys, double dt_s);

  /// Holds `u` for one period, advances the state, returns y at the end of the period:
  /// x ← Ad x + Bd u;  y = C x + D u. After k calls with a constant u the output is the exact
  /// continuous step response at t = k·dt_s.
  const Eigen::VectorXd& step(const Eigen::VectorXd& u);
  /// SISO convenience: first input, first output.
  double step(double u);

  const Eigen::VectorXd& output() const { return y_; }
  const Eigen::VectorXd& state() const { return x_; }
  void set_state(const Eigen::VectorXd& x) { x_ = x; }
  void reset() { x_.setZero(); y_.setZero(); }
  const DiscreteStateSpace& discrete() const { return d_; }
  double dt_s() const { return d_.dt_s; }

 private:
  DiscreteStateSpace d_;
  Eigen::VectorXd x_;
  Eigen::VectorXd y_;
  Eigen::VectorXd u1_;  // scratch for the SISO overload (no allocation in the loop)
};

/// Pure dead time e^{-sτ} at a fixed period: a ring of `steps()` samples per channel. The delay is
/// ROUNDED to the nearest whole number of periods, steps = round(τ / dt); effective_delay_s() says
/// what is realised (|error| <= dt/2). Zero steps is a pass-through. Starts filled with `initial`.
class DeadTime {
 public:
  DeadTime(double delay_s, double dt_s, int channels = 1, double initial = 0.0);

  /// Pushes the current sample, returns the one from steps() periods ago.
  double push(double u);                              ///< channel 0
  const Eigen::VectorXd& push(const Eigen::Ref<const Eigen::VectorXd>& u);  ///< all channels
  std::size_t steps() const { return steps_; }
  double effective_delay_s() const { return static_cast<double>(steps_) * dt_s_; }
  double dt_s() const { return dt_s_; }
  void reset(double initial = 0.0);

 private:
  std::size_t steps_;
  int channels_;
  double dt_s_;
  std::vector<double> ring_;  // steps_ × channels_, row = one sample
  std::size_t head_ = 0;
  Eigen::VectorXd out_;
};

}  // namespace teleop::plant
