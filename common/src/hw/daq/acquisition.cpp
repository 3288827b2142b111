#include "teleop/hw/daq/acquisition.hpp"

#include "teleop/core/error.hpp"

#include <cmath>
#include <string>

namespace teleop::hw::daq {

Acquisition::Acquisition(Board& board, unsigned subdevice, std::vector<ScanChannel> scan, double scan_period_s)
    : board_(board), scan_(std::move(scan)) {
  core::require_range("stream.scan_period_s", scan_period_s, 1e-6, 10.0);
  if (scan_.empty()) throw core::ParamError("stream", "a streaming acquisition needs at least one channel");
  const auto& subs = board_.info().subdevices;
  if (subdevice >= subs.size() || subs[subdevice].type != SubdeviceType::AnalogInput || !subs[subdevice].streaming) {
    throw core::ParamError("stream", "subdevice " + std::to_string(subdevice) +
                                         " is not an analog input that can stream (comedi_command)");
  }
  for (const ScanChannel& c : scan_) conv_.push_back(board_.converter(subdevice, c.channel, c.range));
  const auto period_ns = static_cast<std::uint64_t>(std::llround(scan_period_s * 1e9));
  scan_period_s_ = static_cast<double>(board_.start_stream(subdevice, scan_, period_ns)) * 1e-9;
}

Acquisition::~Acquisition() { board_.stop_stream(); }

IoResult Acquisition::read(std::vector<double>& phys, std::size_t& scans) {
  scans = 0;
  saturated_channel_ = -1;
  IoResult r = board_.read_stream(pending_);
  const std::size_t n = scan_.size();
  const std::size_t whole = pending_.size() / n;
  for (std::size_t s = 0; s < whole; ++s) {
    for (std::size_t c = 0; c < n; ++c) {
      const std::uint32_t raw = pending_[s * n + c];
      if (conv_[c].saturated(raw)) saturated_channel_ = static_cast<int>(c);
      phys.push_back(conv_[c].to_phys(raw));
    }
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(whole * n));
  scans = whole;
  total_scans_ += whole;
  return r;
}

}  // namespace teleop::hw::daq
