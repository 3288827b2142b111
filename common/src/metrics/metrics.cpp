#include "teleop/metrics/metrics.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string_view>
#include <sstream>

#include "teleop/core/error.hpp"
#include "teleop/setup/factory.hpp"

namespace teleop::metrics {

using nlohmann::json;

int CsvTable::col(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {

// The comma-separated names of a header line (a trailing '\r' dropped).
std::vector<std::string> split_header(std::string_view hdr) {
  std::vector<std::string> cols;
  if (!hdr.empty() && hdr.back() == '\r') hdr.remove_suffix(1);
  for (std::size_t s0 = 0;;) {
    const std::size_t c = hdr.find(',', s0);
    cols.emplace_back(hdr.substr(s0, c == std::string_view::npos ? std::string_view::npos : c - s0));
    if (c == std::string_view::npos) break;
    s0 = c + 1;
  }
  return cols;
}

// One data line [p, le) into `row`; false when a cell is not a number (nan, inf and their signed
// forms are).
bool parse_row(const char* p, const char* le, std::vector<double>& row) {
  bool ok = true;
  for (const char* q = p;;) {
    const char* comma = std::find(q, le, ',');
    const std::string_view cell(q, static_cast<std::size_t>(comma - q));
    double v = NAN;
    if (cell == "nan" || cell == "-nan" || cell == "NaN") {
      v = NAN;
    } else if (cell == "inf" || cell == "-inf") {
      v = cell[0] == '-' ? -INFINITY : INFINITY;
    } else {
      auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (r.ec != std::errc() || r.ptr != cell.data() + cell.size()) ok = false;
    }
    row.push_back(v);
    if (comma == le) break;
    q = comma + 1;
  }
  return ok;
}

std::string slurp_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::ConfigError("log file '" + path + "': cannot be opened");
  in.seekg(0, std::ios::end);
  std::string text(static_cast<std::size_t>(std::max<std::streamoff>(in.tellg(), 0)), '\0');
  in.seekg(0, std::ios::beg);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return text;
}

}  // namespace

CsvTable read_csv(const std::string& path) {
  // The whole file at once, parsed in place (a 30 s run is 30000 rows a node; line-by-line
  // streams cost more than the number parsing).
  const std::string text = slurp_file(path);
  CsvTable t;
  const char* p = text.data();
  const char* const eof = p + text.size();
  auto line_end = [&](const char* from) {
    const void* nl = std::memchr(from, '\n', static_cast<std::size_t>(eof - from));
    return nl ? static_cast<const char*>(nl) : eof;
  };
  if (p == eof) throw core::ConfigError("log file '" + path + "': empty (no header line)");
  {
    const char* e = line_end(p);
    t.columns = split_header(std::string_view(p, static_cast<std::size_t>(e - p)));
    p = e == eof ? eof : e + 1;
  }
  const std::size_t ncol = t.columns.size();
  t.rows.reserve(static_cast<std::size_t>(std::count(p, eof, '\n')) + 1);
  std::size_t lineno = 1;
  while (p < eof) {
    ++lineno;
    const char* e = line_end(p);
    const bool last = e == eof || e + 1 == eof;  // the file's final line (with or without newline)
    const char* le = (e > p && e[-1] == '\r') ? e - 1 : e;
    std::vector<double> row;
    row.reserve(ncol);
    const bool ok = parse_row(p, le, row);
    if (!ok || row.size() != ncol) {
      // The last line of a log cut by a crash may be partial; anything else is corruption.
      if (!last) {
        throw core::ConfigError("log file '" + path + "', line " + std::to_string(lineno) + ": expected " +
                                std::to_string(ncol) + " numeric columns");
      }
    } else {
      t.rows.push_back(std::move(row));
    }
    p = e == eof ? eof : e + 1;
  }
  return t;
}

StabilityVerdict classify_stability(const StabilityInput& in) {
  auto verdict = [](bool st, std::string reason, std::string side, std::string rule) {
    StabilityVerdict v;
    v.stable = st;
    v.reason = std::move(reason);
    v.side = std::move(side);
    v.rule = std::move(rule);
    return v;
  };
  if (in.non_finite) return verdict(false, "non-finite position or force logged", "both", "non_finite");
  if (in.max_abs_position > in.divergence_bound) {
    return verdict(false, "position " + core::fmt_value(in.max_abs_position) + " beyond divergence bound " +
                              core::fmt_value(in.divergence_bound), "both", "divergence");
  }
  if (in.reference_amplitude > 0) {
    const bool m_lc = in.master_late_amplitude > kAmplification * in.reference_amplitude;
    const bool s_lc = in.slave_late_amplitude > kAmplification * in.reference_amplitude;
    if (m_lc || s_lc) {
      std::string r = "limit cycle:";
      if (m_lc) {
        r += " the master swings to " + core::fmt_value(in.master_late_amplitude) + ", " +
             core::fmt_value(in.master_late_amplitude / in.reference_amplitude) + " x";
      }
      if (s_lc) {
        r += std::string(m_lc ? ";" : "") + " the slave swings to " + core::fmt_value(in.slave_late_amplitude) +
             " (master units), " + core::fmt_value(in.slave_late_amplitude / in.reference_amplitude) + " x";
      }
      r += " the operator's reference amplitude " + core::fmt_value(in.reference_amplitude);
      return verdict(false, r, m_lc && s_lc ? "both" : m_lc ? "master" : "slave", "limit_cycle");
    }
  }
  if (in.contact_bounces >= kMaxBounces) {
    return verdict(false, "limit cycle: the slave bounces on the object (" + std::to_string(in.contact_bounces) +
                              " contact breaks before the release)", "slave", "contact_bounce");
  }
  const std::size_t n = in.error_norm.size();
  if (n < 8) return verdict(true, "too short to judge growth", "none", "too_short");
  double q2 = 0, q4 = 0;
  for (std::size_t i = n / 4; i < n / 2; ++i) q2 = std::max(q2, in.error_norm[i]);
  for (std::size_t i = 3 * n / 4; i < n; ++i) q4 = std::max(q4, in.error_norm[i]);
  const double floor = 0.05 * in.motion_amplitude;
  if (q4 > 2.0 * q2 + floor) {
    return verdict(false, "tracking error growing: last-quarter max " + core::fmt_value(q4) + " > 2 x second-quarter max " +
                              core::fmt_value(q2) + " + " + core::fmt_value(floor), "both", "growth");
  }
  return verdict(true, "bounded", "none", "bounded");
}

namespace {

json read_json_if(const std::string& path) {
  std::ifstream in(path);
  if (!in) return json();
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

double interp(const std::vector<double>& t, const std::vector<double>& y, double at) {
  if (t.empty()) return NAN;
  if (at <= t.front()) return y.front();
  if (at >= t.back()) return y.back();
  auto it = std::upper_bound(t.begin(), t.end(), at);
  const std::size_t i = static_cast<std::size_t>(it - t.begin());
  const double f = (at - t[i - 1]) / (t[i] - t[i - 1]);
  return y[i - 1] + f * (y[i] - y[i - 1]);
}

json loss_from(const json& rx_summary, const json& netem_dir) {
  // The relay counts samples; link mode counts frames (discovery, heartbeats, fragments too), so
  // there the receiver's sequence numbers say what was lost.
  if (netem_dir.is_object() && netem_dir.contains("received") && netem_dir["received"].get<double>() > 0 &&
      netem_dir.value("mode", "relay") != "link") {
    return netem_dir["dropped"].get<double>() / netem_dir["received"].get<double>();
  }
  if (!rx_summary.is_object() || !rx_summary.contains("seq_last")) return nullptr;
  const double first = rx_summary["seq_first"].get<double>();
  const double last = rx_summary["seq_last"].get<double>();
  const double acc = rx_summary["accepted"].get<double>();
  if (last < first || acc <= 0) return nullptr;
  return std::clamp(1.0 - acc / (last - first + 1.0), 0.0, 1.0);
}

// The run's two logs and their column indices, found once (not a string lookup per row: the
// metrics run over every logged cycle); a log without a needed column is malformed, named here
// rather than read out of bounds.
struct Logs {
  const CsvTable& m;
  const CsvTable& s;
  int mt, st, sst;                   // master time, slave time, slave state
  int mxc[3], mfc[3], sxc[3], sfc[3];  // master x / rendered force, slave x / f
  std::vector<double> tm;             // master time
  std::vector<std::vector<double>> xm;  // master position in slave units, per axis

  Logs(const std::string& dir, const CsvTable& master, const CsvTable& slave, const setup::SetupTraits& tr)
      : m(master), s(slave), xm(3) {
    auto need = [&](const CsvTable& t, const char* role, const std::string& name) {
      const int c = t.col(name);
      if (c < 0) throw core::ConfigError("log file '" + dir + "/" + role + ".csv': no column '" + name + "'");
      return c;
    };
    mt = need(m, "master", "t_mono_s");
    st = need(s, "slave", "t_mono_s");
    sst = need(s, "slave", "state");
    for (int a = 0; a < 3; ++a) {
      mxc[a] = need(m, "master", "x" + std::to_string(a));
      mfc[a] = need(m, "master", tr.master_force_column + std::to_string(a));
      sxc[a] = need(s, "slave", "x" + std::to_string(a));
      sfc[a] = need(s, "slave", "f" + std::to_string(a));
    }
    for (const auto& r : m.rows) {
      tm.push_back(r[mt]);
      for (int a = 0; a < 3; ++a) xm[a].push_back(r[mxc[a]] * tr.slave_per_master);
    }
  }
};

/// The one-way delay p50 a node's summary reports (s), 0 when it has none.
double one_way_p50_s(const json& summary) {
  if (summary.is_object() && summary.contains("one_way_ms") && summary["one_way_ms"].contains("p50") &&
      summary["one_way_ms"]["p50"].is_number()) {
    return summary["one_way_ms"]["p50"].get<double>() * 1e-3;
  }
  return 0;
}

// Operator reference against the master's own motion (master units); a log without `ref`
// columns (older runs) is not judged by this rule.
void reference_amplitudes(const Logs& l, const setup::SetupTraits& tr, StabilityInput& si) {
  const CsvTable& m = l.m;
  if (m.col("ref0") < 0 || m.rows.empty()) return;
  int refc[3];
  for (int a = 0; a < 3; ++a) refc[a] = m.col("ref" + std::to_string(a));
  const double t_half = 0.5 * (m.rows.front()[l.mt] + m.rows.back()[l.mt]);
  for (const auto& r : m.rows) {
    double ref2 = 0, x2 = 0;
    for (int a = 0; a < tr.dof; ++a) {
      if (refc[a] >= 0 && std::isfinite(r[refc[a]])) ref2 += r[refc[a]] * r[refc[a]];
      if (std::isfinite(r[l.mxc[a]])) x2 += r[l.mxc[a]] * r[l.mxc[a]];
    }
    si.reference_amplitude = std::max(si.reference_amplitude, std::sqrt(ref2));
    if (r[l.mt] >= t_half) si.master_late_amplitude = std::max(si.master_late_amplitude, std::sqrt(x2));
  }
}

// The slave's late amplitude in master units (both sides judged, docs/metrics.md).
void slave_late_amplitude(const Logs& l, const setup::SetupTraits& tr, StabilityInput& si) {
  const CsvTable& s = l.s;
  if (s.rows.empty()) return;
  const double t_half = 0.5 * (s.rows.front()[l.st] + s.rows.back()[l.st]);
  for (const auto& r : s.rows) {
    if (r[l.st] < t_half) continue;
    double x2 = 0;
    for (int a = 0; a < tr.dof; ++a) {
      if (std::isfinite(r[l.sxc[a]])) x2 += r[l.sxc[a]] * r[l.sxc[a]];
    }
    si.slave_late_amplitude = std::max(si.slave_late_amplitude, std::sqrt(x2) / tr.slave_per_master);
  }
}

// Tracking: slave position against the (scaled) master position at the same instant, both on
// CLOCK_MONOTONIC of one host (or the virtual clock). Only from the slave's first engaged cycle.
// Fills the stability input's error series, motion amplitude and finiteness/divergence checks;
// `engaged_seen` says whether the slave ever engaged.
json tracking(const Logs& l, const setup::SetupTraits& tr, StabilityInput& si, bool& engaged_seen) {
  std::vector<double> err;
  double amp = 0;
  engaged_seen = false;
  double t0 = NAN;
  for (const auto& r : l.s.rows) {
    for (int a = 0; a < 3; ++a) {
      const double x = r[l.sxc[a]];
      const double f = r[l.sfc[a]];
      if (!std::isfinite(x) || !std::isfinite(f)) si.non_finite = true;
      si.max_abs_position = std::max(si.max_abs_position, std::abs(x));
    }
    if (!engaged_seen && r[l.sst] == static_cast<double>(node::NodeState::Engaged)) {
      engaged_seen = true;
      t0 = r[l.st];
    }
    if (!engaged_seen || l.tm.empty() || r[l.st] > l.tm.back()) continue;
    double e2 = 0;
    for (int a = 0; a < tr.dof; ++a) {
      const double xmi = interp(l.tm, l.xm[a], r[l.st]);
      amp = std::max(amp, std::abs(xmi));
      const double e = r[l.sxc[a]] - xmi;
      e2 += e * e;
    }
    err.push_back(std::sqrt(e2));
    si.t_s.push_back(r[l.st] - t0);
  }
  for (const auto& r : l.m.rows) {
    for (int a = 0; a < 3; ++a) {
      const double x = r[l.mxc[a]];
      if (!std::isfinite(x)) si.non_finite = true;
      si.max_abs_position = std::max(si.max_abs_position, std::abs(x) * tr.slave_per_master);
    }
  }
  double sum2 = 0, emax = 0;
  for (double e : err) {
    sum2 += e * e;
    emax = std::max(emax, e);
  }
  const bool have_err = !err.empty();
  json out = json{{"rms", have_err ? json(std::sqrt(sum2 / static_cast<double>(err.size()))) : json(nullptr)},
                  {"max", have_err ? json(emax) : json(nullptr)},
                  {"unit", tr.position_unit},
                  {"samples", err.size()},
                  {"slave_per_master", tr.slave_per_master}};
  si.error_norm = std::move(err);
  si.motion_amplitude = amp;
  return out;
}

// The same against the master delayed by the realised m2s one-way delay (p50): what the slave
// could at best do given the network, so schemes can be compared apart from the delay itself.
json tracking_delay_compensated(const Logs& l, const setup::SetupTraits& tr, const json& slave_summary) {
  const double d_s = one_way_p50_s(slave_summary);
  double c2 = 0, cmax = 0;
  std::size_t nc = 0;
  bool seen = false;
  for (const auto& r : l.s.rows) {
    if (!seen && r[l.sst] == static_cast<double>(node::NodeState::Engaged)) seen = true;
    if (!seen || l.tm.empty() || r[l.st] - d_s > l.tm.back() || r[l.st] - d_s < l.tm.front()) continue;
    double e2 = 0;
    for (int a = 0; a < tr.dof; ++a) {
      const double e = r[l.sxc[a]] - interp(l.tm, l.xm[a], r[l.st] - d_s);
      e2 += e * e;
    }
    c2 += e2;
    cmax = std::max(cmax, std::sqrt(e2));
    ++nc;
  }
  return json{{"rms", nc ? json(std::sqrt(c2 / static_cast<double>(nc))) : json(nullptr)},
              {"max", nc ? json(cmax) : json(nullptr)},
              {"unit", tr.position_unit},
              {"delay_ms", d_s * 1e3}};
}

// Force: what the master rendered (its command, `u`) against the force the slave SENT (`tx_f`:
// the fused, fault-handled force for the MMS schemes) times master_per_slave, taken at the time
// it was sent: the master's sample at t against the slave's at t − d (d = the realised s2m
// one-way delay, p50), so the transport delay itself is not counted as a rendering error. Logs
// without tx_f (older runs) fall back to the slave's primary sensor `f`. Per axis and norm.
json force(const Logs& l, const setup::SetupTraits& tr, const json& master_summary) {
  const bool tx = l.s.col("tx_f0") >= 0;
  int sfs[3];
  for (int a = 0; a < 3; ++a) sfs[a] = tx ? l.s.col("tx_f" + std::to_string(a)) : l.sfc[a];
  const double d_s2m = one_way_p50_s(master_summary);
  std::vector<double> fs_t, fs[3];
  for (const auto& r : l.s.rows) {
    fs_t.push_back(r[l.st]);
    for (int a = 0; a < 3; ++a) fs[a].push_back(r[sfs[a]]);
  }
  double f2 = 0, fmax = 0, fa2[3] = {0, 0, 0};
  std::size_t nf = 0;
  for (const auto& r : l.m.rows) {
    const double at = r[l.mt] - d_s2m;
    if (fs_t.empty() || at < fs_t.front() || at > fs_t.back()) continue;
    double e2 = 0;
    for (int a = 0; a < tr.dof; ++a) {
      const double e = r[l.mfc[a]] - interp(fs_t, fs[a], at) * tr.force_master_per_slave;
      e2 += e * e;
      fa2[a] += e * e;
    }
    f2 += e2;
    fmax = std::max(fmax, std::sqrt(e2));
    ++nf;
  }
  json per_axis = json::array();
  for (int a = 0; a < tr.dof; ++a) per_axis.push_back(nf ? json(std::sqrt(fa2[a] / static_cast<double>(nf))) : json(nullptr));
  return json{{"rms", nf ? json(std::sqrt(f2 / static_cast<double>(nf))) : json(nullptr)},
              {"max", nf ? json(fmax) : json(nullptr)},
              {"rms_per_axis", per_axis},
              {"unit", tr.force_unit},
              {"master_per_slave", tr.force_master_per_slave},
              {"slave_column", tx ? "tx_f" : "f"},
              {"delay_ms", d_s2m * 1e3}};
}

// Contacts of the slave's measured position with the surface: the longest contact's window and
// the counts (see contact() below).
struct ContactEpisodes {
  double pen_max = -INFINITY;
  int breaks = 0, contacts = 0, breaks_at_last_start = 0;
  double best_t0 = NAN, best_t1 = NAN;
};

ContactEpisodes contact_episodes(const Logs& l, const setup::SetupTraits& tr) {
  const int ax = tr.contact_axis;
  ContactEpisodes c;
  bool in = false;
  double cur_t0 = NAN;
  for (const auto& r : l.s.rows) {
    const double d = tr.contact_direction * (r[l.sxc[ax]] - tr.contact_surface_m);
    if (!std::isfinite(d)) continue;
    c.pen_max = std::max(c.pen_max, d);
    if (!in && d > 0.2e-6) {
      in = true;
      ++c.contacts;
      c.breaks_at_last_start = c.breaks;
      cur_t0 = r[l.st];
    } else if (in && d < -0.2e-6) {
      in = false;
      ++c.breaks;
      if (!(c.best_t1 - c.best_t0 >= r[l.st] - cur_t0)) {
        c.best_t0 = cur_t0;
        c.best_t1 = r[l.st];
      }
    }
  }
  if (in && !l.s.rows.empty() && !(c.best_t1 - c.best_t0 >= l.s.rows.back()[l.st] - cur_t0)) {
    c.best_t0 = cur_t0;
    c.best_t1 = l.s.rows.back()[l.st];
  }
  return c;
}

// Contact task (docs/metrics.md): penetration δ = direction·(x_axis − surface) of the slave's
// measured position; a contact starts at δ > +0.2 µm and ends at δ < −0.2 µm (hysteresis: the
// 61 nm position LSB and noise do not count as breaks); breaks = every contact → free
// transition; bounces = breaks before the last contact began (the final release not counted).
// Steady force error over the longest contact (from 1 s after it began to 0.2 s before it
// ended, at least 0.5 s): mean rendered force on the axis − master_per_slave · mean k_e δ.
json contact(const Logs& l, const setup::SetupTraits& tr, StabilityInput& si) {
  const int ax = tr.contact_axis;
  const ContactEpisodes c = contact_episodes(l, tr);
  json steady = nullptr, steady_rel = nullptr;
  const double w0 = c.best_t0 + 1.0, w1 = c.best_t1 - 0.2;
  if (std::isfinite(w0) && w1 - w0 >= 0.5) {
    double su = 0, sf = 0;
    std::size_t nu = 0, nd = 0;
    for (const auto& r : l.m.rows) {
      if (r[l.mt] >= w0 && r[l.mt] <= w1) {
        su += r[l.mfc[ax]];
        ++nu;
      }
    }
    for (const auto& r : l.s.rows) {
      if (r[l.st] >= w0 && r[l.st] <= w1) {
        sf += tr.contact_stiffness_N_per_m * std::max(0.0, tr.contact_direction * (r[l.sxc[ax]] - tr.contact_surface_m));
        ++nd;
      }
    }
    if (nu && nd) {
      const double want = tr.force_master_per_slave * tr.contact_direction * sf / static_cast<double>(nd);
      const double got = su / static_cast<double>(nu);
      steady = got - want;
      if (want != 0.0) steady_rel = (got - want) / std::abs(want);
    }
  }
  const int bounces = c.contacts > 0 ? c.breaks_at_last_start : 0;
  si.contact_bounces = bounces;
  const bool window = std::isfinite(w0) && w1 - w0 >= 0.5;
  return json{{"axis", ax},
              {"penetration_max", std::isfinite(c.pen_max) ? json(std::max(0.0, c.pen_max)) : json(nullptr)},
              {"penetration_unit", tr.position_unit},
              {"contacts", c.contacts},
              {"breaks", c.breaks},
              {"bounces", bounces},
              {"steady_force_error", steady},
              {"steady_force_error_rel", steady_rel},
              {"steady_window_s", window ? json::array({w0 - l.s.rows.front()[l.st], w1 - l.s.rows.front()[l.st]}) : json(nullptr)},
              {"force_unit", tr.force_unit}};
}

json pick(const json& j, const char* k) { return j.is_object() && j.contains(k) ? j[k] : json(nullptr); }

// The link and the nodes' own counts, copied from the summaries and the emulator's record.
void link_metrics(const json& ms, const json& ss, const json& nj, json& out) {
  out["rtt_ms"] = pick(ms, "rtt_ms");
  out["rtt_ms_slave"] = pick(ss, "rtt_ms");
  out["one_way_ms"] = json{{"m2s", pick(ss, "one_way_ms")}, {"s2m", pick(ms, "one_way_ms")}};
  out["loss"] = json{{"m2s", loss_from(ss, pick(nj, "m2s"))}, {"s2m", loss_from(ms, pick(nj, "s2m"))}};
  out["overruns"] = json{{"master", pick(ms, "overruns")}, {"slave", pick(ss, "overruns")}};
  out["lateness_us"] = json{{"master", pick(ms, "lateness_us")}, {"slave", pick(ss, "lateness_us")}};
  out["rejected"] = json{{"master", pick(ms, "rejected")}, {"slave", pick(ss, "rejected")}};
  json faults = json::array();
  for (const auto* sj : {&ms, &ss}) {
    if (sj->is_object() && sj->contains("faults")) {
      for (const auto& f : (*sj)["faults"]) faults.push_back(f);
    }
  }
  out["faults"] = faults;
  if (nj.is_object()) out["netem"] = nj;
}

// The channel's net energy at the end of the run (J): the sum of both ports' energy; NaN when
// not known.
double channel_energy_J(const Logs& l, const setup::SetupTraits& tr) {
  const CsvTable& m = l.m;
  const CsvTable& s = l.s;
  double channel_J = NAN;
  const int me = m.col("energy_J"), se = s.col("energy_J");
  if (!m.rows.empty() && !s.rows.empty()) channel_J = m.rows.back()[me] + s.rows.back()[se];
  // tdpa: energy_J is each port's E_in; the channel's net energy also takes out what it delivered.
  const int mo = m.col("energy_out_J"), so = s.col("energy_out_J");
  if (tr.energy_has_out && mo >= 0 && so >= 0 && std::isfinite(channel_J)) {
    channel_J -= m.rows.back()[mo] + s.rows.back()[so];
  }
  return channel_J;
}

// The stability classifier's verdict, overruled by the two rules it cannot see: a channel that
// generated energy, and a slave that never engaged.
StabilityVerdict stability(const StabilityInput& si, const setup::SetupTraits& tr, double channel_J, bool engaged_seen) {
  StabilityVerdict v = classify_stability(si);
  if (v.stable && tr.tracks_energy && std::isfinite(channel_J) && channel_J < -1e-3) {
    v.stable = false;
    v.reason = "channel generated energy: " + core::fmt_value(channel_J) + " J";
    v.side = "both";
    v.rule = "energy";
  }
  if (!engaged_seen) {
    v.stable = false;
    v.reason = "slave never engaged (no valid master sample)";
    v.side = "slave";
    v.rule = "not_engaged";
  }
  return v;
}

}  // namespace

json compute_metrics(const std::string& dir, const setup::ExperimentConfig& cfg, bool is_virtual) {
  const setup::SetupTraits tr = setup::setup_traits(cfg);
  const CsvTable m = read_csv(dir + "/master.csv");
  const CsvTable s = read_csv(dir + "/slave.csv");
  const json ms = read_json_if(dir + "/master.json");
  const json ss = read_json_if(dir + "/slave.json");
  const json nj = read_json_if(dir + "/netem.json");
  const Logs l(dir, m, s, tr);

  json out;
  out["scheme"] = tr.scheme;
  out["virtual"] = is_virtual;
  out["duration_s"] = cfg.duration_s;
  out["cycles"] = json{{"master", m.rows.size()}, {"slave", s.rows.size()}};

  StabilityInput si;
  si.divergence_bound = tr.divergence_bound;
  reference_amplitudes(l, tr, si);
  slave_late_amplitude(l, tr, si);
  bool engaged_seen = false;
  out["tracking"] = tracking(l, tr, si, engaged_seen);
  out["tracking_delay_compensated"] = tracking_delay_compensated(l, tr, ss);
  if (tr.has_force) out["force"] = force(l, tr, ms);
  if (tr.contact_axis >= 0) out["contact"] = contact(l, tr, si);
  link_metrics(ms, ss, nj, out);

  double channel_J = NAN;
  if (tr.tracks_energy) {
    channel_J = channel_energy_J(l, tr);
    out["energy"] = json{{"channel_J", std::isfinite(channel_J) ? json(channel_J) : json(nullptr)}};
  }

  const StabilityVerdict v = stability(si, tr, channel_J, engaged_seen);
  out["stable"] = v.stable;
  out["stability_reason"] = v.reason;
  out["stability"] = json{{"stable", v.stable}, {"side", v.side}, {"rule", v.rule}, {"reason", v.reason}};
  return out;
}

}  // namespace teleop::metrics
