#pragma once
// A board without a kernel: the test double of Board (as MockDevice/FaultyDevice are for Device).
// It behaves like comedi_test's loopback — a read of an AI channel n returns the code last written
// to channel n of the first AO subdevice (mid-scale before any write) unless set_raw() fixed it —
// and it injects the errors a driver reports (failing reads, writes, stream reads). Its stream
// delivers samples from a generator, `chunk` samples per read_stream() call, so whole scans may be
// split across calls as a real driver's buffer splits them.
#include "teleop/hw/daq/board.hpp"

#include <functional>
#include <map>
#include <memory>
#include <tuple>
#include <utility>

namespace teleop::hw::daq {

/// comedi_test's description (kernel 6.1): subdevice 0 AI and 1 AO, 8 channels each, maxdata
/// 0xffff, ranges 0: [-10, 10] V and 1: [-5, 5] V, reference ground only, both can stream.
BoardInfo comedi_test_board(const std::string& file = "/dev/comedi0");

class FakeBoard : public Board {
 public:
  /// raw sample for (scan index, position in the scan, channel)
  using Generator = std::function<std::uint32_t(std::uint64_t scan, std::size_t pos, const ScanChannel&)>;

  explicit FakeBoard(BoardInfo info);

  const BoardInfo& info() const override { return info_; }
  Converter converter(unsigned subdevice, unsigned channel, unsigned range) const override;
  IoResult read(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t& raw) override;
  IoResult write(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t raw) override;
  std::uint64_t start_stream(unsigned subdevice, const std::vector<ScanChannel>& scan,
                             std::uint64_t scan_period_ns) override;
  IoResult read_stream(std::vector<std::uint32_t>& samples) override;
  void stop_stream() override { streaming_ = false; }

  void set_raw(unsigned subdevice, unsigned channel, std::uint32_t raw) { fixed_[{subdevice, channel}] = raw; }
  void fail_reads(std::string error) { read_error_ = std::move(error); }    ///< "" = succeed again
  void fail_writes(std::string error) { write_error_ = std::move(error); }  ///< "" = succeed again
  void fail_stream(std::string error) { stream_error_ = std::move(error); }
  void set_stream(Generator g, std::size_t chunk) { gen_ = std::move(g); chunk_ = chunk; }
  using WriteLog = std::vector<std::tuple<unsigned, unsigned, std::uint32_t>>;
  /// Every successful write: (subdevice, channel, raw).
  const WriteLog& writes() const { return *writes_; }
  /// The same log, outliving the board (to see what a device's destructor wrote).
  std::shared_ptr<const WriteLog> shared_writes() const { return writes_; }
  bool streaming() const { return streaming_; }
  std::uint64_t stream_period_ns() const { return period_ns_; }

 private:
  BoardInfo info_;
  std::map<std::pair<unsigned, unsigned>, std::uint32_t> fixed_, written_;
  std::shared_ptr<WriteLog> writes_ = std::make_shared<WriteLog>();
  std::string read_error_, write_error_, stream_error_;
  Generator gen_;
  std::size_t chunk_ = 0;
  std::vector<ScanChannel> scan_;
  std::uint64_t next_sample_ = 0, period_ns_ = 0;
  bool streaming_ = false;
};

}  // namespace teleop::hw::daq
