#include "teleop/hw/daq/acquisition.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/daq/fake_board.hpp"

#include <gtest/gtest.h>

#include "param_key.hpp"

using namespace teleop::hw::daq;

TEST(Acquisition, ReturnsWholeScansInPhysicalUnitsAcrossSplitReads) {
  FakeBoard b(comedi_test_board());
  // Three channels; every read delivers 7 samples, so scans straddle reads.
  b.set_stream([](std::uint64_t scan, std::size_t pos, const ScanChannel&) {
    return static_cast<std::uint32_t>(1000 * (pos + 1) + scan);
  }, 7);
  Acquisition a(b, 0, {{0, 0, Reference::Ground}, {1, 1, Reference::Ground}, {2, 0, Reference::Ground}}, 2.5e-4);
  EXPECT_TRUE(b.streaming());
  EXPECT_DOUBLE_EQ(a.scan_period_s(), 2.5e-4);
  const Converter c10(Range{-10, 10, Unit::Volt}, 0xffff), c5(Range{-5, 5, Unit::Volt}, 0xffff);
  std::vector<double> v;
  std::size_t n = 0;
  ASSERT_TRUE(a.read(v, n).ok);
  EXPECT_EQ(n, 2u);  // 7 samples = 2 scans + 1
  ASSERT_EQ(v.size(), 6u);
  EXPECT_DOUBLE_EQ(v[0], c10.to_phys(1000));
  EXPECT_DOUBLE_EQ(v[1], c5.to_phys(2000));  // channel 1 in range 1
  EXPECT_DOUBLE_EQ(v[5], c10.to_phys(3001));
  ASSERT_TRUE(a.read(v, n).ok);
  EXPECT_EQ(n, 2u);  // 1 + 7 = 8 samples = 2 scans + 2
  EXPECT_DOUBLE_EQ(v[6], c10.to_phys(1002));
  EXPECT_EQ(a.total_scans(), 4u);
  EXPECT_EQ(a.saturated_channel(), -1);
}

TEST(Acquisition, FlagsASaturatedChannelAndStopsOnDestruction) {
  FakeBoard b(comedi_test_board());
  b.set_stream([](std::uint64_t, std::size_t pos, const ScanChannel&) { return pos == 1 ? 0xffffu : 100u; }, 4);
  {
    Acquisition a(b, 0, {{0, 0, Reference::Ground}, {1, 0, Reference::Ground}}, 1e-3);
    std::vector<double> v;
    std::size_t n = 0;
    ASSERT_TRUE(a.read(v, n).ok);
    EXPECT_EQ(a.saturated_channel(), 1);
  }
  EXPECT_FALSE(b.streaming());
}

TEST(Acquisition, BadInput) {
  FakeBoard b(comedi_test_board());
  EXPECT_EQ(key_of([&] { Acquisition(b, 0, {{0, 0, Reference::Ground}}, 0.0); }), "stream.scan_period_s");
  EXPECT_EQ(key_of([&] { Acquisition(b, 0, {}, 1e-3); }), "stream");
  BoardInfo no_cmd = comedi_test_board();
  no_cmd.subdevices[0].streaming = false;
  FakeBoard nb(no_cmd);
  EXPECT_EQ(key_of([&] { Acquisition(b, 1, {{0, 0, Reference::Ground}}, 1e-3); }), "stream");  // AO
  EXPECT_EQ(key_of([&] { Acquisition(b, 5, {{0, 0, Reference::Ground}}, 1e-3); }), "stream");
  EXPECT_EQ(key_of([&] { Acquisition(nb, 0, {{0, 0, Reference::Ground}}, 1e-3); }), "stream");
  // Driver errors come back as a result, not an exception.
  Acquisition a(b, 0, {{0, 0, Reference::Ground}}, 1e-3);
  b.fail_stream("read: Input/output error");
  std::vector<double> v;
  std::size_t n = 7;
  const IoResult r = a.read(v, n);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "read: Input/output error");
  EXPECT_EQ(n, 0u);
}
