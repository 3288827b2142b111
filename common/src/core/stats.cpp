#include "teleop/core/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "teleop/core/error.hpp"

namespace teleop::core {

namespace {

void check_q(double q) {
  if (!(q >= 0.0 && q <= 1.0)) throw ParamError("q", "percentile fraction " + fmt_value(q) + " must be in [0, 1]");
}

// values must be sorted and NaN-free.
double interpolate(const std::vector<double>& v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double h = static_cast<double>(v.size() - 1) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  const double frac = h - static_cast<double>(lo);
  if (frac == 0.0) return v[lo];  // also avoids inf * 0 = NaN at an exact rank
  return v[lo] * (1.0 - frac) + v[hi] * frac;
}

void drop_nan_and_sort(std::vector<double>& v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  std::sort(v.begin(), v.end());
}

}  // namespace

double percentile(std::vector<double> values, double q) {
  check_q(q);
  drop_nan_and_sort(values);
  return interpolate(values, q);
}

std::vector<double> percentiles(std::vector<double> values, std::span<const double> qs) {
  for (double q : qs) check_q(q);
  drop_nan_and_sort(values);
  std::vector<double> out;
  out.reserve(qs.size());
  for (double q : qs) out.push_back(interpolate(values, q));
  return out;
}

double pooled_percentile(std::span<const std::vector<double>> groups, std::span<const std::size_t> picks, double q,
                         std::vector<double>& scratch) {
  check_q(q);
  scratch.clear();
  for (std::size_t i : picks) {
    if (i >= groups.size()) throw ParamError("picks", "group index " + std::to_string(i) + " of " + std::to_string(groups.size()));
    for (double x : groups[i]) {
      if (!std::isnan(x)) scratch.push_back(x);
    }
  }
  if (scratch.empty()) return std::numeric_limits<double>::quiet_NaN();
  // interpolate()'s arithmetic on the two order statistics it reads, without sorting the rest.
  const double h = static_cast<double>(scratch.size() - 1) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const double frac = h - static_cast<double>(lo);
  const auto mid = scratch.begin() + static_cast<std::ptrdiff_t>(lo);
  std::nth_element(scratch.begin(), mid, scratch.end());
  const double x_lo = *mid;
  if (frac == 0.0) return x_lo;
  const double x_hi = lo + 1 < scratch.size() ? *std::min_element(mid + 1, scratch.end()) : x_lo;
  return x_lo * (1.0 - frac) + x_hi * frac;
}

std::uint64_t SplitMix64::next() noexcept {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

RatioInterval paired_quantile_ratio(std::span<const std::vector<double>> num, std::span<const std::vector<double>> den,
                                    double q, double level, std::size_t resamples, std::uint64_t seed) {
  if (num.size() != den.size() || num.empty()) {
    throw ParamError("groups", std::to_string(num.size()) + " numerator and " + std::to_string(den.size()) +
                                   " denominator groups: need the same number, at least one");
  }
  check_q(q);
  if (!(level > 0.0 && level < 1.0)) throw ParamError("level", "interval level " + fmt_value(level) + " must be in (0, 1)");
  if (resamples == 0) throw ParamError("resamples", "at least one resample");
  const std::size_t k = num.size();
  std::vector<double> scratch;
  auto ratio = [&](std::span<const std::size_t> picks) {
    const double d = pooled_percentile(den, picks, q, scratch);
    return d > 0.0 ? pooled_percentile(num, picks, q, scratch) / d : std::numeric_limits<double>::quiet_NaN();
  };
  std::vector<std::size_t> picks(k);
  for (std::size_t i = 0; i < k; ++i) picks[i] = i;
  RatioInterval r;
  r.estimate = ratio(picks);
  SplitMix64 rng(seed);
  std::vector<double> ratios;
  ratios.reserve(resamples);
  for (std::size_t b = 0; b < resamples; ++b) {
    for (auto& p : picks) p = static_cast<std::size_t>(rng.next() % k);
    const double x = ratio(picks);
    if (std::isfinite(x)) ratios.push_back(x);
  }
  r.resamples = ratios.size();
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    r.lo = interpolate(ratios, (1.0 - level) / 2.0);
    r.hi = interpolate(ratios, (1.0 + level) / 2.0);
  }
  return r;
}

Percentiles percentile_summary(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double x) { return !std::isfinite(x); }), values.end());
  Percentiles p;
  p.n = values.size();
  if (values.empty()) return p;
  std::sort(values.begin(), values.end());
  p.p50 = interpolate(values, 0.5);
  p.p99 = interpolate(values, 0.99);
  p.max = values.back();
  return p;
}

nlohmann::json to_json(const Percentiles& p) {
  using nlohmann::json;
  if (p.n == 0) return json{{"p50", nullptr}, {"p99", nullptr}, {"max", nullptr}, {"n", 0}};
  return json{{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}, {"n", p.n}};
}

double rms(std::span<const double> x) noexcept {
  if (x.empty()) return 0.0;
  // Mean of squares accumulated incrementally to stay accurate for long runs.
  double m = 0.0;
  std::size_t n = 0;
  for (double v : x) m += (v * v - m) / static_cast<double>(++n);
  return std::sqrt(m);
}

double max_abs(std::span<const double> x) noexcept {
  double m = 0.0;
  for (double v : x) {
    if (std::isnan(v)) return v;
    m = std::max(m, std::fabs(v));
  }
  return m;
}

void RunningStats::add(double x) noexcept {
  ++n_;
  const double d = x - mean_;
  mean_ += d / static_cast<double>(n_);
  m2_ += d * (x - mean_);
  min_ = std::min(min_, x);
  max_ = std::max(max_, x);
}

double RunningStats::variance() const noexcept { return n_ < 2 ? 0.0 : m2_ / static_cast<double>(n_ - 1); }
double RunningStats::variance_population() const noexcept { return n_ < 1 ? 0.0 : m2_ / static_cast<double>(n_); }
double RunningStats::stddev() const noexcept { return std::sqrt(variance()); }

double mean(std::span<const double> x) noexcept {
  RunningStats s;
  for (double v : x) s.add(v);
  return s.mean();
}

double stddev(std::span<const double> x) noexcept {
  RunningStats s;
  for (double v : x) s.add(v);
  return s.stddev();
}

WindowQuantile::WindowQuantile(std::size_t window, double q, std::size_t refresh)
    : q_(q), refresh_(refresh) {
  require_range("window", static_cast<double>(window), 1.0, 1e7);
  require_range("q", q, 0.0, 1.0);
  require_range("refresh", static_cast<double>(refresh), 1.0, static_cast<double>(window));
  ring_.assign(window, 0.0);
  scratch_.reserve(window);
}

void WindowQuantile::add(double x) noexcept {
  if (!std::isfinite(x)) return;
  ring_[head_] = x;
  head_ = (head_ + 1) % ring_.size();
  if (n_ < ring_.size()) ++n_;
  if (++since_ < refresh_ && n_ > 1) return;
  since_ = 0;
  scratch_.assign(ring_.begin(), ring_.begin() + static_cast<std::ptrdiff_t>(n_));
  const auto k = static_cast<std::size_t>(q_ * static_cast<double>(n_ - 1));
  std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(k), scratch_.end());
  value_ = scratch_[k];
}

}  // namespace teleop::core
