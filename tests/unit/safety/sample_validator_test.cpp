#include "param_key.hpp"
#include "teleop/safety/sample_validator.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <new>
#include <optional>
#include <random>
#include <string>

#include "alloc_probe.hpp"
#include "teleop/core/error.hpp"

// ---- allocation probe (see alloc_probe.hpp): plain new/delete forwarded to malloc/free ----------
namespace {
std::atomic<std::uint64_t> g_allocations{0};
}
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
// GCC 12 at -O1 and above inlines these into gtest's `new TestClass` and then reports malloc'd memory
// freed by free() as a new/delete mismatch; both sides are the replacements above, so it is not one.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
namespace teleop::safety::probe {
std::uint64_t allocations() noexcept { return g_allocations.load(std::memory_order_relaxed); }
}  // namespace teleop::safety::probe
// -------------------------------------------------------------------------------------------------

using namespace teleop;
using namespace teleop::safety;

namespace sample_validator_test {  // this file's helpers: unity builds batch test files

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::int64_t kS = 1'000'000'000;

ValidatorParams fuzz_params() {
  ValidatorParams p;
  p.session_id = 0xC0FFEE;
  p.max_abs_position = 2.0;
  p.max_abs_velocity = 5.0;
  p.max_abs_force = 50.0;
  p.max_abs_wave = 100.0;
  p.max_abs_energy_J = 1e3;
  p.check_age = true;
  p.max_age_s = 0.5;
  p.max_future_s = 0.001;
  return p;
}

core::StateMsg good(std::uint64_t seq, std::int64_t stamp) {
  core::StateMsg m;
  m.hdr.session_id = 0xC0FFEE;
  m.hdr.seq = seq;
  m.hdr.t_mono_ns = stamp;
  m.position = {0.1, -0.2, 0.3};
  m.velocity = {1.0, 0.0, -1.0};
  m.force = {5.0, 0.0, 0.0};
  m.node_state = 2;
  return m;
}

// The oracle: the documented rules, written independently of the implementation (per field, per
// axis, in precedence order).
std::optional<Reject> oracle(const core::StateMsg& m, std::int64_t recv, std::uint64_t last_seq, const ValidatorParams& p) {
  if (m.hdr.session_id != p.session_id) return Reject::WrongSession;
  const core::Arr3* fields[] = {&m.position, &m.velocity, &m.force, &m.wave};
  const double lims[] = {p.max_abs_position, p.max_abs_velocity, p.max_abs_force, p.max_abs_wave};
  for (const auto* f : fields)
    for (double v : *f)
      if (std::isnan(v) || std::isinf(v)) return Reject::NotFinite;
  if (std::isnan(m.energy_J) || std::isinf(m.energy_J)) return Reject::NotFinite;
  for (int k = 0; k < 4; ++k)
    for (double v : *fields[k])
      if (v > lims[k] || v < -lims[k]) return Reject::OutOfRange;
  if (m.energy_J > p.max_abs_energy_J || m.energy_J < -p.max_abs_energy_J) return Reject::OutOfRange;
  if (m.node_state > 4) return Reject::OutOfRange;
  if (m.hdr.seq <= last_seq) return Reject::OldSequence;
  if (p.check_age) {
    // long double holds every int64 difference exactly enough for these magnitudes.
    const long double age = static_cast<long double>(recv) - static_cast<long double>(m.hdr.t_mono_ns);
    if (age > p.max_age_s * 1e9L) return Reject::TooOld;
    if (-age > p.max_future_s * 1e9L) return Reject::FutureStamp;
  }
  return std::nullopt;
}
}  // namespace

TEST(SampleValidator, AcceptsAGoodSampleAndAdvancesTheSequence) {
  SampleValidator v(fuzz_params());
  const std::int64_t now = 100 * kS;
  EXPECT_TRUE(v.accept(good(1, now - 1000), now));
  EXPECT_EQ(v.last_seq(), 1u);
  EXPECT_EQ(v.accepted(), 1u);
  EXPECT_FALSE(v.accept(good(1, now - 1000), now));  // the same sample again
  EXPECT_EQ(v.last_reject(), Reject::OldSequence);
  EXPECT_TRUE(v.accept(good(5, now), now));          // gaps are fine (loss)
  EXPECT_FALSE(v.accept(good(4, now), now));         // reordered
  EXPECT_EQ(v.rejected(Reject::OldSequence), 2u);
  EXPECT_EQ(v.rejected_total(), 2u);
}

