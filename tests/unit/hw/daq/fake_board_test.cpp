#include "teleop/hw/daq/fake_board.hpp"

#include <gtest/gtest.h>

using namespace teleop::hw::daq;

// The double must behave like the driver it stands for (the system tests check the real one).
TEST(FakeBoard, DescribesComediTest) {
  const BoardInfo b = comedi_test_board();
  ASSERT_EQ(b.subdevices.size(), 2u);
  EXPECT_EQ(b.subdevices[0].type, SubdeviceType::AnalogInput);
  EXPECT_EQ(b.subdevices[1].type, SubdeviceType::AnalogOutput);
  EXPECT_EQ(b.subdevices[0].channels.size(), 8u);
  EXPECT_EQ(b.subdevices[1].channels[7].maxdata, 0xffffu);
  EXPECT_EQ(b.subdevices[0].channels[0].ranges.size(), 2u);
  EXPECT_EQ(describe(b), "comedi_test (/dev/comedi0): subdevice 0 analog input 8 ch, maxdata 65535, "
                         "subdevice 1 analog output 8 ch, maxdata 65535");
}

TEST(FakeBoard, LoopsAnalogOutputsBackToTheMatchingInput) {
  FakeBoard b(comedi_test_board());
  std::uint32_t raw = 0;
  ASSERT_TRUE(b.read(0, 3, 0, Reference::Ground, raw).ok);
  EXPECT_EQ(raw, 0x7fffu);  // mid-scale before any write
  ASSERT_TRUE(b.write(1, 3, 0, Reference::Ground, 12345).ok);
  ASSERT_TRUE(b.read(0, 3, 1, Reference::Ground, raw).ok);
  EXPECT_EQ(raw, 12345u);
  ASSERT_TRUE(b.read(0, 2, 0, Reference::Ground, raw).ok);
  EXPECT_EQ(raw, 0x7fffu);
  b.set_raw(0, 3, 7);
  ASSERT_TRUE(b.read(0, 3, 0, Reference::Ground, raw).ok);
  EXPECT_EQ(raw, 7u);
}

TEST(FakeBoard, InjectsErrorsAndRoundsTheStreamPeriodToMicroseconds) {
  FakeBoard b(comedi_test_board());
  b.fail_writes("boom");
  EXPECT_FALSE(b.write(1, 0, 0, Reference::Ground, 1).ok);
  EXPECT_TRUE(b.writes().empty());
  std::vector<std::uint32_t> s;
  EXPECT_FALSE(b.read_stream(s).ok);  // no acquisition running
  EXPECT_EQ(b.start_stream(0, {{0, 0, Reference::Ground}}, 12'345'678), 12'346'000u);
  EXPECT_TRUE(b.read_stream(s).ok);
  EXPECT_TRUE(s.empty());
}
