#include "teleop/plant/lti.hpp"

#include "teleop/core/error.hpp"

#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace teleop::plant {

namespace {

bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

void require_size(const char* key, const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) {
    throw core::ParamError(key, "expected " + std::to_string(rows) + "x" + std::to_string(cols) +
                                    ", got " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()));
  }
}

}  // namespace

void validate(const StateSpace& sys) {
  const Eigen::Index n = sys.A.rows();
  if (sys.A.cols() != n) throw core::ParamError("A", "must be square");
  const Eigen::Index m = sys.D.cols();
  const Eigen::Index p = sys.D.rows();
  if (m == 0 || p == 0) throw core::ParamError("D", "must have at least one input and one output");
  require_size("B", sys.B, n, m);
  require_size("C", sys.C, p, n);
  if (!all_finite(sys.A)) throw core::ParamError("A", "entries must be finite");
  if (!all_finite(sys.B)) throw core::ParamError("B", "entries must be finite");
  if (!all_finite(sys.C)) throw core::ParamError("C", "entries must be finite");
  if (!all_finite(sys.D)) throw core::ParamError("D", "entries must be finite");
}

DiscreteStateSpace discretize_zoh(const StateSpace& sys, double dt_s) {
  validate(sys);
  core::require_positive("dt_s", dt_s);
  const Eigen::Index n = sys.A.rows();
  const Eigen::Index m = sys.B.cols();
  DiscreteStateSpace d;
  d.C = sys.C;
  d.D = sys.D;
  d.dt_s = dt_s;
  if (n == 0) {
    d.Ad.resize(0, 0);
    d.Bd.resize(0, m);
    return d;
  }
  // Van Loan: one exponential gives both Ad and the ZOH input integral, even for singular A.
  Eigen::MatrixXd blk = Eigen::MatrixXd::Zero(n + m, n + m);
  blk.topLeftCorner(n, n) = sys.A * dt_s;
  blk.topRightCorner(n, m) = sys.B * dt_s;
  const Eigen::MatrixXd e = blk.exp();
  d.Ad = e.topLeftCorner(n, n);
  d.Bd = e.topRightCorner(n, m);
  return d;
}

StateSpace tf_to_ss(const std::vector<double>& num, const std::vector<double>& den) {
  if (den.empty()) throw core::ParamError("den", "needs at least one coefficient");
  if (num.empty()) throw core::ParamError("num", "needs at least one coefficient");
  for (double v : den) {
    if (!std::isfinite(v)) throw core::ParamError("den", "coefficients must be finite");
  }
  for (double v : num) {
    if (!std::isfinite(v)) throw core::ParamError("num", "coefficients must be finite");
  }
  if (den.front() == 0.0) throw core::ParamError("den", "leading coefficient must be non-zero");
  const std::size_t n = den.size() - 1;
  if (num.size() > den.size()) {
    throw core::ParamError("num", "improper transfer function: numerator degree " +
                                      std::to_string(num.size() - 1) + " > denominator degree " +
                                      std::to_string(n));
  }
  const double a0 = den.front();
  // a[i] and b[i] multiply s^(n-i), normalised so that a[0] = 1; b padded to n+1 on the left.
  std::vector<double> a(n + 1), b(n + 1, 0.0);
  for (std::size_t i = 0; i <= n; ++i) a[i] = den[i] / a0;
  for (std::size_t i = 0; i < num.size(); ++i) b[n + 1 - num.size() + i] = num[i] / a0;

  StateSpace s;
  const auto ni = static_cast<Eigen::Index>(n);
  s.A = Eigen::MatrixXd::Zero(ni, ni);
  s.B = Eigen::MatrixXd::Zero(ni, 1);
  s.C = Eigen::MatrixXd::Zero(1, ni);
  s.D = Eigen::MatrixXd::Constant(1, 1, b[0]);
  if (n == 0) return s;
  for (Eigen::Index i = 0; i + 1 < ni; ++i) s.A(i, i + 1) = 1.0;
  for (std::size_t j = 0; j < n; ++j) {
    // state x_{j+1} = v^{(j)} carries the coefficient of s^j, i.e. index n - j.
    const auto col = static_cast<Eigen::Index>(j);
    s.A(ni - 1, col) = -a[n - j];
    s.C(0, col) = b[n - j] - a[n - j] * b[0];
  }
  s.B(ni - 1, 0) = 1.0;
  return s;
}

Eigen::MatrixXd dc_gain(const StateSpace& sys) {
  validate(sys);
  if (sys.A.rows() == 0) return sys.D;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(sys.A);
  if (!lu.isInvertible()) throw core::ParamError("A", "singular: the system has no finite DC gain");
  return sys.D - sys.C * lu.solve(sys.B);
}


