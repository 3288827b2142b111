#include "teleop/control/hinf.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <string>

#include "teleop/core/error.hpp"

// SLICOT 5.0, SB10FD: H∞ (sub)optimal n-state controller for a given γ (Glover & Doyle 1988).
extern "C" void sb10fd_(const int* n, const int* m, const int* np, const int* ncon, const int* nmeas,
                        const double* gamma, const double* a, const int* lda, const double* b, const int* ldb,
                        const double* c, const int* ldc, const double* d, const int* ldd, double* ak,
                        const int* ldak, double* bk, const int* ldbk, double* ck, const int* ldck, double* dk,
                        const int* lddk, double* rcond, const double* tol, int* iwork, double* dwork,
                        const int* ldwork, int* bwork, int* info);

namespace teleop::control {

using plant::StateSpace;

void validate(const MixedSensitivityWeights& w, const std::string& prefix) {
  core::require_range(prefix + "tr_s", w.tr_s, 1e-6, 1e3);
  core::require_range(prefix + "eps", w.eps, 1e-9, 10.0);
  core::require_range(prefix + "k", w.k, 1e-6, 1e6);
  core::require_range(prefix + "tr_b_s", w.tr_b_s, 1e-6, 1e3);
  core::require_range(prefix + "eps_b", w.eps_b, 1e-9, 10.0);
  core::require_range(prefix + "k_b", w.k_b, 1e-6, 1e6);
  core::require_range(prefix + "delta_max_um", w.delta_max_um, 1e-6, 1e6);
  core::require_range(prefix + "u_max_V", w.u_max_V, 1e-6, 1e6);
}

namespace {

StateSpace scaled(StateSpace s, double k) {
  s.C *= k;
  s.D *= k;
  return s;
}

}  // namespace

StateSpace weight_w1(const MixedSensitivityWeights& w) {
  validate(w);
  // W1 = (s + 3/tr) / (k s + n1):  n1 = 3ε/tr (reconstructed) or 3/ε (printed).
  const double n1 = w.form == WeightForm::Reconstructed ? 3.0 * w.eps / w.tr_s : 3.0 / w.eps;
  return scaled(plant::first_order_section(3.0 / w.tr_s, n1 / w.k), 1.0 / w.k);
}

StateSpace weight_w3(const MixedSensitivityWeights& w) {
  validate(w);
  const bool rec = w.form == WeightForm::Reconstructed;
  const double n1 = rec ? 3.0 * w.eps / w.tr_s : 3.0 / w.eps;
  const double nb = rec ? 3.0 * w.eps_b / w.tr_b_s : 3.0 / w.eps_b;
  // W3 = (W1 W3) · (1/W1) = [(s + 3/tr_b)/(k_b s + nb)] · [(k s + n1)/(s + 3/tr)].
  return scaled(plant::series(plant::first_order_section(3.0 / w.tr_b_s, nb / w.k_b),
                              plant::first_order_section(n1 / w.k, 3.0 / w.tr_s)),
                w.k / w.k_b);
}

double weight_w2(const MixedSensitivityWeights& w) {
  validate(w);
  return w.form == WeightForm::Reconstructed ? w.delta_max_um / w.u_max_V : w.u_max_V / w.delta_max_um;
}

StateSpace generalized_plant(const StateSpace& G, const MixedSensitivityWeights& w) {
  plant::validate(G);
  if (G.inputs() != 1 || G.outputs() != 1) throw core::ParamError("G", "must be SISO");
  const StateSpace W1 = weight_w1(w), W3 = weight_w3(w);
  const double W2 = weight_w2(w);
  const Eigen::Index n1 = W1.states(), n3 = W3.states(), ng = G.states(), n = n1 + n3 + ng;
  StateSpace P;
  P.A = Eigen::MatrixXd::Zero(n, n);
  P.B = Eigen::MatrixXd::Zero(n, 3);
  P.C = Eigen::MatrixXd::Zero(3, n);
  P.D = Eigen::MatrixXd::Zero(3, 3);
  // e = δr − W3 I − G U  (rows of the output map for e)
  Eigen::MatrixXd Ce(1, n);
  Ce << Eigen::MatrixXd::Zero(1, n1), -W3.C, -G.C;
  Eigen::MatrixXd De(1, 3);
  De << 1.0, -W3.D(0, 0), -G.D(0, 0);
  // States [x_W1, x_W3, x_G].
  P.A.block(n1, n1, n3, n3) = W3.A;
  P.A.block(n1 + n3, n1 + n3, ng, ng) = G.A;
  P.B.block(n1, 1, n3, 1) = W3.B;
  P.B.block(n1 + n3, 2, ng, 1) = G.B;
  P.A.topLeftCorner(n1, n1) = W1.A;
  P.A.topRows(n1) += W1.B * Ce;
  P.B.topRows(n1) += W1.B * De;
  // O1 = W1 e
  P.C.row(0) = W1.D * Ce;
  P.C.block(0, 0, 1, n1) += W1.C;
  P.D.row(0) = W1.D * De;
  // O2 = W2 U
  P.D(1, 2) = W2;
  // y = e
  P.C.row(2) = Ce;
  P.D.row(2) = De;
  return P;
}

StateSpace lft_lower(const StateSpace& P, const StateSpace& K, int nmeas, int ncon) {
  const Eigen::Index n = P.A.rows(), nk = K.A.rows();
  const Eigen::Index m1 = P.D.cols() - ncon, p1 = P.D.rows() - nmeas;
  if (K.D.rows() != ncon || K.D.cols() != nmeas) throw core::ParamError("K", "size does not match ncon × nmeas");
  const Eigen::MatrixXd B1 = P.B.leftCols(m1), B2 = P.B.rightCols(ncon);
  const Eigen::MatrixXd C1 = P.C.topRows(p1), C2 = P.C.bottomRows(nmeas);
  const Eigen::MatrixXd D11 = P.D.topLeftCorner(p1, m1), D12 = P.D.topRightCorner(p1, ncon);
  const Eigen::MatrixXd D21 = P.D.bottomLeftCorner(nmeas, m1), D22 = P.D.bottomRightCorner(nmeas, ncon);
  const Eigen::MatrixXd I_DD = Eigen::MatrixXd::Identity(ncon, ncon) - K.D * D22;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(I_DD);
  if (!lu.isInvertible()) throw core::ParamError("K", "I − DK·D22 is singular: the loop is ill-posed");
  const Eigen::MatrixXd Lx = lu.solve(K.D * C2), Lk = lu.solve(K.C), Lw = lu.solve(K.D * D21);
  const Eigen::MatrixXd yx = C2 + D22 * Lx, yk = D22 * Lk, yw = D21 + D22 * Lw;
  StateSpace c;
  c.A = Eigen::MatrixXd::Zero(n + nk, n + nk);
  c.A.topLeftCorner(n, n) = P.A + B2 * Lx;
  c.A.topRightCorner(n, nk) = B2 * Lk;
  c.A.bottomLeftCorner(nk, n) = K.B * yx;
  c.A.bottomRightCorner(nk, nk) = K.A + K.B * yk;
  c.B = Eigen::MatrixXd::Zero(n + nk, m1);
  c.B.topRows(n) = B1 + B2 * Lw;
  c.B.bottomRows(nk) = K.B * yw;
  c.C = Eigen::MatrixXd::Zero(p1, n + nk);
  c.C.leftCols(n) = C1 + D12 * Lx;
  c.C.rightCols(nk) = D12 * Lk;
  c.D = D11 + D12 * Lw;
  return c;
}

std::vector<double> log_grid(double w_lo, double w_hi, int n) {
  std::vector<double> g(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) g[static_cast<std::size_t>(i)] = w_lo * std::pow(w_hi / w_lo, i / double(n - 1));
  return g;
}

double hinf_norm_on_grid(const StateSpace& sys, const std::vector<double>& grid) {
  double peak = 0.0;
  for (double w : grid) {
    const Eigen::MatrixXcd g = plant::frequency_response(sys, w);
    Eigen::JacobiSVD<Eigen::MatrixXcd> svd(g);
    peak = std::max(peak, svd.singularValues()(0));
  }
  return peak;
}

namespace {

const char* sb10fd_diagnosis(int info) {
  switch (info) {
    case 1: return "[A − jωI, B2; C1, D12] loses column rank (a jω-axis zero from U to the weighted outputs)";
    case 2: return "[A − jωI, B1; C2, D21] loses row rank (a jω-axis zero from the exogenous inputs to e)";
    case 3: return "D12 has not full column rank (W2 = 0?)";
    case 4: return "D21 has not full row rank";
    case 5: return "the SVD did not converge";
    case 6: return "γ too small: the controller is not admissible";
    case 7: return "the X-Riccati equation has no stabilizing solution at this γ";
    case 8: return "the Y-Riccati equation has no stabilizing solution at this γ";
    case 9: return "det(I + Tu·D11hat·Ty·D22) = 0";
    default: return "unknown";
  }
}

struct Attempt {
  int info = -100;
  bool stable = false;
  StateSpace K;
  StateSpace cl;
  double rcond[4] = {0, 0, 0, 0};
  double norm = 0.0;
};

Attempt try_gamma(const StateSpace& P, double gamma) {
  const int n = static_cast<int>(P.A.rows()), m = static_cast<int>(P.B.cols()), np = static_cast<int>(P.C.rows());
  const int ncon = 1, nmeas = 1;
  const int m1 = m - ncon, m2 = ncon, np1 = np - nmeas, np2 = nmeas;
  const int q = std::max({m1, m2, np1, np2});
  const int ldwork =
      2 * (2 * q * (3 * q + 2 * n) +
           std::max({1, (n + q) * (n + q + 6), q * (q + std::max({n, q, 5}) + 1),
                     2 * n * (n + 2 * q) +
                         std::max({1, 4 * q * q + std::max(2 * q, 3 * n * n + std::max(2 * n * q, 10 * n * n + 12 * n + 5)),
                                   q * (3 * n + 3 * q + std::max(2 * n, 4 * q + std::max(n, q)))})}));
  const int liwork = std::max(2 * std::max({n, m - ncon, np - nmeas, ncon}), n * n);
  Eigen::MatrixXd A = P.A, B = P.B, C = P.C, D = P.D;  // column-major, as Fortran wants
  Eigen::MatrixXd AK = Eigen::MatrixXd::Zero(n, n), BK = Eigen::MatrixXd::Zero(n, nmeas);
  Eigen::MatrixXd CK = Eigen::MatrixXd::Zero(ncon, n), DK = Eigen::MatrixXd::Zero(ncon, nmeas);
  std::vector<int> iwork(static_cast<std::size_t>(liwork)), bwork(static_cast<std::size_t>(2 * n));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  Attempt a;
  const double tol = 0.0;  // default sqrt(eps)
  int lda = std::max(1, n), ldb = lda, ldc = std::max(1, np), ldd = ldc, ldak = lda, ldbk = lda, ldck = 1, lddk = 1;
  sb10fd_(&n, &m, &np, &ncon, &nmeas, &gamma, A.data(), &lda, B.data(), &ldb, C.data(), &ldc, D.data(), &ldd,
          AK.data(), &ldak, BK.data(), &ldbk, CK.data(), &ldck, DK.data(), &lddk, a.rcond, &tol, iwork.data(),
          dwork.data(), &ldwork, bwork.data(), &a.info);
  if (a.info != 0) return a;
  a.K = StateSpace{AK, BK, CK, DK};
  if (!AK.allFinite() || !BK.allFinite() || !CK.allFinite() || !DK.allFinite()) {
    a.info = -99;
    return a;
  }
  try {
    a.cl = lft_lower(P, a.K, nmeas, ncon);
  } catch (const core::ParamError&) {
    a.info = -98;
    return a;
  }
  const Eigen::VectorXcd ev = a.cl.A.eigenvalues();
  a.stable = ev.allFinite() && ev.real().maxCoeff() < 0.0;
  if (a.stable) {
    // SB10FD does not test X >= 0, Y >= 0, ρ(XY) < γ² (SB10AD's documentation says as much and
    // tests stability only): below γ_opt it can return a stabilizing controller that misses the
    // bound. The bound itself is the test: ‖F_l(P, K)‖∞ <= γ, evaluated on a grid refined at the
    // closed-loop poles' frequencies.
    std::vector<double> grid = log_grid(1e-3, 1e6, 1200);
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      const double wn = std::abs(ev(i)), wd = std::abs(ev(i).imag());
      for (double f : {0.97, 0.99, 1.0, 1.01, 1.03}) {
        grid.push_back(f * wn);
        if (wd > 0) grid.push_back(f * wd);
      }
    }
    a.norm = hinf_norm_on_grid(a.cl, grid);
  }
  return a;
}

bool ok(const Attempt& a, double gamma) { return a.info == 0 && a.stable && a.norm <= gamma * (1.0 + 1e-6); }

}  // namespace

