// In the VM: a streaming acquisition (comedi_command) on comedi_test returns its documented
// waveforms. The driver (drivers/comedi/drivers/comedi_test.c, module parameters `amplitude` in µV
// and `period` in µs, defaults 1 V and 0.1 s when 0) generates on AI channel 0 a sawtooth from −A
// to +A over each period and on channel 1 a square wave, −A for the first half period and +A for
// the second, around mid-scale. Samples are stamped with the acquisition's own clock (one scan
// period apart), so the period measured in samples is exact even when the emulated VM stalls.
//
// Tolerances: amplitude (square wave: half the difference of its levels; sawtooth: its peak-to-peak,
// which sampling every dt makes 2A(1 − dt/period)) within 2 quantization steps (the driver truncates
// A to whole codes and its zero is the code maxdata/2, half a code below 0 V); period within one
// scan period.
#include "teleop/hw/daq/acquisition.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/daq/comedi_board.hpp"
#include "teleop/hw/daq/comedi_device.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>
#include <vector>

using namespace teleop;
using namespace teleop::hw;
using namespace teleop::hw::daq;

namespace {
// The module's parameters as loaded (0 = the driver's default).
double module_param(const std::string& name, double def) {
  std::ifstream f("/sys/module/comedi_test/parameters/" + name);
  double v = 0;
  if (f >> v && v > 0) return v;
  return def;
}
const double kAmplitude_V = module_param("amplitude", 1e6) * 1e-6;
const double kPeriod_s = module_param("period", 1e5) * 1e-6;

// Collects at least `scans` scans (bounded by a wall-clock limit).
std::vector<double> collect(Acquisition& a, std::size_t scans) {
  std::vector<double> v;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (v.size() < scans * a.channels() && std::chrono::steady_clock::now() < deadline) {
    std::size_t n = 0;
    const IoResult r = a.read(v, n);
    EXPECT_TRUE(r.ok) << r.error;
    if (!r.ok) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return v;
}

// Indices where the sawtooth wraps (drops by more than the amplitude).
std::vector<std::size_t> wraps(const std::vector<double>& v, std::size_t stride, std::size_t pos, double amp) {
  std::vector<std::size_t> w;
  for (std::size_t i = stride + pos; i < v.size(); i += stride) {
    if (v[i - stride] - v[i] > amp) w.push_back(i / stride);
  }
  return w;
}
}  // namespace

TEST(ComediTestStream, SawtoothAndSquareWaveHaveTheDocumentedAmplitudeAndPeriod) {
  for (unsigned range : {0u, 1u}) {
    ComediBoard b("/dev/comedi0");
    const double dt_s = 1e-3;
    Acquisition a(b, 0, {{0, range, Reference::Ground}, {1, range, Reference::Ground}}, dt_s);
    ASSERT_DOUBLE_EQ(a.scan_period_s(), dt_s);
    const std::size_t per_period = static_cast<std::size_t>(std::lround(kPeriod_s / dt_s));
    const std::vector<double> v = collect(a, 5 * per_period);  // five periods
    ASSERT_GE(v.size(), 5 * per_period * 2);
    const double step = b.converter(0, 0, range).step();

    // Square wave (channel 1): the mean of each level.
    double hi = 0, lo = 0;
    int n_hi = 0, n_lo = 0;
    for (std::size_t i = 1; i < v.size(); i += 2) {
      if (v[i] > 0) { hi += v[i]; ++n_hi; } else { lo += v[i]; ++n_lo; }
    }
    ASSERT_GT(n_hi, 0);
    ASSERT_GT(n_lo, 0);
    const double amp_square = (hi / n_hi - lo / n_lo) / 2.0;
    // Sawtooth (channel 0): extremes.
    double smin = 1e9, smax = -1e9;
    for (std::size_t i = 0; i < v.size(); i += 2) { smin = std::min(smin, v[i]); smax = std::max(smax, v[i]); }
    // Periods: sawtooth wraps and square-wave edges, in scans.
    const std::vector<std::size_t> w = wraps(v, 2, 0, kAmplitude_V);
    ASSERT_GE(w.size(), 3u);
    double worst_period_err_s = 0.0;
    for (std::size_t k = 1; k < w.size(); ++k) {
      const double period = static_cast<double>(w[k] - w[k - 1]) * dt_s;
      worst_period_err_s = std::max(worst_period_err_s, std::abs(period - kPeriod_s));
      EXPECT_NEAR(period, kPeriod_s, dt_s) << "wrap " << k;
    }
    std::size_t edges = 0, first_edge = 0, last_edge = 0;
    for (std::size_t i = 3; i < v.size(); i += 2) {
      if ((v[i] > 0) != (v[i - 2] > 0)) {
        if (!edges) first_edge = i / 2;
        last_edge = i / 2;
        ++edges;
      }
    }
    ASSERT_GE(edges, 4u);
    const double half_period = static_cast<double>(last_edge - first_edge) * dt_s / static_cast<double>(edges - 1);
    std::printf("[ stream ] range %u: square amplitude %.6f V, sawtooth %.6f..%.6f V (A = %.6f V, step %.1f µV); "
                "period %.4f s over %zu wraps (worst error %.4f s), square half period %.4f s; %zu scans\n",
                range, amp_square, smin, smax, kAmplitude_V, step * 1e6, kPeriod_s, w.size() - 1,
                worst_period_err_s, half_period, v.size() / 2);
    EXPECT_NEAR(amp_square, kAmplitude_V, 2 * step);
    // The sawtooth rises 2A per period; the samples of one period span (period/dt − 1) scan periods
    // of it (their phase in the period is fixed), so peak-to-peak = 2A(1 − dt/period).
    EXPECT_NEAR(smax - smin, 2 * kAmplitude_V * (1.0 - dt_s / kPeriod_s), 2 * step);
    EXPECT_GE(smin, -kAmplitude_V - 2 * step);
    EXPECT_LE(smax, kAmplitude_V + 2 * step);
    EXPECT_NEAR(half_period, kPeriod_s / 2, dt_s);
  }
}

// Channels 2..7 are a flat 0 V (mid-scale) in a stream; the adapter's stream reduces the scans since
// each read to their mean, and scans arrive at the scan rate of the wall clock.
TEST(ComediTestStream, DeviceStreamDeliversScansAtTheScanRate) {
  ComediParams p;
  p.dof = 2;
  p.inputs = {ChannelParams{0, 2, 0, Reference::Ground, Signal::Position, 0, 1.0, 0.0},
              ChannelParams{0, 3, 1, Reference::Ground, Signal::Velocity, 1, 1.0, 0.0}};
  p.stream.enabled = true;
  p.stream.scan_period_s = 2e-4;
  p.stream.max_stale_reads = 1000;
  ComediDevice dev(p);
  EXPECT_DOUBLE_EQ(dev.stream_scan_period_s(), 2e-4);
  const auto t0 = std::chrono::steady_clock::now();
  core::Measurement m;
  int ok = 0, not_ready = 0;
  for (int i = 0; i < 100; ++i) {  // a 200 Hz loop for 0.5 s
    std::this_thread::sleep_until(t0 + std::chrono::milliseconds(5 * (i + 1)));
    const Status s = dev.read(m);
    if (s == Status::Ok) {
      ++ok;
      EXPECT_NEAR(m.position(0), 0.0, dev.input_converter(0).step());
      EXPECT_NEAR(m.velocity(1), 0.0, dev.input_converter(1).step());
    } else {
      EXPECT_EQ(s, Status::NotReady) << dev.last_error();  // only before the first scan
      EXPECT_EQ(ok, 0);
      ++not_ready;
    }
  }
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double expected = elapsed_s / 2e-4;
  std::printf("[ stream ] device: %llu scans in %.3f s (%.0f expected at the scan rate), %d ok reads, %d not ready\n",
              static_cast<unsigned long long>(dev.stream_scans()), elapsed_s, expected, ok, not_ready);
  EXPECT_GE(ok, 90);
  // The driver generates every sample whose time has passed; at most the last timer tick (a few ms)
  // is still pending.
  EXPECT_GE(static_cast<double>(dev.stream_scans()), 0.9 * expected);
  EXPECT_LE(static_cast<double>(dev.stream_scans()), 1.01 * expected);
}

TEST(ComediTestStream, RefusedCommandsAreParamErrors) {
  ComediBoard b("/dev/comedi0");
  // The AO subdevice takes output commands only: no timed input acquisition.
  EXPECT_THROW(Acquisition(b, 1, {{0, 0, Reference::Ground}}, 1e-3), core::ParamError);
  // A scan period beyond what the adapter accepts is refused by validation with the key.
  ComediParams p;
  p.dof = 1;
  p.inputs = {ChannelParams{0, 0, 0, Reference::Ground, Signal::Position, 0, 1.0, 0.0}};
  p.stream.enabled = true;
  p.stream.scan_period_s = 20.0;
  try {
    ComediDevice d(p);
    FAIL() << "no throw";
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "device.stream.scan_period_s");
  }
}