StateSpace series(const StateSpace& a, const StateSpace& b) {
  validate(a);
  validate(b);
  if (a.outputs() != b.inputs()) {
    throw core::ParamError("b", "has " + std::to_string(b.inputs()) + " inputs, a has " +
                                    std::to_string(a.outputs()) + " outputs");
  }
  const Eigen::Index na = a.A.rows(), nb = b.A.rows();
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(na + nb, na + nb);
  s.A.topLeftCorner(na, na) = a.A;
  s.A.bottomLeftCorner(nb, na) = b.B * a.C;
  s.A.bottomRightCorner(nb, nb) = b.A;
  s.B = Eigen::MatrixXd::Zero(na + nb, a.D.cols());
  s.B.topRows(na) = a.B;
  s.B.bottomRows(nb) = b.B * a.D;
  s.C = Eigen::MatrixXd::Zero(b.D.rows(), na + nb);
  s.C.leftCols(na) = b.D * a.C;
  s.C.rightCols(nb) = b.C;
  s.D = b.D * a.D;
  return s;
}

StateSpace first_order_section(double z, double p) {
  if (!std::isfinite(z)) throw core::ParamError("z", "must be finite");
  if (!std::isfinite(p)) throw core::ParamError("p", "must be finite");
  // (s + z)/(s + p) = 1 + (z − p)/(s + p)
  StateSpace s;
  s.A = Eigen::MatrixXd::Constant(1, 1, -p);
  s.B = Eigen::MatrixXd::Constant(1, 1, 1.0);
  s.C = Eigen::MatrixXd::Constant(1, 1, z - p);
  s.D = Eigen::MatrixXd::Constant(1, 1, 1.0);
  return s;
}

StateSpace second_order_section(double a1, double a0, double b1, double b0) {
  for (auto [k, v] : {std::pair{"a1", a1}, {"a0", a0}, {"b1", b1}}) {
    if (!std::isfinite(v)) throw core::ParamError(k, "must be finite");
  }
  core::require_positive("b0", b0);
  const double w = std::sqrt(b0);
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(2, 2);
  s.A << 0.0, w, -w, -b1;
  s.B = Eigen::MatrixXd::Zero(2, 1);
  s.B(1, 0) = 1.0;
  s.C = Eigen::MatrixXd::Zero(1, 2);
  // y = v'' + a1 v' + a0 v with v'' = u − b1 v' − b0 v.
  s.C << (a0 - b0) / w, a1 - b1;
  s.D = Eigen::MatrixXd::Constant(1, 1, 1.0);
  return s;
}

Eigen::MatrixXcd frequency_response(const StateSpace& sys, double w_rad_s) {
  validate(sys);
  const Eigen::Index n = sys.A.rows();
  if (n == 0) return sys.D.cast<std::complex<double>>();
  const Eigen::MatrixXcd jwI = std::complex<double>(0.0, w_rad_s) * Eigen::MatrixXcd::Identity(n, n);
  const Eigen::MatrixXcd M = jwI - sys.A.cast<std::complex<double>>();
  return sys.C.cast<std::complex<double>>() * M.partialPivLu().solve(sys.B.cast<std::complex<double>>()) +
         sys.D.cast<std::complex<double>>();
}

LtiSystem::LtiSystem(const StateSpace& sys, double dt_s)
    : d_(discretize_zoh(sys, dt_s)),
      x_(Eigen::VectorXd::Zero(d_.Ad.rows())),
      y_(Eigen::VectorXd::Zero(d_.C.rows())),
      u1_(Eigen::VectorXd::Zero(d_.D.cols())) {}

const Eigen::VectorXd& LtiSystem::step(const Eigen::VectorXd& u) {
  if (x_.size() > 0) x_ = d_.Ad * x_ + d_.Bd * u;
  y_.noalias() = d_.D * u;
  if (x_.size() > 0) y_.noalias() += d_.C * x_;
  return y_;
}

double LtiSystem::step(double u) {
  u1_.setZero();
  u1_(0) = u;
  return step(u1_)(0);
}

DeadTime::DeadTime(double delay_s, double dt_s, int channels, double initial)
    : steps_(0), channels_(channels), dt_s_(dt_s) {
  core::require_nonnegative("delay_s", delay_s);
  core::require_positive("dt_s", dt_s);
  if (channels < 1) throw core::ParamError("channels", "must be >= 1");
  steps_ = static_cast<std::size_t>(std::llround(delay_s / dt_s));
  ring_.assign(steps_ * static_cast<std::size_t>(channels_), initial);
  out_ = Eigen::VectorXd::Constant(channels_, initial);
}

double DeadTime::push(double u) {
  if (steps_ == 0) return u;
  const std::size_t i = head_ * static_cast<std::size_t>(channels_);
  const double old = ring_[i];
  ring_[i] = u;
  head_ = (head_ + 1) % steps_;
  return old;
}

const Eigen::VectorXd& DeadTime::push(const Eigen::Ref<const Eigen::VectorXd>& u) {
  if (steps_ == 0) {
    for (int c = 0; c < channels_; ++c) out_(c) = u(c);
    return out_;
  }
  const std::size_t base = head_ * static_cast<std::size_t>(channels_);
  for (int c = 0; c < channels_; ++c) {
    const auto k = base + static_cast<std::size_t>(c);
    out_(c) = ring_[k];
    ring_[k] = u(c);
  }
  head_ = (head_ + 1) % steps_;
  return out_;
}

void DeadTime::reset(double initial) {
  std::fill(ring_.begin(), ring_.end(), initial);
  out_.setConstant(initial);
  head_ = 0;
}

}  // namespace teleop::plant
