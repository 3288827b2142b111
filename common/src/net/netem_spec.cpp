#include "teleop/net/netem_spec.hpp"

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>

#include "teleop/core/error.hpp"

namespace teleop::net {

namespace {

constexpr std::int64_t kMaxTimeNs = 86'400LL * 1'000'000'000LL;  // one day: beyond any experiment

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

/// Leading number of `w` (std::from_chars: locale-independent); `rest` gets the suffix.
bool split_number(std::string_view w, double& v, std::string_view& rest) {
  if (w.empty()) return false;
  const char* b = w.data();
  const char* e = w.data() + w.size();
  if (*b == '+') ++b;  // strtod (which tc uses) accepts a sign; from_chars only '-'
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p == b) return false;
  rest = std::string_view(p, static_cast<std::size_t>(e - p));
  return true;
}

// Each try_* returns an empty string on success, else what is wrong (for the caller to place).
std::string try_time(std::string_view w, std::int64_t& out) {
  double v = 0;
  std::string_view unit;
  if (!split_number(w, v, unit)) return "not a time";
  double scale = 0;
  if (unit.empty()) {
    // tc reads a bare number as microseconds; here it is refused (a bare 0 excepted): "delay 100"
    // meant as 100 ms silently ran at 0.1 ms and spoiled sweeps (docs/netem.md, "Units").
    if (v != 0.0) return "a time needs a unit (write 100ms or 100us)";
    scale = 1.0;
  } else if (iequals(unit, "us") || iequals(unit, "usec") || iequals(unit, "usecs")) {
    scale = 1e3;
  } else if (iequals(unit, "ms") || iequals(unit, "msec") || iequals(unit, "msecs")) {
    scale = 1e6;
  } else if (iequals(unit, "s") || iequals(unit, "sec") || iequals(unit, "secs")) {
    scale = 1e9;
  } else if (iequals(unit, "ns") || iequals(unit, "nsec") || iequals(unit, "nsecs")) {
    scale = 1.0;
  } else {
    return "unknown time unit '" + std::string(unit) + "'";
  }
  if (!std::isfinite(v)) return "not a finite time";
  if (v < 0) return "negative time";
  const double ns = v * scale;
  if (ns > static_cast<double>(kMaxTimeNs)) return "time larger than 86400s";
  out = static_cast<std::int64_t>(std::llround(ns));
  return {};
}
constexpr const char* kTimeAllowed = "TIME >= 0 as a number with unit ns|us|ms|s (usec, msec, sec also; a bare number only for 0), "
                                     "at most 86400s";

std::string try_percent(std::string_view w, double& out) {
  double v = 0;
  std::string_view rest;
  if (!split_number(w, v, rest)) return "not a percentage";
  if (!rest.empty() && rest != "%") return "unexpected '" + std::string(rest) + "' after the number";
  if (!std::isfinite(v) || v < 0.0 || v > 100.0) return "probability outside [0, 100]%";
  out = v / 100.0;
  return {};
}
constexpr const char* kPercentAllowed = "PERCENT in [0, 100] with optional '%' (i.e. a probability in [0, 1])";

struct RateSuffix {
  const char* name;
  double scale;  // bits per unit
};
// iproute2 lib/utils.c suffixes[] (compared case-insensitively, so "bps" is bytes/s).
constexpr std::array<RateSuffix, 18> kRateSuffixes{{
    {"bit", 1.},       {"kibit", 1024.},       {"kbit", 1000.},   {"mibit", 1024. * 1024.},
    {"mbit", 1e6},     {"gibit", 1024. * 1024. * 1024.},         {"gbit", 1e9},
    {"tibit", 1024. * 1024. * 1024. * 1024.},  {"tbit", 1e12},    {"bps", 8.},
    {"kibps", 8. * 1024.}, {"kbps", 8000.},    {"mibps", 8. * 1024. * 1024.}, {"mbps", 8e6},
    {"gibps", 8. * 1024. * 1024. * 1024.},     {"gbps", 8e9},     {"tibps", 8. * 1024. * 1024. * 1024. * 1024.},
    {"tbps", 8e12},
}};

std::string try_rate(std::string_view w, std::uint64_t& out) {
  if (w.find('%') != std::string_view::npos) {
    return "a rate in percent of the device speed is not supported (there is no device)";
  }
  double v = 0;
  std::string_view unit;
  if (!split_number(w, v, unit)) return "not a rate";
  double scale = 1.0;  // no unit = bit/s
  if (!unit.empty()) {
    bool found = false;
    for (const auto& s : kRateSuffixes) {
      if (iequals(unit, s.name)) {
        scale = s.scale;
        found = true;
        break;
      }
    }
    if (!found) return "unknown rate unit '" + std::string(unit) + "'";
  }
  if (!std::isfinite(v) || v < 0) return "negative or non-finite rate";
  const double Bps = v * scale / 8.0;  // tc sends bytes per second
  if (Bps < 1.0) return "rate below 8bit (1 byte/s)";
  if (Bps > 1.8e19) return "rate too large";
  out = static_cast<std::uint64_t>(Bps);
  return {};
}
constexpr const char* kRateAllowed =
    "RATE >= 8bit: number with unit bit|kbit|mbit|gbit|tbit|kibit|mibit|gibit|tibit|bps|kbps|mbps|gbps|tbps|"
    "kibps|mibps|gibps|tibps (bps = bytes/s; no unit = bit/s)";

std::string try_size(std::string_view w, std::uint64_t& out) {
  double v = 0;
  std::string_view unit;
  if (!split_number(w, v, unit)) return "not a size";
  double scale = 1;
  if (unit.empty() || iequals(unit, "b")) {
    scale = 1;
  } else if (iequals(unit, "k") || iequals(unit, "kb")) {
    scale = 1024.;
  } else if (iequals(unit, "m") || iequals(unit, "mb")) {
    scale = 1024. * 1024.;
  } else if (iequals(unit, "g") || iequals(unit, "gb")) {
    scale = 1024. * 1024. * 1024.;
  } else if (iequals(unit, "kbit")) {
    scale = 1024. / 8.;
  } else if (iequals(unit, "mbit")) {
    scale = 1024. * 1024. / 8.;
  } else if (iequals(unit, "gbit")) {
    scale = 1024. * 1024. * 1024. / 8.;
  } else {
    return "unknown size unit '" + std::string(unit) + "'";
  }
  if (!std::isfinite(v) || v < 0 || v * scale > 4294967295.0) return "size outside [0, 4294967295]";
  out = static_cast<std::uint64_t>(v * scale);
  return {};
}

std::string try_int(std::string_view w, std::int64_t lo, std::int64_t hi, std::int64_t& out) {
  const char* b = w.data();
  const char* e = w.data() + w.size();
  if (b != e && *b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, e, out);
  if (ec != std::errc() || p != e || b == e) return "not an integer";
  if (out < lo || out > hi) return "integer outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return {};
}

std::string fmt_num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 10);
  return std::string(buf, r.ptr);
}
std::string fmt_percent(double frac) { return fmt_num(frac * 100.0) + "%"; }
std::string fmt_time(std::int64_t ns) {
  if (ns == 0) return "0ms";
  if (ns % 1'000'000'000 == 0) return std::to_string(ns / 1'000'000'000) + "s";
  if (ns % 1'000'000 == 0) return std::to_string(ns / 1'000'000) + "ms";
  if (ns % 1'000 == 0) return std::to_string(ns / 1'000) + "us";
  return std::to_string(ns) + "ns";
}
std::string fmt_rate(std::uint64_t Bps) {
  const std::uint64_t bits = Bps * 8;
  if (bits % 1'000'000'000 == 0) return std::to_string(bits / 1'000'000'000) + "gbit";
  if (bits % 1'000'000 == 0) return std::to_string(bits / 1'000'000) + "mbit";
  if (bits % 1'000 == 0) return std::to_string(bits / 1'000) + "kbit";
  return std::to_string(bits) + "bit";
}

