#include "teleop/plant/hall_sensor.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/NonLinearOptimization>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::plant {

Eigen::Matrix<double, 8, 1> HallCoefficients::as_vector() const {
  Eigen::Matrix<double, 8, 1> v;
  v << A, B, C, D, E, F, G, H;
  return v;
}

HallCoefficients HallCoefficients::from_vector(const Eigen::Matrix<double, 8, 1>& v) {
  return HallCoefficients{v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7)};
}

void validate(const HallCoefficients& c, const std::string& prefix) {
  const char* names[] = {"A", "B", "C", "D", "E", "F", "G", "H"};
  const auto v = c.as_vector();
  for (int i = 0; i < 8; ++i) {
    if (!std::isfinite(v(i))) throw core::ParamError(prefix + names[i], "must be finite");
  }
  const double det = c.A * c.F - c.B * c.E;
  const double scale = std::abs(c.A * c.F) + std::abs(c.B * c.E);
  if (!(std::abs(det) > 1e-9 * scale) || scale == 0.0) {
    throw core::ParamError(prefix + "F", "A F − B E = " + core::fmt_value(det) +
                                             ": the sensors do not resolve both directions");
  }
}

Eigen::Vector2d hall_field_mT(const HallCoefficients& c, double dy_um, double dz_um) {
  return {c.A * dy_um + c.B * dz_um + c.C * dy_um * dz_um + c.D,
          c.E * dy_um + c.F * dz_um + c.G * dy_um * dz_um + c.H};
}

namespace {

bool inside(const HallWorkspace& ws, double y, double z) {
  return std::isfinite(y) && std::isfinite(z) && std::abs(y) <= ws.y_half_um && std::abs(z) <= ws.z_half_um;
}

// δy from eq. 7's first line for a given δz; NaN when A + C δz vanishes.
double y_from_z(const HallCoefficients& c, double p, double z) {
  const double den = c.A + c.C * z;
  if (den == 0.0) return std::nan("");
  return (p - c.B * z) / den;
}

}  // namespace

HallEstimate hall_invert(const HallCoefficients& c, const Eigen::Vector2d& B_mT, const HallWorkspace& ws) {
  HallEstimate out;
  if (!B_mT.allFinite()) return out;
  const double p = B_mT(0) - c.D;
  const double q = B_mT(1) - c.H;
  const double a2 = c.C * c.F - c.B * c.G;
  const double a1 = c.A * c.F - c.B * c.E + c.G * p - c.C * q;
  const double a0 = c.E * p - c.A * q;
  double roots[2];
  int n_roots = 0;
  if (a2 == 0.0) {
    if (a1 == 0.0) return out;
    roots[n_roots++] = -a0 / a1;
  } else {
    const double disc = a1 * a1 - 4.0 * a2 * a0;
    if (!(disc >= 0.0)) return out;
    const double sq = std::sqrt(disc);
    const double qq = -0.5 * (a1 + (a1 >= 0.0 ? sq : -sq));  // no cancellation (Numerical Recipes 5.6)
    if (qq != 0.0) roots[n_roots++] = a0 / qq;                 // the root continuous with −a0/a1
    roots[n_roots++] = qq / a2;                                // the far root
  }
  for (int i = 0; i < n_roots; ++i) {
    const double z = roots[i];
    const double y = y_from_z(c, p, z);
    if (inside(ws, y, z)) {
      out.valid = true;
      out.y_um = y;
      out.z_um = z;
      return out;
    }
  }
  return out;
}

HallSensor::HallSensor(const HallSensorParams& p) : p_(p), rng_(p.seed) {
  validate(p.coefficients, "coefficients.");
  core::require_nonnegative("noise_mT", p.noise_mT);
}

Eigen::Vector2d HallSensor::read(double dy_um, double dz_um) {
  Eigen::Vector2d b = hall_field_mT(p_.coefficients, dy_um, dz_um);
  if (p_.noise_mT > 0.0) {
    b(0) += p_.noise_mT * rng_.normal();
    b(1) += p_.noise_mT * rng_.normal();
  }
  return b;
}

void validate(const CalibrationPattern& p) {
  if (p.points_y < 2 || p.points_y > 1000) {
    throw core::ParamError("points_y", "value " + std::to_string(p.points_y) +
                                           " outside [2, 1000]: eq. 7 needs at least 2 × 2 points");
  }
  if (p.points_z < 2 || p.points_z > 1000) {
    throw core::ParamError("points_z", "value " + std::to_string(p.points_z) +
                                           " outside [2, 1000]: eq. 7 needs at least 2 × 2 points");
  }
  core::require_positive("y_half_um", p.y_half_um);
  core::require_positive("z_half_um", p.z_half_um);
  if (p.samples_per_point < 1 || p.samples_per_point > 100000) {
    throw core::ParamError("samples_per_point", "value " + std::to_string(p.samples_per_point) +
                                                    " outside [1, 100000]");
  }
  core::require_nonnegative("laser_noise_um", p.laser_noise_um);
}

std::vector<Eigen::Vector2d> calibration_points(const CalibrationPattern& p) {
  validate(p);
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(static_cast<std::size_t>(p.points_y * p.points_z));
  for (int j = 0; j < p.points_z; ++j) {
    const double z = -p.z_half_um + 2.0 * p.z_half_um * j / (p.points_z - 1);
    for (int k = 0; k < p.points_y; ++k) {
      const int i = (j % 2 == 0) ? k : p.points_y - 1 - k;  // boustrophedon: no fly-back
      const double y = -p.y_half_um + 2.0 * p.y_half_um * i / (p.points_y - 1);
      pts.emplace_back(y, z);
    }
  }
  return pts;
}