HinfDesign synthesize_hinf(const StateSpace& G, const MixedSensitivityWeights& w, const HinfOptions& opt,
                           const std::string& prefix) {
  validate(w, prefix + "weights.");
  core::require_range(prefix + "synthesis.gamma_max", opt.gamma_max, 1e-6, 1e12);
  core::require_range(prefix + "synthesis.rel_tol", opt.rel_tol, 1e-9, 0.5);
  core::require_range(prefix + "synthesis.backoff", opt.backoff, 0.0, 1.0);
  const StateSpace P = generalized_plant(G, w);
  HinfDesign d;
  d.P = P;
  // Find a feasible upper bound by doubling from a small γ, then bisect.
  double lo = 0.0, hi = std::min(1e-2, opt.gamma_max);
  Attempt a = try_gamma(P, hi);
  ++d.iterations;
  int last_info = a.info;
  while (!ok(a, hi)) {
    if (a.info >= 1 && a.info <= 5) {
      throw core::ParamError(prefix + "weights", std::string("the H∞ problem violates SB10FD's assumptions: ") +
                                                     sb10fd_diagnosis(a.info));
    }
    if (hi >= opt.gamma_max) {
      throw core::ParamError(
          prefix + "weights",
          "no stabilizing H∞ controller with γ <= gamma_max = " + core::fmt_value(opt.gamma_max) + " (last: " +
              (last_info > 0    ? sb10fd_diagnosis(last_info)
               : last_info == 0 ? "closed loop unstable or above the bound"
                                : "non-finite controller") +
              "): relax the weights (settling time, static error, u_max_V) or raise synthesis.gamma_max");
    }
    lo = hi;
    hi = std::min(2.0 * hi, opt.gamma_max);
    a = try_gamma(P, hi);
    ++d.iterations;
    last_info = a.info;
  }
  while (hi - lo > opt.rel_tol * hi) {
    const double mid = 0.5 * (lo + hi);
    const Attempt t = try_gamma(P, mid);
    ++d.iterations;
    if (ok(t, mid)) hi = mid;
    else lo = mid;
  }
  d.gamma_min = hi;
  d.gamma_used = std::min(hi * (1.0 + opt.backoff), std::max(hi, opt.gamma_max));
  a = try_gamma(P, d.gamma_used);
  ++d.iterations;
  if (!ok(a, d.gamma_used)) {
    // The backed-off γ is larger, so it is feasible in exact arithmetic; use γ_min's controller.
    d.gamma_used = hi;
    a = try_gamma(P, hi);
    ++d.iterations;
    if (!ok(a, hi)) throw core::ParamError(prefix + "weights", "SB10FD failed at the γ bisection found feasible");
  }
  d.controller = a.K;
  d.closed_loop = a.cl;
  d.order = a.K.states();
  d.controller_poles = a.K.A.eigenvalues();
  d.closed_loop_poles = a.cl.A.eigenvalues();
  std::copy(a.rcond, a.rcond + 4, d.rcond);
  return d;
}