constexpr const char* kDistAllowed = "uniform, normal, pareto, paretonormal";

bool parse_dist_name(std::string_view w, Distribution& d) {
  if (w == "uniform") d = Distribution::Uniform;
  else if (w == "normal") d = Distribution::Normal;
  else if (w == "pareto") d = Distribution::Pareto;
  else if (w == "paretonormal") d = Distribution::ParetoNormal;
  else return false;
  return true;
}

struct Token {
  std::string_view w;
  std::size_t col;  // 1-based
};

// Keywords in tc's matching order (tc/q_netem.c), then the project's extensions.
constexpr std::array<const char*, 16> kKeywords{"limit",     "latency",  "delay", "loss", "drop", "seed",
                                                "ecn",       "reorder",  "corrupt", "gap", "duplicate",
                                                "distribution", "rate",  "slot",  "order", "trace"};
constexpr const char* kKeywordsAllowed =
    "limit, delay (latency), distribution, loss (drop), duplicate, reorder, gap, corrupt, rate, slot, seed, ecn, "
    "order preserve, trace FILE.csv";

class Parser {
 public:
  Parser(std::string_view src, const ParseOptions& opts) : src_(src), opts_(opts) {
    std::size_t i = 0;
    while (i < src.size()) {
      while (i < src.size() && std::isspace(static_cast<unsigned char>(src[i]))) ++i;
      if (i >= src.size()) break;
      const std::size_t start = i;
      while (i < src.size() && !std::isspace(static_cast<unsigned char>(src[i]))) ++i;
      toks_.push_back(Token{src.substr(start, i - start), start + 1});
    }
  }