TEST(SampleValidator, EachCauseIsNamed) {
  SampleValidator v(fuzz_params());
  const std::int64_t now = 100 * kS;
  auto cause = [&](core::StateMsg m) { return v.classify(m, now); };
  core::StateMsg m = good(1, now);
  EXPECT_EQ(cause(m), std::nullopt);
  m.hdr.session_id = 1;
  EXPECT_EQ(cause(m), Reject::WrongSession);
  m = good(1, now);
  m.force[2] = kNaN;
  EXPECT_EQ(cause(m), Reject::NotFinite);
  m = good(1, now);
  m.energy_J = -kInf;
  EXPECT_EQ(cause(m), Reject::NotFinite);
  m = good(1, now);
  m.velocity[1] = -5.000001;
  EXPECT_EQ(cause(m), Reject::OutOfRange);
  m = good(1, now);
  m.position[0] = 2.0;  // exactly at the limit is allowed
  EXPECT_EQ(cause(m), std::nullopt);
  m.node_state = 5;
  EXPECT_EQ(cause(m), Reject::OutOfRange);
  m = good(0, now);
  EXPECT_EQ(cause(m), Reject::OldSequence);  // writers number from 1
  m = good(1, now - kS / 2);
  EXPECT_EQ(cause(m), std::nullopt);  // exactly max_age
  m = good(1, now - kS / 2 - 1);
  EXPECT_EQ(cause(m), Reject::TooOld);
  m = good(1, now + 1'000'000);
  EXPECT_EQ(cause(m), std::nullopt);
  m = good(1, now + 1'000'001);
  EXPECT_EQ(cause(m), Reject::FutureStamp);
  // Precedence: the first applicable rule wins.
  m = good(0, now - 10 * kS);
  m.position[1] = kNaN;
  m.hdr.session_id = 9;
  EXPECT_EQ(cause(m), Reject::WrongSession);
  m.hdr.session_id = 0xC0FFEE;
  EXPECT_EQ(cause(m), Reject::NotFinite);
  m.position[1] = 1e300;
  EXPECT_EQ(cause(m), Reject::OutOfRange);
  m.position[1] = 0.0;
  EXPECT_EQ(cause(m), Reject::OldSequence);
  for (int r = 0; r < static_cast<int>(Reject::Count); ++r) EXPECT_STRNE(to_string(static_cast<Reject>(r)), "?");
}

TEST(SampleValidator, ExtremeStampsNeverWrapIntoFresh) {
  SampleValidator v(fuzz_params());
  const std::int64_t lo = std::numeric_limits<std::int64_t>::min(), hi = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(v.classify(good(1, lo), hi), Reject::TooOld);
  EXPECT_EQ(v.classify(good(1, hi), lo), Reject::FutureStamp);
  EXPECT_EQ(v.classify(good(1, lo), 0), Reject::TooOld);
  EXPECT_EQ(v.classify(good(1, hi), 0), Reject::FutureStamp);
}

TEST(SampleValidator, AgeIsIgnoredWithoutASharedClock) {
  ValidatorParams p = fuzz_params();
  p.check_age = false;
  SampleValidator v(p);
  EXPECT_TRUE(v.accept(good(1, 0), 1000 * kS));
  EXPECT_TRUE(v.accept(good(2, 1000 * kS), 0));
}

TEST(SampleValidator, InfiniteLimitMeansNoLimit) {
  ValidatorParams p = fuzz_params();
  p.max_abs_force = kInf;
  SampleValidator v(p);
  core::StateMsg m = good(1, 0);
  m.force[0] = 1e300;
  EXPECT_EQ(v.classify(m, 0), std::nullopt);
  m.force[0] = kInf;  // still not finite
  EXPECT_EQ(v.classify(m, 0), Reject::NotFinite);
}

TEST(SampleValidator, ResetSequenceAcceptsARestartedWriter) {
  SampleValidator v(fuzz_params());
  ASSERT_TRUE(v.accept(good(1000, 0), 0));
  EXPECT_FALSE(v.accept(good(1, 0), 0));
  v.reset_sequence();
  EXPECT_TRUE(v.accept(good(1, 0), 0));
}

