#pragma once
// hw::ComediDevice — a DAQ card (Comedi, through libcomedi) behind hw::Device, as the papers' NI and
// PCI DAQ cards drove their arms: analog inputs give the measurement, analog outputs take the command.
//
// Per channel (ChannelParams): subdevice, channel, range (Comedi range index), analog reference and
// a linear map between the channel's physical value (V or mA, after the board's conversion: see
// converter.hpp) and the signal it carries:
//   input:   signal = scale · phys + offset      (e.g. a potentiometer: rad per V)
//   output:  phys   = scale · signal + offset    (e.g. a current amplifier: V per N·m)
// Inputs fill Measurement.position/velocity/force/force_aux[axis]; outputs read Command.effort or
// Command.position_ref[axis]. An axis with a position input and no velocity input gets the
// velocity the SCARA model's own estimator gives (plant/scara.hpp): the backward difference of
// position over the time between reads, low-passed at velocity_filter_hz,
//   v_k = v_{k−1} + α((x_k − x_{k−1})/Δt − v_{k−1}),  α = 1 − exp(−2π f_c Δt)   (f_c = 0: no estimate).
//
// read():  one comedi_data_read per input; or, with stream.enabled, the scans of a continuous
//          acquisition (comedi_command) reduced to one value per input — the mean of the scans since
//          the previous read() (a boxcar anti-aliasing filter over the loop period) or the latest.
//          A saturated input (raw 0 or maxdata) → Status::Fault; a driver error → CommError; a stream
//          with no new scan for more than stream.max_stale_reads reads → Timeout. `out` keeps its
//          previous contents on a non-Ok status.
// write(): a non-finite command → Fault, nothing written; values beyond the range are clamped to it
//          (counted in clamped_writes()); a driver error → CommError.
// Neither throws; last_error() names the key and the driver's message of the last non-Ok status.
// The constructor validates everything against the board (ParamError naming e.g.
// `device.inputs[2].channel`, the value and what the board has). The destructor stops the stream and
// writes each output's value for a zero signal (offset).
#include "teleop/hw/daq/acquisition.hpp"
#include "teleop/hw/daq/board.hpp"
#include "teleop/hw/device.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace teleop::hw::daq {

enum class Signal { Position, Velocity, Force, ForceAux, Effort, PositionRef };
std::string to_string(Signal s);

struct ChannelParams {
  unsigned subdevice = 0;
  unsigned channel = 0;
  unsigned range = 0;  ///< Comedi range index of the channel
  Reference reference = Reference::Ground;
  Signal signal = Signal::Position;  ///< inputs: position|velocity|force|force_aux; outputs: effort|position_ref
  unsigned axis = 0;                 ///< 0 .. dof−1
  double scale = 1.0;                ///< see the header comment (input: signal per phys; output: phys per signal)
  double offset = 0.0;
};

enum class StreamReduce { Mean, Latest };

struct StreamParams {
  bool enabled = false;
  double scan_period_s = 1e-4;  ///< one scan of all inputs every this long (board may round)
  StreamReduce reduce = StreamReduce::Mean;
  int max_stale_reads = 3;  ///< consecutive reads without a new scan tolerated (value held) before Timeout
};

struct ComediParams {
  std::string file = "/dev/comedi0";
  std::string calibration_file;  ///< "" = the board's default calibration file if it exists, else none
  std::vector<ChannelParams> inputs;
  std::vector<ChannelParams> outputs;
  StreamParams stream;  ///< for the inputs
  int dof = 2;
  double velocity_filter_hz = 10.0;  ///< velocity estimate of position-only axes; 0 = leave velocity 0
  std::string key = "device";  ///< prefix of the keys in error messages
};

/// Checks `p` against the board; throws core::ParamError naming the key (`<key>.inputs[i].range`),
/// the value and what the board offers. Pure: unit-tested against FakeBoard descriptions.
void validate(const ComediParams& p, const BoardInfo& board);

class ComediDevice : public Device {
 public:
  /// Opens p.file with libcomedi (ParamError `<key>.file` when missing or not a Comedi device).
  explicit ComediDevice(const ComediParams& p);
  /// On a given board (a FakeBoard in tests). Throws ParamError("board") on null. `now_s` is the
  /// clock of Measurement.t_s and of the velocity estimate (default: steady clock since construction).
  ComediDevice(std::unique_ptr<Board> board, const ComediParams& p, std::function<double()> now_s = {});
  ~ComediDevice() override;
  ComediDevice(const ComediDevice&) = delete;
  ComediDevice& operator=(const ComediDevice&) = delete;

  Status read(core::Measurement& out) override;
  Status write(const core::Command& cmd) override;
  int dof() const override { return p_.dof; }

  /// "<key>: <what>" of the last non-Ok status (empty before any).
  const std::string& last_error() const { return error_; }
  const Board& board() const { return *board_; }
  const ComediParams& params() const { return p_; }
  const Converter& input_converter(std::size_t i) const { return in_conv_.at(i); }
  const Converter& output_converter(std::size_t i) const { return out_conv_.at(i); }
  /// The accepted scan period of the stream (0 without one).
  double stream_scan_period_s() const { return acq_ ? acq_->scan_period_s() : 0.0; }
  std::uint64_t stream_scans() const { return stream_scans_; }
  std::uint64_t clamped_writes() const { return clamped_writes_; }
  std::uint64_t saturated_reads() const { return saturated_reads_; }

 private:
  Status fail(Status s, std::string what);
  Status read_single(std::vector<double>& phys);
  Status read_stream(std::vector<double>& phys);

  std::unique_ptr<Board> board_;
  ComediParams p_;
  std::vector<Converter> in_conv_, out_conv_;
  std::unique_ptr<Acquisition> acq_;
  std::vector<double> phys_, held_, scans_;
  std::function<double()> now_s_;
  std::vector<int> estimate_axes_;  // axes whose velocity is estimated from position
  core::Vec3 prev_position_ = core::Vec3::Zero(), velocity_est_ = core::Vec3::Zero();
  double prev_t_s_ = 0.0;
  bool have_prev_ = false;
  std::string error_;
  int stale_reads_ = 0;
  bool have_scan_ = false;
  std::uint64_t stream_scans_ = 0, clamped_writes_ = 0, saturated_reads_ = 0;
};

}  // namespace teleop::hw::daq

namespace teleop::hw {
using ComediDevice = daq::ComediDevice;
}  // namespace teleop::hw
