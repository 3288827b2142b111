#include "teleop/plant/operator.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace teleop::plant {

namespace {
constexpr double kTwoPi = 6.283185307179586476925;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Parses one CSV field as a finite double; false if it is not entirely a number.
bool parse_double(const std::string& field, double& out) {
  const std::string f = trim(field);
  if (f.empty()) return false;
  char* end = nullptr;
  out = std::strtod(f.c_str(), &end);
  return end == f.c_str() + f.size() && std::isfinite(out);
}

ReferenceParams with_prefix_checked(const ReferenceParams& p) {
  core::require_range("reference.start_s", p.start_s, -1e9, 1e9);
  for (int i = 0; i < 3; ++i) {
    core::require_range("reference.offset[" + std::to_string(i) + "]", p.offset(i), -1e9, 1e9);
    core::require_range("reference.amplitude[" + std::to_string(i) + "]", p.amplitude(i), -1e9, 1e9);
    core::require_range("reference.phase_rad[" + std::to_string(i) + "]", p.phase_rad(i), -1e3, 1e3);
  }
  if (p.kind == ReferenceKind::Sine || p.kind == ReferenceKind::Circle) {
    core::require_positive("reference.frequency_hz", p.frequency_hz);
  }
  if (p.kind == ReferenceKind::Circle) {
    core::require_nonnegative("reference.radius", p.radius);
    const int a = p.plane[0], b = p.plane[1];
    if (a < 0 || a > 2 || b < 0 || b > 2 || a == b) {
      throw core::ParamError("reference.plane", "needs two different axes in 0..2");
    }
  }
  return p;
}
}  // namespace

std::vector<TracePoint> ReferenceTrajectory::load_trace_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw core::ConfigError(path + ": cannot open trace file");
  std::vector<TracePoint> pts;
  std::string line;
  int lineno = 0;
  bool seen_data_or_header = false;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(t);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    double first = 0.0;
    if (!seen_data_or_header && !parse_double(fields.empty() ? "" : fields[0], first)) {
      seen_data_or_header = true;  // a header line such as "t_s,x0,x1,x2"
      continue;
    }
    seen_data_or_header = true;
    if (fields.size() != 4) {
      throw core::ConfigError(path + ":" + std::to_string(lineno) + ": expected 4 columns t_s,x0,x1,x2, got " +
                              std::to_string(fields.size()));
    }
    TracePoint p;
    double v[4];
    for (int i = 0; i < 4; ++i) {
      if (!parse_double(fields[static_cast<std::size_t>(i)], v[i])) {
        throw core::ConfigError(path + ":" + std::to_string(lineno) + ": column " + std::to_string(i + 1) +
                                " is not a finite number: '" + trim(fields[static_cast<std::size_t>(i)]) + "'");
      }
    }
    p.t_s = v[0];
    p.position << v[1], v[2], v[3];
    if (!pts.empty() && !(p.t_s > pts.back().t_s)) {
      throw core::ConfigError(path + ":" + std::to_string(lineno) + ": time " + core::fmt_value(p.t_s) +
                              " is not after the previous " + core::fmt_value(pts.back().t_s));
    }
    pts.push_back(p);
  }
  if (pts.empty()) throw core::ConfigError(path + ": trace has no samples");
  return pts;
}

ReferenceTrajectory::ReferenceTrajectory(const ReferenceParams& p) : p_(with_prefix_checked(p)) {
  if (p_.kind == ReferenceKind::Trace) {
    if (!p_.trace_path.empty()) {
      trace_ = load_trace_csv(p_.trace_path);
    } else {
      trace_ = p_.trace;
      if (trace_.empty()) throw core::ParamError("reference.trace", "a Trace needs trace_path or samples");
      for (std::size_t i = 0; i < trace_.size(); ++i) {
        if (!std::isfinite(trace_[i].t_s) || !trace_[i].position.allFinite() ||
            (i > 0 && !(trace_[i].t_s > trace_[i - 1].t_s))) {
          throw core::ParamError("reference.trace", "sample " + std::to_string(i) +
                                                        " is not finite or not after the previous one");
        }
      }
    }
  }
}

ReferenceSample ReferenceTrajectory::sample(double t_s) const {
  ReferenceSample r;
  r.position = p_.offset;
  const double tau = t_s - p_.start_s;
  switch (p_.kind) {
    case ReferenceKind::Step:
      if (tau >= 0.0) r.position += p_.amplitude;
      break;
    case ReferenceKind::Sine: {
      const double w = kTwoPi * p_.frequency_hz;
      const double tt = std::max(tau, 0.0);
      for (int i = 0; i < 3; ++i) {
        r.position(i) += p_.amplitude(i) * std::sin(w * tt + p_.phase_rad(i));
        if (tau > 0.0) r.velocity(i) = p_.amplitude(i) * w * std::cos(w * tt + p_.phase_rad(i));
      }
      break;
    }
    case ReferenceKind::Circle: {
      const double w = kTwoPi * p_.frequency_hz;
      const double tt = std::max(tau, 0.0);
      const int a = p_.plane[0], b = p_.plane[1];
      r.position(a) += p_.radius * std::cos(w * tt);
      r.position(b) += p_.radius * std::sin(w * tt);
      if (tau > 0.0) {
        r.velocity(a) = -p_.radius * w * std::sin(w * tt);
        r.velocity(b) = p_.radius * w * std::cos(w * tt);
      }
      break;
    }
    case ReferenceKind::Trace: {
      // The trace is absolute: offset is added, start_s shifts it in time.
      if (tau <= trace_.front().t_s) {
        r.position += trace_.front().position;
      } else if (tau >= trace_.back().t_s) {
        r.position += trace_.back().position;
      } else {
        const auto it = std::upper_bound(trace_.begin(), trace_.end(), tau,
                                         [](double t, const TracePoint& p) { return t < p.t_s; });
        const TracePoint& hi = *it;
        const TracePoint& lo = *(it - 1);
        const double span = hi.t_s - lo.t_s;
        const double f = (tau - lo.t_s) / span;
        r.position += lo.position + f * (hi.position - lo.position);
        r.velocity = (hi.position - lo.position) / span;
      }
      break;
    }
  }
  return r;
}

OperatorHand::OperatorHand(const OperatorHandParams& p) : p_(p), ref_(p.reference) {
  for (int i = 0; i < 3; ++i) {
    core::require_nonnegative("stiffness[" + std::to_string(i) + "]", p.stiffness(i));
    core::require_nonnegative("damping[" + std::to_string(i) + "]", p.damping(i));
  }
  core::require_nonnegative("max_effort", p.max_effort);
}

core::Vec3 OperatorHand::effort(double t_s, const core::Vec3& x, const core::Vec3& v) {
  const ReferenceSample r = ref_.sample(t_s);
  const core::Vec3 vel_term = p_.damping_mode == HandDamping::Relative ? core::Vec3(r.velocity - v) : core::Vec3(-v);
  core::Vec3 f = p_.stiffness.cwiseProduct(r.position - x) + p_.damping.cwiseProduct(vel_term);
  if (p_.max_effort > 0.0) f = f.cwiseMax(-p_.max_effort).cwiseMin(p_.max_effort);
  return f;
}

}  // namespace teleop::plant
