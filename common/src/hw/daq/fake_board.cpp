#include "teleop/hw/daq/fake_board.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>

namespace teleop::hw::daq {

BoardInfo comedi_test_board(const std::string& file) {
  BoardInfo b;
  b.file = file;
  b.driver = "comedi_test";
  b.board = "comedi_test";
  for (SubdeviceType t : {SubdeviceType::AnalogInput, SubdeviceType::AnalogOutput}) {
    SubdeviceInfo s;
    s.type = t;
    s.references = {Reference::Ground};
    s.streaming = true;
    for (int c = 0; c < 8; ++c) s.channels.push_back(ChannelInfo{0xffff, {Range{-10, 10, Unit::Volt}, Range{-5, 5, Unit::Volt}}});
    b.subdevices.push_back(std::move(s));
  }
  return b;
}

FakeBoard::FakeBoard(BoardInfo info) : info_(std::move(info)) {}

Converter FakeBoard::converter(unsigned subdevice, unsigned channel, unsigned range) const {
  const ChannelInfo& ch = info_.subdevices.at(subdevice).channels.at(channel);
  return Converter(ch.ranges.at(range), ch.maxdata);
}

IoResult FakeBoard::read(unsigned subdevice, unsigned channel, unsigned /*range*/, Reference /*ref*/,
                         std::uint32_t& raw) {
  if (!read_error_.empty()) return IoResult::fail(read_error_);
  if (auto it = fixed_.find({subdevice, channel}); it != fixed_.end()) {
    raw = it->second;
    return {};
  }
  for (unsigned s = 0; s < info_.subdevices.size(); ++s) {
    if (info_.subdevices[s].type != SubdeviceType::AnalogOutput) continue;
    if (auto it = written_.find({s, channel}); it != written_.end()) {
      raw = it->second;
      return {};
    }
    break;
  }
  raw = info_.subdevices.at(subdevice).channels.at(channel).maxdata / 2;
  return {};
}

IoResult FakeBoard::write(unsigned subdevice, unsigned channel, unsigned /*range*/, Reference /*ref*/,
                          std::uint32_t raw) {
  if (!write_error_.empty()) return IoResult::fail(write_error_);
  written_[{subdevice, channel}] = raw;
  writes_->emplace_back(subdevice, channel, raw);
  return {};
}

std::uint64_t FakeBoard::start_stream(unsigned subdevice, const std::vector<ScanChannel>& scan,
                                      std::uint64_t scan_period_ns) {
  if (subdevice >= info_.subdevices.size() || !info_.subdevices[subdevice].streaming) {
    throw core::ParamError("stream", "subdevice " + std::to_string(subdevice) + " cannot stream");
  }
  scan_ = scan;
  next_sample_ = 0;
  // Like comedi_test: the period is rounded to whole microseconds.
  period_ns_ = std::max<std::uint64_t>(1000, (scan_period_ns + 500) / 1000 * 1000);
  streaming_ = true;
  return period_ns_;
}

IoResult FakeBoard::read_stream(std::vector<std::uint32_t>& samples) {
  if (!streaming_) return IoResult::fail("no acquisition running");
  if (!stream_error_.empty()) return IoResult::fail(stream_error_);
  if (!gen_) return {};
  for (std::size_t k = 0; k < chunk_; ++k, ++next_sample_) {
    const std::size_t pos = static_cast<std::size_t>(next_sample_ % scan_.size());
    samples.push_back(gen_(next_sample_ / scan_.size(), pos, scan_[pos]));
  }
  return {};
}

}  // namespace teleop::hw::daq