plant::DiscreteStateSpace discretize_tustin(const StateSpace& sys, double dt_s) {
  plant::validate(sys);
  core::require_positive("dt_s", dt_s);
  const Eigen::Index n = sys.A.rows();
  plant::DiscreteStateSpace d;
  d.dt_s = dt_s;
  if (n == 0) {
    d.Ad.resize(0, 0);
    d.Bd.resize(0, sys.D.cols());
    d.C = sys.C;
    d.D = sys.D;
    return d;
  }
  const double a = 0.5 * dt_s;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(I - a * sys.A);
  if (!lu.isInvertible()) throw core::ParamError("dt_s", "I − A·dt/2 is singular (a pole at s = 2/dt)");
  const Eigen::MatrixXd M = lu.inverse();
  d.Ad = M * (I + a * sys.A);
  d.Bd = M * sys.B * dt_s;
  d.C = sys.C * M;
  d.D = sys.D + sys.C * M * sys.B * a;
  return d;
}

DiscreteSiso::DiscreteSiso(plant::DiscreteStateSpace d) : d_(std::move(d)), x_(Eigen::VectorXd::Zero(d_.Ad.rows())) {
  if (!d_.Ad.allFinite() || !d_.Bd.allFinite() || !d_.C.allFinite() || !d_.D.allFinite()) {
    throw core::ParamError("controller", "non-finite matrices");
  }
}