  NetemSpec run();

 private:
  [[noreturn]] void fail_at(std::size_t idx, const std::string& what, const std::string& allowed) const {
    std::string msg = "netem \"" + std::string(src_) + "\": ";
    if (idx < toks_.size()) {
      msg += what + " at word " + std::to_string(idx + 1) + " '" + std::string(toks_[idx].w) + "' (column " +
             std::to_string(toks_[idx].col) + ")";
    } else {
      msg += what + " at the end of the words";
    }
    if (!allowed.empty()) msg += "; allowed: " + allowed;
    throw core::ConfigError(msg);
  }
  [[noreturn]] void fail_spec(const std::string& what) const {
    throw core::ConfigError("netem \"" + std::string(src_) + "\": " + what);
  }

  bool has_next() const { return i_ + 1 < toks_.size(); }
  // tc's NEXT_IS_NUMBER is isdigit(next[0]); a leading '-', '+' or '.' before a digit is taken as a
  // number too, so "delay 10ms -2ms" reports a negative jitter instead of an unknown word.
  bool next_is_number() const {
    if (!has_next()) return false;
    const std::string_view w = toks_[i_ + 1].w;
    if (std::isdigit(static_cast<unsigned char>(w[0]))) return true;
    if (w.size() >= 2 && (w[0] == '-' || w[0] == '+' || w[0] == '.')) {
      return std::isdigit(static_cast<unsigned char>(w[1])) ||
             (w[1] == '.' && w.size() >= 3 && std::isdigit(static_cast<unsigned char>(w[2])));
    }
    return false;
  }
  std::string_view next_arg(const std::string& expected) {
    if (!has_next()) fail_at(toks_.size(), "'" + std::string(toks_[i_].w) + "' needs an argument", expected);
    return toks_[++i_].w;
  }

  std::int64_t arg_time(const char* field) {
    next_arg(std::string(field) + ": " + kTimeAllowed);
    std::int64_t ns = 0;
    if (auto e = try_time(toks_[i_].w, ns); !e.empty()) fail_at(i_, std::string(field) + ": " + e, kTimeAllowed);
    return ns;
  }
  double arg_percent(const char* field) {
    next_arg(std::string(field) + ": " + kPercentAllowed);
    double p = 0;
    if (auto e = try_percent(toks_[i_].w, p); !e.empty()) fail_at(i_, std::string(field) + ": " + e, kPercentAllowed);
    return p;
  }
  std::int64_t arg_int(const char* field, std::int64_t lo, std::int64_t hi) {
    const std::string allowed = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    next_arg(std::string(field) + ": " + allowed);
    std::int64_t v = 0;
    if (auto e = try_int(toks_[i_].w, lo, hi, v); !e.empty()) fail_at(i_, std::string(field) + ": " + e, allowed);
    return v;
  }
  std::uint64_t arg_size(const char* field) {
    const std::string allowed = "a size in [0, 4294967295] with optional unit b|k|kb|m|mb|g|gb|kbit|mbit|gbit";
    next_arg(std::string(field) + ": " + allowed);
    std::uint64_t v = 0;
    if (auto e = try_size(toks_[i_].w, v); !e.empty()) fail_at(i_, std::string(field) + ": " + e, allowed);
    return v;
  }
  std::shared_ptr<const DistTable> load_table(Distribution d, std::size_t at) const {
    if (d == Distribution::Uniform) return nullptr;
    try {
      return std::make_shared<const DistTable>(load_dist_table(to_string(d), opts_.dist_dir));
    } catch (const core::ConfigError& e) {
      fail_at(at, e.what(), "");
    }
  }

