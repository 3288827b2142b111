#include "teleop/control/hinf_cache.hpp"

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "teleop/core/error.hpp"
#include "teleop/core/file.hpp"

namespace teleop::control {

namespace {

constexpr int kFormat = 1;

void put(std::ostringstream& os, const char* k, double v) { os << k << '=' << std::setprecision(17) << v << ';'; }

void put_weights(std::ostringstream& os, const char* axis, const MixedSensitivityWeights& w) {
  os << axis << ".form=" << (w.form == WeightForm::Printed ? "printed" : "reconstructed") << ';';
  put(os, "tr_s", w.tr_s);
  put(os, "eps", w.eps);
  put(os, "k", w.k);
  put(os, "tr_b_s", w.tr_b_s);
  put(os, "eps_b", w.eps_b);
  put(os, "k_b", w.k_b);
  put(os, "delta_max_um", w.delta_max_um);
  put(os, "u_max_V", w.u_max_V);
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

nlohmann::json to_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json r = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) r.push_back(m(i, j));
    rows.push_back(r);
  }
  return nlohmann::json{{"rows", m.rows()}, {"cols", m.cols()}, {"data", rows}};
}

Eigen::MatrixXd matrix_from(const nlohmann::json& j) {
  const auto r = j.at("rows").get<Eigen::Index>(), c = j.at("cols").get<Eigen::Index>();
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index k = 0; k < c; ++k) m(i, k) = j.at("data").at(static_cast<std::size_t>(i)).at(static_cast<std::size_t>(k)).get<double>();
  return m;
}

nlohmann::json design_json(const HinfDesign& d) {
  const auto& K = d.controller;
  return {{"gamma_min", d.gamma_min}, {"gamma_used", d.gamma_used}, {"order", d.order},
          {"iterations", d.iterations}, {"A", to_json(K.A)}, {"B", to_json(K.B)},
          {"C", to_json(K.C)}, {"D", to_json(K.D)}};
}

// Rebuilds everything derived (P, closed loop, poles) from the stored controller.
HinfDesign design_from(const nlohmann::json& j, const plant::StateSpace& G, const MixedSensitivityWeights& w) {
  HinfDesign d;
  d.controller = plant::StateSpace{matrix_from(j.at("A")), matrix_from(j.at("B")), matrix_from(j.at("C")), matrix_from(j.at("D"))};
  plant::validate(d.controller);
  d.gamma_min = j.at("gamma_min").get<double>();
  d.gamma_used = j.at("gamma_used").get<double>();
  d.order = j.at("order").get<int>();
  d.iterations = j.at("iterations").get<int>();
  d.P = generalized_plant(G, w);
  d.closed_loop = lft_lower(d.P, d.controller, 1, 1);
  d.controller_poles = d.controller.A.eigenvalues();
  d.closed_loop_poles = d.closed_loop.A.eigenvalues();
  if (!(d.closed_loop_poles.real().maxCoeff() < 0.0)) throw core::ConfigError("cached H∞ design is not stabilizing");
  return d;
}

}  // namespace

std::string hinf_config_hash(const CantileverHinfParams& p) {
  std::ostringstream os;
  os << "format=" << kFormat << ";model=" << (p.model == plant::CantileverForm::Printed ? "printed" : "reconstructed")
     << ';';
  put_weights(os, "y", p.weights_y);
  put_weights(os, "z", p.weights_z);
  put(os, "gamma_max", p.synthesis.gamma_max);
  put(os, "rel_tol", p.synthesis.rel_tol);
  put(os, "backoff", p.synthesis.backoff);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a(os.str())));
  return buf;
}

CantileverHinfSlave make_cantilever_hinf(const CantileverHinfParams& p, const std::filesystem::path& cache_dir,
                                         bool* loaded) {
  validate(p);
  if (loaded) *loaded = false;
  const std::string hash = hinf_config_hash(p);
  const auto Gy = plant::cantilever_model(plant::CantileverAxis::Y, p.model);
  const auto Gz = plant::cantilever_model(plant::CantileverAxis::Z, p.model);
  const std::filesystem::path file = cache_dir / ("hinf-" + hash + ".json");
  if (!cache_dir.empty() && std::filesystem::exists(file)) {
    try {
      std::ifstream in(file);
      const nlohmann::json j = nlohmann::json::parse(in);
      if (j.at("hash").get<std::string>() == hash) {
        CantileverHinfSlave k(p, design_from(j.at("y"), Gy, p.weights_y), design_from(j.at("z"), Gz, p.weights_z));
        if (loaded) *loaded = true;
        return k;
      }
    } catch (const nlohmann::json::exception&) {
      // unreadable cache: synthesise again and overwrite it
    } catch (const core::ConfigError&) {
    } catch (const core::ParamError&) {
    }
  }
  HinfDesign dy = synthesize_hinf(Gy, p.weights_y, p.synthesis, "y.");
  HinfDesign dz = synthesize_hinf(Gz, p.weights_z, p.synthesis, "z.");
  if (!cache_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_dir, ec);
    const nlohmann::json j{{"hash", hash}, {"y", design_json(dy)}, {"z", design_json(dz)}};
    std::ostringstream text;
    text << std::setprecision(17) << j.dump(1);
    try {
      core::write_file_atomic(file.string(), text.str());
    } catch (const core::ConfigError&) {
      // A failed cache write (read-only or full disk) only costs a later synthesis.
    }
  }
  return CantileverHinfSlave(p, std::move(dy), std::move(dz));
}

std::string format_hinf_report(CantileverHinfSlave& k, const plant::CantileverParams& pp) {
  std::ostringstream os;
  os << std::fixed;
  for (int a = 0; a < 2; ++a) {
    const HinfDesign& d = a == 0 ? k.design_y() : k.design_z();
    os << (a == 0 ? "y" : "z") << ": gamma_min " << std::setprecision(4) << d.gamma_min << ", gamma "
       << d.gamma_used << ", order " << d.order << ", controller poles (rad/s):";
    for (Eigen::Index i = 0; i < d.controller_poles.size(); ++i) {
      const auto z = d.controller_poles(i);
      os << ' ' << std::setprecision(1) << z.real();
      if (z.imag() != 0.0) os << (z.imag() > 0 ? '+' : '-') << 'j' << std::abs(z.imag());
    }
    os << '\n';
  }
  os << "steps (Hall feedback, specs: settling <= 30 ms, overshoot 0 %, static error < 1 %, |U| <= 10 V):\n";
  for (auto [axis, r] : {std::pair{plant::CantileverAxis::Y, 35.0}, {plant::CantileverAxis::Y, -35.0},
                         {plant::CantileverAxis::Z, 25.0}, {plant::CantileverAxis::Z, -25.0}}) {
    const StepFigures f = simulate_cantilever_step(pp, k, axis, r, 0.3);
    os << "  " << (axis == plant::CantileverAxis::Y ? "y" : "z") << ' ' << std::showpos << std::setprecision(1) << r
       << std::noshowpos << " um: settling " << f.settling_s * 1e3 << " ms" << (f.settled ? "" : " (not settled)")
       << ", overshoot " << std::setprecision(2) << f.overshoot_pct << " %, static error " << f.static_error_pct
       << " %, peak |U| " << f.peak_u_V << " V\n";
  }
  return os.str();
}

}  // namespace teleop::control
