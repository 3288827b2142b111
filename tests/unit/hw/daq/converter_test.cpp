#include "teleop/hw/daq/converter.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace teleop::hw::daq;

namespace {
const Range kBip10{-10.0, 10.0, Unit::Volt};
constexpr std::uint32_t k16 = 0xffff;
}  // namespace

// Hand calculation: 16 bits over 20 V -> 20/65535 V = 305.18 µV per code.
TEST(Converter, StepIsRangeOverMaxdata) {
  const Converter c(kBip10, k16);
  EXPECT_NEAR(c.step(), 20.0 / 65535.0, 1e-15);
  EXPECT_NEAR(c.step() * 1e6, 305.18, 0.01);
  EXPECT_NEAR(Converter(Range{0.0, 5.0, Unit::Volt}, 0xfff).step(), 5.0 / 4095.0, 1e-15);
}

TEST(Converter, ToPhysIsLinearFromMinToMax) {
  const Converter c(kBip10, k16);
  EXPECT_DOUBLE_EQ(c.to_phys(1), -10.0 + 20.0 / 65535.0);
  EXPECT_DOUBLE_EQ(c.to_phys(32768), -10.0 + 20.0 * 32768.0 / 65535.0);
  EXPECT_DOUBLE_EQ(c.to_phys(65534), -10.0 + 20.0 * 65534.0 / 65535.0);
  // libcomedi flags the end codes as out of range; the value stays finite, saturated() says so.
  EXPECT_DOUBLE_EQ(c.to_phys(0), -10.0);
  EXPECT_DOUBLE_EQ(c.to_phys(k16), 10.0);
  EXPECT_TRUE(c.saturated(0));
  EXPECT_TRUE(c.saturated(k16));
  EXPECT_FALSE(c.saturated(1));
  EXPECT_FALSE(c.saturated(k16 - 1));
}

TEST(Converter, FromPhysRoundsToTheNearestCodeAndClamps) {
  const Converter c(kBip10, k16);
  // 0 V sits between codes 32767 and 32768 (32767.5): rounding picks one of the two.
  const std::uint32_t z = c.from_phys(0.0);
  EXPECT_TRUE(z == 32767 || z == 32768) << z;
  EXPECT_EQ(c.from_phys(-10.0 + 20.0 * 1000.0 / 65535.0), 1000u);
  EXPECT_EQ(c.from_phys(-10.0 + 20.0 * 1000.4 / 65535.0), 1000u);
  EXPECT_EQ(c.from_phys(-10.0 + 20.0 * 1000.6 / 65535.0), 1001u);
  EXPECT_EQ(c.from_phys(11.0), k16);
  EXPECT_EQ(c.from_phys(-11.0), 0u);
  EXPECT_FALSE(c.in_range(10.5));
  EXPECT_TRUE(c.in_range(-10.0));
}

// Quantization: the value a channel actually produces is within half a step of the request, and
// quantizing twice changes nothing.
TEST(Converter, QuantizationErrorIsAtMostHalfAStep) {
  const Converter c(kBip10, k16);
  double worst = 0.0;
  for (int i = 0; i <= 20000; ++i) {
    const double v = -9.99 + 19.98 * i / 20000.0;
    const double q = c.quantize(v);
    worst = std::max(worst, std::abs(q - v));
    EXPECT_DOUBLE_EQ(c.quantize(q), q);
  }
  EXPECT_LE(worst, 0.5 * c.step() + 1e-12);
  EXPECT_GT(worst, 0.4 * c.step());  // the sweep does hit the worst case
}

TEST(Converter, NonFiniteOutputMapsToZeroPhysical) {
  const Converter c(kBip10, k16);
  EXPECT_NEAR(c.to_phys(c.from_phys(NAN)), 0.0, c.step());
  const Converter unipolar(Range{0.0, 5.0, Unit::Volt}, 0xfff);
  EXPECT_EQ(unipolar.from_phys(INFINITY), 0u);
}

// A calibration polynomial goes through comedi_to_physical / comedi_from_physical: an offset and
// gain error of a board (here +2 codes offset, 0.1 % gain) is corrected.
TEST(Converter, CalibrationPolynomialsAreApplied) {
  Polynomial to;
  to.order = 1;
  to.expansion_origin = 32767.5 + 2.0;  // the board's zero code is 2 codes high
  to.coefficients = {0.0, 20.0 / 65535.0 * 1.001, 0.0, 0.0};
  Polynomial from;
  from.order = 1;
  from.expansion_origin = 0.0;
  from.coefficients = {32767.5 + 2.0, 65535.0 / 20.0 / 1.001, 0.0, 0.0};
  const Converter c(kBip10, k16, to, from);
  EXPECT_TRUE(c.calibrated());
  EXPECT_NEAR(c.to_phys(32770), (32770 - 32769.5) * 20.0 / 65535.0 * 1.001, 1e-12);
  EXPECT_EQ(c.from_phys(0.0), 32770u);  // nearbyint(32769.5) -> the even code
  EXPECT_NEAR(c.to_phys(c.from_phys(3.0)), 3.0, c.step());
  EXPECT_EQ(c.from_phys(50.0), c.from_phys(10.0));  // clamped to the range before the polynomial
}

TEST(Converter, RejectsAnEmptyRangeOrResolution) {
  EXPECT_THROW(Converter(Range{1.0, 1.0, Unit::Volt}, k16), teleop::core::ParamError);
  EXPECT_THROW(Converter(Range{1.0, -1.0, Unit::Volt}, k16), teleop::core::ParamError);
  EXPECT_THROW(Converter(kBip10, 0), teleop::core::ParamError);
  Polynomial bad;
  bad.order = 4;
  EXPECT_THROW(Converter(kBip10, k16, bad, bad), teleop::core::ParamError);
}

TEST(Converter, RangeText) {
  EXPECT_EQ(to_string(kBip10), "[-10, 10] V");
  EXPECT_EQ(to_string(Range{4, 20, Unit::MilliAmpere}), "[4, 20] mA");
}