  void parse_delay(NetemSpec& s);
  void parse_loss(NetemSpec& s);
  void parse_rate(NetemSpec& s);
  void parse_slot(NetemSpec& s);
  void parse_trace(NetemSpec& s);
  void parse_seed(NetemSpec& s);
  // Word i_ as a keyword (a unique prefix of one), recorded in `seen`; fails on a repeat.
  std::string_view keyword(std::array<std::size_t, kKeywords.size()>& seen);
  // The keyword's arguments, into `s`.
  void parse_option(std::string_view kw, NetemSpec& s);
  void check(NetemSpec& s, const std::array<std::size_t, kKeywords.size()>& seen);

  std::string_view src_;
  const ParseOptions& opts_;
  std::vector<Token> toks_;
  std::size_t i_ = 0;
};

void Parser::parse_delay(NetemSpec& s) {
  s.delay_ns = arg_time("delay");
  if (next_is_number()) {
    s.jitter_ns = arg_time("jitter");
    if (s.jitter_ns > std::numeric_limits<std::int32_t>::max()) {
      fail_at(i_, "jitter larger than the kernel's limit", "JITTER <= 2147483647ns (about 2.147s)");
    }
    if (next_is_number()) s.delay_corr = arg_percent("delay correlation");
  }
}

void Parser::parse_loss(NetemSpec& s) {
  s.loss_given = true;
  const std::size_t kw = i_;
  const std::string_view w = next_arg("random PERCENT, state P13..., gemodel P..., or a PERCENT");
  auto optional_percent = [&](double& dst, const char* field) {
    if (!next_is_number()) return false;
    dst = arg_percent(field);
    return true;
  };
  if (std::isdigit(static_cast<unsigned char>(w[0])) || w[0] == '-' || w[0] == '.' || w[0] == '+') {
    --i_;  // deprecated `loss PERCENT`: re-read the word as the percentage
    s.loss_model = LossModel::Random;
    s.loss = arg_percent("loss");
    optional_percent(s.loss_corr, "loss correlation");
  } else if (w == "random") {
    s.loss_model = LossModel::Random;
    s.loss_random_word = true;
    s.loss = arg_percent("loss random");
    optional_percent(s.loss_corr, "loss correlation");
  } else if (w == "state") {
    s.loss_model = LossModel::FourState;
    auto& m = s.state;
    m.p13 = arg_percent("loss state p13");
    m.p31 = 1.0 - m.p13;  // tc's defaults
    m.p32 = 0.0;
    m.p23 = 1.0;
    m.p14 = 0.0;
    if (optional_percent(m.p31, "loss state p31") && optional_percent(m.p32, "loss state p32") &&
        optional_percent(m.p23, "loss state p23")) {
      optional_percent(m.p14, "loss state p14");
    }
    // The kernel compares one u32 draw against p14 and p13 + p14 (and p32, p31 + p32): sums above
    // 100% would wrap around there, so they are rejected here.
    if (m.p13 + m.p14 > 1.0 + 1e-12) fail_at(i_, "loss state: p13 + p14 exceeds 100%", "p13 + p14 <= 100%");
    if (m.p31 + m.p32 > 1.0 + 1e-12) fail_at(i_, "loss state: p31 + p32 exceeds 100%", "p31 + p32 <= 100%");
  } else if (w == "gemodel") {
    s.loss_model = LossModel::GilbertElliott;
    auto& g = s.ge;
    g.p = arg_percent("loss gemodel p");
    g.r = 1.0 - g.p;  // tc's defaults: r = 1 - p, 1-h = 100%, 1-k = 0%
    g.one_minus_h = 1.0;
    g.one_minus_k = 0.0;
    if (optional_percent(g.r, "loss gemodel r") && optional_percent(g.one_minus_h, "loss gemodel 1-h")) {
      optional_percent(g.one_minus_k, "loss gemodel 1-k");
    }
  } else {
    fail_at(i_, "unknown loss model '" + std::string(w) + "' after '" + std::string(toks_[kw].w) + "'",
            "random, state, gemodel, or a PERCENT");
  }
}

