#pragma once
// A continuous, timed acquisition of a scan of input channels (comedi_command with stop: none) for
// inputs sampled faster than the control loop. The board fills its buffer at the scan rate; read()
// drains what has arrived without blocking and returns whole scans converted to physical values
// (samples of an incomplete scan wait for the next read(), so a scan is never split).
#include "teleop/hw/daq/board.hpp"
#include "teleop/hw/daq/converter.hpp"

#include <cstdint>
#include <vector>

namespace teleop::hw::daq {

class Acquisition {
 public:
  /// Starts the acquisition. Throws ParamError("stream.scan_period_s") for a period outside
  /// [1 µs, 10 s], ParamError("stream") for an empty scan, a subdevice that is not a streaming
  /// analog input, or a board that refuses the command.
  Acquisition(Board& board, unsigned subdevice, std::vector<ScanChannel> scan, double scan_period_s);
  ~Acquisition();
  Acquisition(const Acquisition&) = delete;
  Acquisition& operator=(const Acquisition&) = delete;

  /// Appends the new complete scans to `phys` (scan-major: scan 0 channel 0..n−1, scan 1 ...) and
  /// sets `scans` to how many. Never throws, never blocks.
  IoResult read(std::vector<double>& phys, std::size_t& scans);
  /// Index (in the scan) of a channel that read a saturated code in the last read(), or −1.
  int saturated_channel() const { return saturated_channel_; }
  double scan_period_s() const { return scan_period_s_; }
  std::size_t channels() const { return scan_.size(); }
  std::uint64_t total_scans() const { return total_scans_; }

 private:
  Board& board_;
  std::vector<ScanChannel> scan_;
  std::vector<Converter> conv_;
  std::vector<std::uint32_t> pending_;  // raw samples not yet forming a whole scan
  double scan_period_s_ = 0.0;
  int saturated_channel_ = -1;
  std::uint64_t total_scans_ = 0;
};

}  // namespace teleop::hw::daq
