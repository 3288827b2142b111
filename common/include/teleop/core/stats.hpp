#pragma once
// Small statistics helpers for metrics.json and the benchmarks (not for the control loop: some
// allocate). Pure functions of their input.
#include <nlohmann/json_fwd.hpp>

#include <cstddef>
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
