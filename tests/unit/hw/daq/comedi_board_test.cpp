#include "teleop/hw/daq/comedi_board.hpp"

#include "teleop/core/error.hpp"

#include <gtest/gtest.h>

#include "param_key.hpp"

using namespace teleop::hw::daq;

// What runs without the Comedi kernel driver; the board itself is tested in the VM
// (tests/system/daq).
TEST(ComediBoard, AMissingDeviceFileNamesTheKeyAndThePresentDevices) {
  try {
    ComediBoard b("/dev/comedi97", "device.file");
    FAIL() << "no throw";
  } catch (const teleop::core::ParamError& e) {
    EXPECT_EQ(e.key(), "device.file");
    EXPECT_NE(std::string(e.what()).find("'/dev/comedi97' does not exist (Comedi devices present: "),
              std::string::npos)
        << e.what();
  }
}

TEST(ComediBoard, AFileThatIsNotAComediDeviceIsRefused) {
  EXPECT_EQ(key_of([] { ComediBoard b("/dev/null", "device.file"); }), "device.file");
  try {
    ComediBoard b("/dev/null", "device.file");
  } catch (const teleop::core::ParamError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a usable Comedi device"), std::string::npos) << e.what();
  }
}

TEST(ComediBoard, ListsOnlyDeviceNodesNotSubdeviceNodes) {
  for (const std::string& f : comedi_files_present()) {
    EXPECT_EQ(f.find('_'), std::string::npos) << f;
    EXPECT_EQ(f.rfind("/dev/comedi", 0), 0u) << f;
  }
}