void Parser::parse_rate(NetemSpec& s) {
  next_arg(kRateAllowed);
  if (auto e = try_rate(toks_[i_].w, s.rate_Bps); !e.empty()) fail_at(i_, "rate: " + e, kRateAllowed);
  if (next_is_number()) {
    s.packet_overhead = static_cast<std::int32_t>(arg_int("rate packet overhead", -65535, 65535));
    if (has_next() && std::isdigit(static_cast<unsigned char>(toks_[i_ + 1].w[0]))) {
      s.cell_size = static_cast<std::uint32_t>(arg_int("rate cell size", 0, 65535));
      if (next_is_number()) s.cell_overhead = static_cast<std::int32_t>(arg_int("rate cell overhead", -65535, 65535));
    }
  }
}

void Parser::parse_slot(NetemSpec& s) {
  auto& sl = s.slot;
  sl.enabled = true;
  if (next_is_number()) {
    sl.min_delay_ns = arg_time("slot min_delay");
    if (next_is_number()) {
      sl.max_delay_ns = arg_time("slot max_delay");
      if (sl.max_delay_ns < sl.min_delay_ns) fail_at(i_, "slot max_delay below min_delay", "MAX_DELAY >= MIN_DELAY");
    } else {
      sl.max_delay_ns = sl.min_delay_ns;
    }
  } else {
    const std::string_view w = next_arg("MIN_DELAY or 'distribution NAME DELAY JITTER'");
    if (w != "distribution") fail_at(i_, "unknown slot parameter", "a TIME, or distribution");
    sl.use_dist = true;
    const std::string_view d = next_arg(kDistAllowed);
    if (!parse_dist_name(d, sl.dist)) fail_at(i_, "unknown slot distribution", kDistAllowed);
    sl.table.ptr = load_table(sl.dist, i_);  // tc sends it as TCA_NETEM_SLOT_DIST
    sl.dist_delay_ns = arg_time("slot delay");
    sl.dist_jitter_ns = arg_time("slot jitter");
    if (sl.dist_jitter_ns <= 0 || sl.dist_jitter_ns > std::numeric_limits<std::int32_t>::max()) {
      fail_at(i_, "slot jitter must be positive", "0 < JITTER <= 2147483647ns");
    }
  }
  if (has_next() && toks_[i_ + 1].w == "packets") {
    ++i_;
    sl.max_packets = static_cast<std::int32_t>(arg_int("slot packets", 0, std::numeric_limits<std::int32_t>::max()));
  }
  if (has_next() && toks_[i_ + 1].w == "bytes") {
    ++i_;
    const std::uint64_t b = arg_size("slot bytes");
    if (b > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max())) {
      fail_at(i_, "slot bytes too large", "at most 2147483647");
    }
    sl.max_bytes = static_cast<std::int32_t>(b);
  }
}

void Parser::parse_trace(NetemSpec& s) {
  const std::string_view f = next_arg("FILE.csv");
  const std::size_t at = i_;
  s.trace_file = std::string(f);
  if (has_next() && (toks_[i_ + 1].w == "cycle" || toks_[i_ + 1].w == "hold")) {
    ++i_;
    s.trace_end = toks_[i_].w == "hold" ? TraceEnd::Hold : TraceEnd::Cycle;
  }
  std::filesystem::path p(s.trace_file);
  if (p.is_relative() && !opts_.base_dir.empty()) p = opts_.base_dir / p;
  try {
    s.trace.ptr = std::make_shared<const Trace>(load_trace(p));
  } catch (const core::ConfigError& e) {
    fail_at(at, e.what(), "a CSV file with a delay_ms column and optionally lost (0/1)");
  }
}

