#pragma once
// A DAQ board as the adapter sees it: a description (subdevices, channels, ranges, resolution) that
// the constructor validates against, and the calls the loop makes (single reads and writes, a
// streaming acquisition). ComediBoard (comedi_board.hpp) is the libcomedi implementation;
// FakeBoard (fake_board.hpp) the test double. Nothing here throws in the loop: the I/O calls return
// an IoResult carrying the driver's error text.
#include "teleop/hw/daq/converter.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace teleop::hw::daq {

/// Analog reference of a channel (Comedi AREF_GROUND/COMMON/DIFF/OTHER).
enum class Reference { Ground, Common, Diff, Other };
std::string to_string(Reference r);

/// Comedi subdevice types the adapter cares about; everything else is Other.
enum class SubdeviceType { AnalogInput, AnalogOutput, Other, Unused };
std::string to_string(SubdeviceType t);

struct ChannelInfo {
  std::uint32_t maxdata = 0;  ///< largest raw code (2^bits − 1)
  std::vector<Range> ranges;  ///< index = Comedi range number
};

struct SubdeviceInfo {
  SubdeviceType type = SubdeviceType::Unused;
  std::vector<ChannelInfo> channels;
  std::vector<Reference> references;  ///< the analog references the subdevice supports
  bool streaming = false;             ///< supports comedi_command in its direction (SDF_CMD_READ/WRITE)
  bool soft_calibrated = false;       ///< SDF_SOFT_CALIBRATED: conversion needs the calibration file
};

struct BoardInfo {
  std::string file;    ///< /dev/comediN
  std::string driver;  ///< e.g. comedi_test
  std::string board;
  std::vector<SubdeviceInfo> subdevices;
};

/// One line a test or an error message can print: "comedi_test (/dev/comedi0): 0 AI 8ch 16bit, 1 AO ...".
std::string describe(const BoardInfo& b);

struct IoResult {
  bool ok = true;
  std::string error;  ///< the driver's message when !ok
  static IoResult fail(std::string e) { return {false, std::move(e)}; }
};

/// A channel of a streaming scan.
struct ScanChannel {
  unsigned channel = 0;
  unsigned range = 0;
  Reference reference = Reference::Ground;
};

class Board {
 public:
  virtual ~Board() = default;
  virtual const BoardInfo& info() const = 0;
  /// The raw<->physical conversion of a channel in a range: the board's calibration where it has
  /// one, the range's linear map otherwise.
  virtual Converter converter(unsigned subdevice, unsigned channel, unsigned range) const = 0;
  /// Applies the board's hardware calibration for a channel setting where it has one (caldacs);
  /// called once per configured channel by the constructor of the device.
  virtual void prepare(unsigned /*subdevice*/, unsigned /*channel*/, unsigned /*range*/, Reference /*ref*/) {}
  /// A one-sample read or write (comedi_data_read / comedi_data_write).
  virtual IoResult read(unsigned subdevice, unsigned channel, unsigned range, Reference ref,
                        std::uint32_t& raw) = 0;
  virtual IoResult write(unsigned subdevice, unsigned channel, unsigned range, Reference ref,
                         std::uint32_t raw) = 0;
  /// Starts a continuous timed acquisition (comedi_command, stop: none) of `scan` every
  /// `scan_period_ns`; returns the period the board accepted (it may round). Throws ParamError("stream")
  /// when the board refuses the command; not a loop call.
  virtual std::uint64_t start_stream(unsigned subdevice, const std::vector<ScanChannel>& scan,
                                     std::uint64_t scan_period_ns) = 0;
  /// Appends the complete samples acquired so far (raw, in scan order; never blocks). A partial
  /// sample is kept for the next call.
  virtual IoResult read_stream(std::vector<std::uint32_t>& samples) = 0;
  virtual void stop_stream() = 0;
};

}  // namespace teleop::hw::daq
