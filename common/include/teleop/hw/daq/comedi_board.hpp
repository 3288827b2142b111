#pragma once
// The libcomedi Board: a /dev/comediN opened with comedi_open, described from the driver
// (subdevices, channels, maxdata, ranges, references, command support), converted through the
// board's calibration file where one exists (comedi_parse_calibration_file: software-calibrated
// subdevices use its polynomials, hardware-calibrated ones get their caldacs applied and the
// hardcal polynomials), through the range's linear map otherwise.
// Streaming reads the device file non-blocking: EINTR is retried, EAGAIN is "nothing yet", a partial
// sample is kept for the next call, EPIPE (the driver's buffer overflowed) and EOF are errors.
#include "teleop/hw/daq/board.hpp"

#include <memory>
#include <string>

namespace teleop::hw::daq {

class ComediBoard : public Board {
 public:
  /// Opens `file`. Throws core::ParamError(key) when it does not exist (the message lists the
  /// /dev/comedi* present) or cannot be opened as a Comedi device. `calibration_file` empty = the
  /// board's default calibration path if that file exists, none otherwise.
  explicit ComediBoard(const std::string& file, const std::string& key = "file",
                       const std::string& calibration_file = "");
  ~ComediBoard() override;
  ComediBoard(const ComediBoard&) = delete;
  ComediBoard& operator=(const ComediBoard&) = delete;

  const BoardInfo& info() const override { return info_; }
  Converter converter(unsigned subdevice, unsigned channel, unsigned range) const override;
  void prepare(unsigned subdevice, unsigned channel, unsigned range, Reference ref) override;
  IoResult read(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t& raw) override;
  IoResult write(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t raw) override;
  std::uint64_t start_stream(unsigned subdevice, const std::vector<ScanChannel>& scan,
                             std::uint64_t scan_period_ns) override;
  IoResult read_stream(std::vector<std::uint32_t>& samples) override;
  void stop_stream() override;

  /// The calibration file in use ("" = none: linear conversion from the ranges).
  const std::string& calibration_file() const { return calibration_file_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  BoardInfo info_;
  std::string calibration_file_;
};

/// The /dev/comedi* device files present (sorted), for error messages.
std::vector<std::string> comedi_files_present();

}  // namespace teleop::hw::daq
