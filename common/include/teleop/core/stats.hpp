#pragma once
// Small statistics helpers for metrics.json and the benchmarks (not for the control loop: some
// allocate). Pure functions of their input.
#include <nlohmann/json_fwd.hpp>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace teleop::core {

/// Percentile by linear interpolation between closest ranks (NumPy's default "linear" method,
/// Hyndman & Fan definition 7): sort the n finite-or-infinite samples x_(0) <= ... <= x_(n-1), let
/// h = (n - 1) q, then  P(q) = x_(floor h) + (h - floor h) (x_(floor h + 1) - x_(floor h)).
/// q in [0, 1] (0 = min, 0.5 = median, 1 = max). NaN samples are ignored. Returns NaN when no
/// sample is left. Throws ParamError("q") for q outside [0, 1] or NaN.
double percentile(std::vector<double> values, double q);

/// Several percentiles with one sort; same definition as percentile(). One result per q.
std::vector<double> percentiles(std::vector<double> values, std::span<const double> qs);

/// percentile() of the pool made of groups[picks[0]], groups[picks[1]], ... (a group picked k
/// times counts k times): the same definition and, bit for bit, the same value as percentile() of
/// their concatenation, found by nth_element in `scratch` (reused between calls: no allocation
/// once it is large enough). NaN when the pool holds no sample. Throws ParamError("q") as
/// percentile(), ParamError("picks") for an index outside groups.
double pooled_percentile(std::span<const std::vector<double>> groups, std::span<const std::size_t> picks, double q,
                         std::vector<double>& scratch);

/// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA
/// 2014; Vigna's reference constants): state += 0x9E3779B97F4A7C15, z = state,
/// z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9, z = (z ^ (z >> 27)) * 0x94D049BB133111EB,
/// return z ^ (z >> 31). Chosen because a few lines of any language reproduce it exactly, so a
/// bootstrap drawn with it can be re-computed independently (tests/integration/bench_view_check.py).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) noexcept : state_(seed) {}
  std::uint64_t next() noexcept;

 private:
  std::uint64_t state_;
};

/// The ratio of two arms' pooled q-quantiles, measured in pairs of groups (num[i] and den[i] side
/// by side: the loop with and without the view in one pair of blocks), with its paired bootstrap
/// percentile interval (Efron & Tibshirani, "An Introduction to the Bootstrap", 1993, sec. 13.3).
///   estimate = P_q(num[0] + ... + num[K-1]) / P_q(den[0] + ... + den[K-1])   (P_q: percentile())
/// Each of `resamples` resamples draws K pair indices with replacement, i_k = rng.next() % K in
/// draw order (one SplitMix64(seed) for the whole call), and pools num[i_k] and den[i_k] of the
/// same draws, so the two arms of a pair, which shared the machine's load, stay together; its
/// ratio is P_q(num pool) / P_q(den pool). lo / hi are percentile() at (1 - level) / 2 and
/// (1 + level) / 2 of those ratios. A ratio whose denominator is not > 0 is NaN (not counted in
/// `resamples`). Throws ParamError: "groups" (num and den differ in size, or are empty), "q",
/// "level" (outside (0, 1)), "resamples" (0).
struct RatioInterval {
  double estimate = __builtin_nan("");
  double lo = __builtin_nan("");
  double hi = __builtin_nan("");
  std::size_t resamples = 0;  ///< resampled ratios that were finite
};
RatioInterval paired_quantile_ratio(std::span<const std::vector<double>> num, std::span<const std::vector<double>> den,
                                    double q, double level, std::size_t resamples, std::uint64_t seed);

/// p50, p99 and max of the finite samples (NaN and +-inf dropped), by percentile()'s definition;
/// n = how many were finite. What metrics.json, node summaries and the emulator report.
struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};
Percentiles percentile_summary(std::vector<double> values);
/// {"p50", "p99", "max", "n"}; the three figures are null when n = 0 (nothing measured is not 0).
nlohmann::json to_json(const Percentiles& p);

/// sqrt(mean(x^2)); 0 for an empty input; a NaN sample makes the result NaN (an unstable run
/// must not look good).
double rms(std::span<const double> x) noexcept;

/// max |x_i|; 0 for an empty input; NaN if any sample is NaN.
double max_abs(std::span<const double> x) noexcept;

/// Running mean / variance by Welford's algorithm (numerically stable, one pass, O(1) memory,
/// allocation-free: usable in a loop).  For each x:  n += 1;  d = x - mean;  mean += d / n;
/// M2 += d (x - mean).  variance = M2 / (n - 1) (sample), M2 / n (population).
class RunningStats {
 public:
  void add(double x) noexcept;
  void reset() noexcept { *this = RunningStats{}; }
  std::size_t count() const noexcept { return n_; }
  double mean() const noexcept { return n_ ? mean_ : 0.0; }
  /// Sample variance (n - 1 in the denominator); 0 when count() < 2.
  double variance() const noexcept;
  double variance_population() const noexcept;
  double stddev() const noexcept;  ///< sqrt(variance())
  double min() const noexcept { return min_; }  ///< +inf when empty
  double max() const noexcept { return max_; }  ///< -inf when empty

 private:
  std::size_t n_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;
  double min_ = __builtin_inf();
  double max_ = -__builtin_inf();
};

/// The q-quantile of the last `window` samples, refreshed every `refresh` samples (nth_element on a
/// preallocated copy: O(window) per refresh, no allocation after construction, usable in a
/// receive path). Rank = floor(q (n - 1)) of the n <= window samples held (no interpolation).
/// value() is NaN until the first refresh. Throws ParamError ("window", "q", "refresh").
class WindowQuantile {
 public:
  WindowQuantile(std::size_t window, double q, std::size_t refresh);
  void add(double x) noexcept;
  double value() const noexcept { return value_; }
  std::size_t count() const noexcept { return n_; }

 private:
  std::vector<double> ring_, scratch_;
  double q_;
  std::size_t refresh_, head_ = 0, n_ = 0, since_ = 0;
  double value_ = __builtin_nan("");
};

/// Arithmetic mean (Welford); 0 for an empty input.
double mean(std::span<const double> x) noexcept;
/// Sample standard deviation (n - 1, Welford); 0 when fewer than two samples.
double stddev(std::span<const double> x) noexcept;

}  // namespace teleop::core