// 1e5 random samples, fixed seed: random field values (mostly legal, sometimes just past a limit
// or absurd), NaN/Inf, old and repeated sequences, wrong sessions, stale and future stamps.
// Every verdict equals the oracle's, so every bad sample is rejected with the right cause and no
// good one is rejected; per-cause counts add up; nothing throws; nothing allocates.
TEST(SampleValidator, FuzzEveryVerdictMatchesTheRules) {
  const ValidatorParams p = fuzz_params();
  SampleValidator v(p);
  std::mt19937_64 rng(0x5AFE7E57);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto chance = [&](double q) { return u01(rng) < q; };
  const double specials[] = {kNaN, kInf, -kInf, 1e308, -1e308, std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max(), -0.0};
  const double lims[] = {p.max_abs_position, p.max_abs_velocity, p.max_abs_force, p.max_abs_wave};

  std::uint64_t last_seq = 0;
  std::array<std::uint64_t, kRejectCount> want_counts{};
  std::uint64_t want_accepted = 0;
  std::int64_t now = 10 * kS;
  std::uint64_t allocs = 0;
  constexpr int kN = 100'000;
  for (int n = 0; n < kN; ++n) {
    now += static_cast<std::int64_t>(u01(rng) * 2e6);
    core::StateMsg m;
    m.hdr.session_id = chance(0.05) ? static_cast<std::uint64_t>(rng()) : p.session_id;
    m.hdr.seq = chance(0.1) ? static_cast<std::uint64_t>(u01(rng) * static_cast<double>(last_seq + 1))
                            : last_seq + 1 + static_cast<std::uint64_t>(u01(rng) * 3.0);
    const double age_s = chance(0.05) ? u01(rng) * 2.0 : chance(0.05) ? -u01(rng) * 0.003 : u01(rng) * 0.49;
    m.hdr.t_mono_ns = now - static_cast<std::int64_t>(age_s * 1e9);
    core::Arr3* fields[] = {&m.position, &m.velocity, &m.force, &m.wave};
    for (int k = 0; k < 4; ++k) {
      for (double& x : *fields[k]) {
        const double r = u01(rng);
        if (r < 0.003) x = specials[rng() % 8];
        else if (r < 0.01) x = lims[k] * (1.0 + 1e-9 + u01(rng)) * (chance(0.5) ? 1 : -1);  // just past
        else if (r < 0.012) x = lims[k] * (chance(0.5) ? 1 : -1);                         // exactly at
        else x = lims[k] * (2.0 * u01(rng) - 1.0);
      }
    }
    m.energy_J = chance(0.005) ? specials[rng() % 8] : 2e3 * u01(rng) - 1e3;
    m.node_state = chance(0.01) ? static_cast<std::uint32_t>(rng()) : static_cast<std::uint32_t>(rng() % 5);

    const std::optional<Reject> want = oracle(m, now, last_seq, p);
    const std::uint64_t a0 = probe::allocations();
    const std::optional<Reject> got = v.classify(m, now);
    const bool ok = v.accept(m, now);
    allocs += probe::allocations() - a0;
    ASSERT_EQ(got, want) << "sample " << n;
    ASSERT_EQ(ok, !want.has_value()) << "sample " << n;
    if (ok) {
      last_seq = m.hdr.seq;
      ++want_accepted;
    } else {
      ++want_counts[static_cast<std::size_t>(*want)];
      ASSERT_EQ(v.last_reject(), *want);
    }
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(v.accepted(), want_accepted);
  EXPECT_EQ(v.rejected_counts(), want_counts);
  EXPECT_EQ(v.accepted() + v.rejected_total(), static_cast<std::uint64_t>(kN));
  // Every cause was exercised, and plenty of good samples got through.
  for (std::size_t r = 0; r < kRejectCount; ++r) EXPECT_GT(want_counts[r], 100u) << to_string(static_cast<Reject>(r));
  EXPECT_GT(want_accepted, 20'000u);
}

TEST(SampleValidator, ParamsAreValidatedByKey) {
  auto with = [](auto f) {
    ValidatorParams p;
    f(p);
    return key_of([&] { SampleValidator v(p); });
  };
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_abs_position = 0.0; }), "max_abs_position");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_abs_velocity = -1.0; }), "max_abs_velocity");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_abs_force = kNaN; }), "max_abs_force");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_abs_wave = 0.0; }), "max_abs_wave");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_abs_energy_J = -kInf; }), "max_abs_energy_J");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_age_s = 0.0; }), "max_age_s");
  EXPECT_EQ(with([](ValidatorParams& p) { p.max_future_s = -0.001; }), "max_future_s");
  EXPECT_EQ(with([](ValidatorParams&) {}), "<no throw>");
}

}  // namespace sample_validator_test