std::vector<CalibrationSample> collect_calibration(HallSensor& sensor, const CalibrationPattern& p) {
  const auto pts = calibration_points(p);
  SensorRng laser(p.seed);
  std::vector<CalibrationSample> out;
  out.reserve(pts.size());
  const double n = p.samples_per_point;
  for (const auto& d : pts) {
    CalibrationSample s;
    for (int k = 0; k < p.samples_per_point; ++k) {
      s.delta_um += d + p.laser_noise_um * Eigen::Vector2d(laser.normal(), laser.normal());
      s.field_mT += sensor.read(d(0), d(1));
    }
    s.delta_um /= n;
    s.field_mT /= n;
    out.push_back(s);
  }
  return out;
}

namespace {

// Residuals of eq. 7 for LM: r_2i = By_model − By_i, r_2i+1 = Bz_model − Bz_i.
struct Eq7Functor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;

  const std::vector<CalibrationSample>* s;
  int inputs() const { return 8; }
  int values() const { return static_cast<int>(2 * s->size()); }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const HallCoefficients c = HallCoefficients::from_vector(x);
    for (std::size_t i = 0; i < s->size(); ++i) {
      const auto& smp = (*s)[i];
      const Eigen::Vector2d b = hall_field_mT(c, smp.delta_um(0), smp.delta_um(1));
      f(static_cast<Eigen::Index>(2 * i)) = b(0) - smp.field_mT(0);
      f(static_cast<Eigen::Index>(2 * i + 1)) = b(1) - smp.field_mT(1);
    }
    return 0;
  }
  int df(const Eigen::VectorXd&, Eigen::MatrixXd& J) const {
    J.setZero();
    for (std::size_t i = 0; i < s->size(); ++i) {
      const double y = (*s)[i].delta_um(0), z = (*s)[i].delta_um(1);
      const auto r = static_cast<Eigen::Index>(2 * i);
      J(r, 0) = y; J(r, 1) = z; J(r, 2) = y * z; J(r, 3) = 1.0;
      J(r + 1, 4) = y; J(r + 1, 5) = z; J(r + 1, 6) = y * z; J(r + 1, 7) = 1.0;
    }
    return 0;
  }
};

// The points must determine eq. 7's four coefficients per axis: finite, and spanning both axes.
void require_spanning(const std::vector<CalibrationSample>& samples) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(samples.size()), 4);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (!s.delta_um.allFinite() || !s.field_mT.allFinite()) {
      throw core::ParamError("calibration.points", "sample " + std::to_string(i) + " is not finite");
    }
    const double y = s.delta_um(0), z = s.delta_um(1);
    X.row(static_cast<Eigen::Index>(i)) << y, z, y * z, 1.0;
  }
  // Column scaling so the rank test does not depend on units (µm vs µm²).
  const Eigen::VectorXd colscale = X.colwise().norm().transpose();
  Eigen::MatrixXd Xs = X;
  for (Eigen::Index j = 0; j < 4; ++j) {
    if (colscale(j) > 0) Xs.col(j) /= colscale(j);
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Xs);
  qr.setThreshold(1e-9);
  if (qr.rank() < 4) {
    throw core::ParamError("calibration.points", "the " + std::to_string(samples.size()) +
                                                     " points do not determine A…H (rank " +
                                                     std::to_string(qr.rank()) +
                                                     " < 4: they must span both axes, not one line)");
  }
}

}  // namespace

CalibrationResult fit_hall(const std::vector<CalibrationSample>& samples, const HallWorkspace& ws) {
  if (samples.size() < 4) {
    throw core::ParamError("calibration.points", std::to_string(samples.size()) +
                                                     " points: eq. 7 has 4 coefficients per axis, "
                                                     "at least 4 points (2 × 2) are needed");
  }
  require_spanning(samples);

  Eq7Functor fun{&samples};
  Eigen::VectorXd x = Eigen::VectorXd::Zero(8);
  x(0) = 1.0;
  x(5) = 1.0;
  Eigen::LevenbergMarquardt<Eq7Functor> lm(fun);
  lm.parameters.ftol = 1e-15;
  lm.parameters.xtol = 1e-15;
  lm.parameters.maxfev = 2000;
  const auto status = lm.minimize(x);
  if (!x.allFinite() || status == Eigen::LevenbergMarquardtSpace::ImproperInputParameters) {
    throw core::ParamError("calibration.points", "Levenberg–Marquardt failed (status " +
                                                     std::to_string(static_cast<int>(status)) + ")");
  }
  CalibrationResult r;
  r.coefficients = HallCoefficients::from_vector(x);
  r.points = static_cast<int>(samples.size());
  r.lm_iterations = static_cast<int>(lm.iter);
  Eigen::VectorXd f(fun.values());
  fun(x, f);
  r.field_rms_mT = std::sqrt(f.squaredNorm() / static_cast<double>(f.size()));
  double se = 0.0;
  for (const auto& s : samples) {
    const HallEstimate e = hall_invert(r.coefficients, s.field_mT, ws);
    const double err = e.valid ? std::hypot(e.y_um - s.delta_um(0), e.z_um - s.delta_um(1))
                               : std::numeric_limits<double>::infinity();
    se += err * err;
    r.position_max_um = std::max(r.position_max_um, err);
  }
  r.position_rms_um = std::sqrt(se / static_cast<double>(samples.size()));
  return r;
}

}  // namespace teleop::plant