void Parser::check(NetemSpec& s, const std::array<std::size_t, kKeywords.size()>& seen) {
  auto word_of = [&](const char* kw) -> std::size_t {
    for (std::size_t k = 0; k < kKeywords.size(); ++k) {
      if (std::string_view(kKeywords[k]) == kw) return seen[k];
    }
    return 0;
  };
  const bool has_trace = s.trace.ptr != nullptr;
  // tc: "reordering not possible without specifying some delay"; gap defaults to 1.
  if (s.reorder > 0.0) {
    if (s.delay_ns == 0 && !has_trace) {
      fail_at(word_of("reorder") - 1, "reordering not possible without specifying some delay",
              "reorder together with delay TIME > 0 (or a trace)");
    }
    if (s.gap == 0) s.gap = 1;
  } else if (s.gap > 0) {
    fail_at(word_of("gap") - 1, "gap specified without reorder probability", "gap only with reorder PERCENT > 0");
  }
  if (s.distribution_given && s.distribution != Distribution::Uniform && (s.delay_ns == 0 || s.jitter_ns == 0)) {
    fail_at(word_of("distribution") - 1, "distribution specified but no latency and jitter values",
            "distribution together with delay TIME JITTER, both > 0");
  }
  if (s.ecn && !(s.loss_given && (s.loss > 0.0 || s.loss_model != LossModel::Random))) {
    fail_at(word_of("ecn") - 1, "ecn requested without loss model", "ecn together with a loss model");
  }
  if (s.order_preserve && (s.reorder > 0.0 || s.gap_given)) {
    fail_at(word_of("order") - 1, "'order preserve' contradicts 'reorder'", "one of order preserve, reorder");
  }
  if (has_trace) {
    if (s.delay_ns != 0 || s.jitter_ns != 0 || word_of("delay") != 0 || word_of("latency") != 0) {
      const std::size_t w = word_of("delay") != 0 ? word_of("delay") : word_of("latency");
      fail_at(w - 1, "a trace supplies the delay; 'delay' conflicts with 'trace'", "either delay or trace");
    }
    if (s.trace.ptr->has_lost && s.loss_given) {
      const std::size_t w = word_of("loss") != 0 ? word_of("loss") : word_of("drop");
      fail_at(w - 1, "the trace has a 'lost' column; 'loss' conflicts with it",
              "loss only with a trace that has no lost column");
    }
  }
}

std::string_view Parser::keyword(std::array<std::size_t, kKeywords.size()>& seen) {
  const std::string_view w = toks_[i_].w;
  std::size_t k = 0;
  while (k < kKeywords.size() && !std::string_view(kKeywords[k]).starts_with(w)) ++k;
  if (k == kKeywords.size()) fail_at(i_, "unknown word", kKeywordsAllowed);
  const std::string_view kw = kKeywords[k];
  // latency/delay and loss/drop are one option each: a second occurrence is a mistake.
  std::size_t slot_k = k;
  if (kw == "latency") slot_k = k + 1;
  if (kw == "drop") slot_k = k - 1;
  if (seen[slot_k] != 0) {
    fail_at(i_, "'" + std::string(kw) + "' given twice (first at word " + std::to_string(seen[slot_k]) + ")",
            "each option once");
  }
  seen[slot_k] = i_ + 1;
  seen[k] = i_ + 1;
  return kw;
}

void Parser::parse_seed(NetemSpec& s) {
  next_arg("an unsigned 64-bit integer");
  std::uint64_t v = 0;
  const auto w = toks_[i_].w;
  const auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size()) {
    fail_at(i_, "seed: not an unsigned integer", "an integer in [0, 18446744073709551615]");
  }
  s.seed = v;
}