double DiscreteSiso::step(double e) {
  if (!std::isfinite(e)) e = 0.0;
  double u = d_.D(0, 0) * e;
  if (x_.size() > 0) {
    u += d_.C.row(0).dot(x_);
    x_ = d_.Ad * x_ + d_.Bd.col(0) * e;
  }
  return u;
}

StepFigures step_figures(const std::vector<double>& y, const std::vector<double>& u, double dt_s, double y0,
                         double r) {
  StepFigures f;
  const double span = std::abs(r - y0);
  if (y.empty() || span == 0.0) return f;
  const double sgn = r > y0 ? 1.0 : -1.0;
  const double band = 0.02 * span;
  std::size_t last_out = 0;
  bool any_out = false;
  for (std::size_t k = 0; k < y.size(); ++k) {
    if (std::abs(y[k] - r) > band) {
      last_out = k;
      any_out = true;
    }
    f.overshoot_pct = std::max(f.overshoot_pct, 100.0 * (y[k] - r) * sgn / span);
  }
  f.settled = !any_out || last_out + 1 < y.size();
  f.settling_s = any_out ? static_cast<double>(last_out + 1) * dt_s : 0.0;
  const std::size_t tail = std::max<std::size_t>(1, y.size() / 10);
  double mean = 0.0;
  for (std::size_t k = y.size() - tail; k < y.size(); ++k) mean += y[k];
  mean /= static_cast<double>(tail);
  f.static_error_pct = 100.0 * std::abs(mean - r) / span;
  for (double v : u) f.peak_u_V = std::max(f.peak_u_V, std::abs(v));
  return f;
}

}  // namespace teleop::control