void Parser::parse_option(std::string_view kw, NetemSpec& s) {
  if (kw == "limit") {
    const std::uint64_t v = arg_size("limit");
    s.limit = static_cast<std::uint32_t>(v);
  } else if (kw == "latency" || kw == "delay") {
    parse_delay(s);
  } else if (kw == "loss" || kw == "drop") {
    parse_loss(s);
  } else if (kw == "seed") {
    parse_seed(s);
  } else if (kw == "ecn") {
    s.ecn = true;
  } else if (kw == "reorder") {
    s.reorder = arg_percent("reorder");
    if (next_is_number()) s.reorder_corr = arg_percent("reorder correlation");
  } else if (kw == "corrupt") {
    s.corrupt = arg_percent("corrupt");
    if (next_is_number()) s.corrupt_corr = arg_percent("corrupt correlation");
  } else if (kw == "gap") {
    s.gap = static_cast<std::uint32_t>(arg_int("gap", 0, std::numeric_limits<std::uint32_t>::max()));
    s.gap_given = true;
  } else if (kw == "duplicate") {
    s.duplicate = arg_percent("duplicate");
    if (next_is_number()) s.duplicate_corr = arg_percent("duplicate correlation");
  } else if (kw == "distribution") {
    const std::string_view d = next_arg(kDistAllowed);
    if (!parse_dist_name(d, s.distribution)) fail_at(i_, "unknown distribution", kDistAllowed);
    s.distribution_given = true;
    s.dist_table.ptr = load_table(s.distribution, i_);
  } else if (kw == "rate") {
    parse_rate(s);
  } else if (kw == "slot") {
    parse_slot(s);
  } else if (kw == "order") {
    const std::string_view v = next_arg("preserve");
    if (v != "preserve") fail_at(i_, "unknown order mode", "preserve");
    s.order_preserve = true;
  } else if (kw == "trace") {
    parse_trace(s);
  }
}

NetemSpec Parser::run() {
  NetemSpec s;
  std::array<std::size_t, kKeywords.size()> seen{};  // 1-based word index of each keyword, 0 = absent
  for (i_ = 0; i_ < toks_.size(); ++i_) parse_option(keyword(seen), s);
  check(s, seen);
  return s;
}

}  // namespace

std::string_view to_string(Distribution d) noexcept {
  switch (d) {
    case Distribution::Uniform: return "uniform";
    case Distribution::Normal: return "normal";
    case Distribution::Pareto: return "pareto";
    case Distribution::ParetoNormal: return "paretonormal";
  }
  return "uniform";
}

NetemSpec parse_netem(std::string_view words, const ParseOptions& opts) { return Parser(words, opts).run(); }

bool NetemSpec::is_passthrough() const { return *this == NetemSpec{}; }

// One block per netem option, in tc's order: long, but a flat list.
std::string NetemSpec::to_string() const {
  std::string o;
  auto add = [&](const std::string& w) {
    if (!o.empty()) o += ' ';
    o += w;
  };
  if (limit) add("limit " + std::to_string(*limit));
  if (delay_ns != 0 || jitter_ns != 0 || delay_corr != 0.0) {
    add("delay " + fmt_time(delay_ns));
    if (jitter_ns != 0 || delay_corr != 0.0) add(fmt_time(jitter_ns));
    if (delay_corr != 0.0) add(fmt_percent(delay_corr));
  }
  if (distribution_given) add("distribution " + std::string(net::to_string(distribution)));
  if (loss_given) {
    switch (loss_model) {
      case LossModel::Random:
        add(std::string(loss_random_word ? "loss random " : "loss ") + fmt_percent(loss));
        if (loss_corr != 0.0) add(fmt_percent(loss_corr));
        break;
      case LossModel::FourState:
        add("loss state " + fmt_percent(state.p13) + " " + fmt_percent(state.p31) + " " + fmt_percent(state.p32) +
            " " + fmt_percent(state.p23) + " " + fmt_percent(state.p14));
        break;
      case LossModel::GilbertElliott:
        add("loss gemodel " + fmt_percent(ge.p) + " " + fmt_percent(ge.r) + " " + fmt_percent(ge.one_minus_h) + " " +
            fmt_percent(ge.one_minus_k));
        break;
    }
  }
  if (ecn) add("ecn");
  if (duplicate != 0.0 || duplicate_corr != 0.0) {
    add("duplicate " + fmt_percent(duplicate));
    if (duplicate_corr != 0.0) add(fmt_percent(duplicate_corr));
  }
  if (reorder != 0.0 || reorder_corr != 0.0) {
    add("reorder " + fmt_percent(reorder));
    if (reorder_corr != 0.0) add(fmt_percent(reorder_corr));
  }
  if (gap_given) add("gap " + std::to_string(gap));
  if (corrupt != 0.0 || corrupt_corr != 0.0) {
    add("corrupt " + fmt_percent(corrupt));
    if (corrupt_corr != 0.0) add(fmt_percent(corrupt_corr));
  }
  if (rate_Bps != 0) {
    add("rate " + fmt_rate(rate_Bps));
    if (packet_overhead != 0 || cell_size != 0) add(std::to_string(packet_overhead));
    if (cell_size != 0) {
      add(std::to_string(cell_size));
      if (cell_overhead != 0) add(std::to_string(cell_overhead));
    }
  }
  if (slot.enabled) {
    if (slot.use_dist) {
      add("slot distribution " + std::string(net::to_string(slot.dist)) + " " + fmt_time(slot.dist_delay_ns) + " " +
          fmt_time(slot.dist_jitter_ns));
    } else {
      add("slot " + fmt_time(slot.min_delay_ns) + " " + fmt_time(slot.max_delay_ns));
    }
    if (slot.max_packets != 0) add("packets " + std::to_string(slot.max_packets));
    if (slot.max_bytes != 0) add("bytes " + std::to_string(slot.max_bytes));
  }
  if (seed) add("seed " + std::to_string(*seed));
  if (order_preserve) add("order preserve");
  if (!trace_file.empty()) add("trace " + trace_file + (trace_end == TraceEnd::Hold ? " hold" : " cycle"));
  return o;
}

std::int64_t parse_time_ns(std::string_view word, std::string_view what) {
  std::int64_t ns = 0;
  if (auto e = try_time(word, ns); !e.empty()) {
    throw core::ConfigError(std::string(what) + " '" + std::string(word) + "': " + e + "; allowed: " + kTimeAllowed);
  }
  return ns;
}
double parse_percent(std::string_view word, std::string_view what) {
  double p = 0;
  if (auto e = try_percent(word, p); !e.empty()) {
    throw core::ConfigError(std::string(what) + " '" + std::string(word) + "': " + e + "; allowed: " + kPercentAllowed);
  }
  return p;
}
std::uint64_t parse_rate_Bps(std::string_view word, std::string_view what) {
  std::uint64_t r = 0;
  if (auto e = try_rate(word, r); !e.empty()) {
    throw core::ConfigError(std::string(what) + " '" + std::string(word) + "': " + e + "; allowed: " + kRateAllowed);
  }
  return r;
}

void validate_schedule(const Schedule& s) {
  if (s.entries.empty()) throw core::ConfigError("netem schedule: no entries; allowed: at least one {t_s, netem}");
  for (std::size_t i = 0; i < s.entries.size(); ++i) {
    const double t = s.entries[i].t_s;
    if (!std::isfinite(t) || t < 0.0) {
      throw core::ConfigError("netem schedule[" + std::to_string(i) + "].t_s = " + core::fmt_value(t) +
                              ": allowed: a finite time >= 0 s");
    }
    if (i > 0 && !(t > s.entries[i - 1].t_s)) {
      throw core::ConfigError("netem schedule[" + std::to_string(i) + "].t_s = " + core::fmt_value(t) +
                              " is not after schedule[" + std::to_string(i - 1) +
                              "].t_s = " + core::fmt_value(s.entries[i - 1].t_s) +
                              ": times must be strictly increasing");
    }
  }
}

Schedule parse_schedule(const std::vector<std::pair<double, std::string>>& entries, const ParseOptions& opts) {
  Schedule s;
  s.entries.reserve(entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    try {
      s.entries.push_back(ScheduleEntry{entries[i].first, parse_netem(entries[i].second, opts)});
    } catch (const core::ConfigError& e) {
      throw core::ConfigError("netem schedule[" + std::to_string(i) + "]: " + e.what());
    }
  }
  validate_schedule(s);
  return s;
}

}  // namespace teleop::net
