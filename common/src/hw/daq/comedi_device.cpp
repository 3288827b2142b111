#include "teleop/hw/daq/comedi_device.hpp"

#include "teleop/core/error.hpp"
#include "teleop/hw/daq/comedi_board.hpp"

#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

namespace teleop::hw::daq {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

std::string to_string(Reference r) {
  switch (r) {
    case Reference::Ground: return "ground";
    case Reference::Common: return "common";
    case Reference::Diff: return "diff";
    case Reference::Other: return "other";
  }
  return "?";
}

std::string to_string(SubdeviceType t) {
  switch (t) {
    case SubdeviceType::AnalogInput: return "analog input";
    case SubdeviceType::AnalogOutput: return "analog output";
    case SubdeviceType::Other: return "other (not analog)";
    case SubdeviceType::Unused: return "unused";
  }
  return "?";
}

std::string to_string(Signal s) {
  switch (s) {
    case Signal::Position: return "position";
    case Signal::Velocity: return "velocity";
    case Signal::Force: return "force";
    case Signal::ForceAux: return "force_aux";
    case Signal::Effort: return "effort";
    case Signal::PositionRef: return "position_ref";
  }
  return "?";
}

std::string describe(const BoardInfo& b) {
  std::ostringstream os;
  os << b.driver << " (" << b.file << "):";
  for (std::size_t s = 0; s < b.subdevices.size(); ++s) {
    const SubdeviceInfo& sd = b.subdevices[s];
    os << (s ? "," : "") << " subdevice " << s << ' ' << to_string(sd.type);
    if (!sd.channels.empty()) {
      os << ' ' << sd.channels.size() << " ch, maxdata " << sd.channels[0].maxdata;
    }
  }
  return os.str();
}

namespace {
std::string idx(const std::string& key, const char* list, std::size_t i) {
  return key + "." + list + "[" + std::to_string(i) + "]";
}

std::string subdevices_of(const BoardInfo& b, SubdeviceType t) {
  std::string out;
  for (std::size_t s = 0; s < b.subdevices.size(); ++s) {
    if (b.subdevices[s].type == t) out += (out.empty() ? "" : ", ") + std::to_string(s);
  }
  return out.empty() ? "none" : out;
}

void validate_channel(const ChannelParams& c, const std::string& k, bool input, int dof, const BoardInfo& b) {
  const SubdeviceType want = input ? SubdeviceType::AnalogInput : SubdeviceType::AnalogOutput;
  const std::string kind = input ? "analog input" : "analog output";
  if (c.subdevice >= b.subdevices.size()) {
    throw core::ParamError(k + ".subdevice", "value " + std::to_string(c.subdevice) + ": the board has subdevices 0.." +
                                                 std::to_string(b.subdevices.size() - 1) + " (" + kind +
                                                 " subdevices: " + subdevices_of(b, want) + "; " + describe(b) + ")");
  }
  const SubdeviceInfo& sd = b.subdevices[c.subdevice];
  if (sd.type != want) {
    throw core::ParamError(k + ".subdevice", "value " + std::to_string(c.subdevice) + " is an " + to_string(sd.type) +
                                                 " subdevice; this needs an " + kind + " (the board's: " +
                                                 subdevices_of(b, want) + ")");
  }
  if (c.channel >= sd.channels.size()) {
    throw core::ParamError(k + ".channel", "value " + std::to_string(c.channel) + ": subdevice " +
                                               std::to_string(c.subdevice) + " has channels 0.." +
                                               std::to_string(sd.channels.size() - 1));
  }
  const ChannelInfo& ch = sd.channels[c.channel];
  if (c.range >= ch.ranges.size()) {
    std::string have;
    for (std::size_t r = 0; r < ch.ranges.size(); ++r) {
      have += (r ? ", " : "") + std::to_string(r) + ": " + to_string(ch.ranges[r]);
    }
    throw core::ParamError(k + ".range", "value " + std::to_string(c.range) + ": channel " + std::to_string(c.channel) +
                                             " of subdevice " + std::to_string(c.subdevice) + " has ranges " +
                                             (have.empty() ? "none" : have));
  }
  bool ref_ok = false;
  std::string refs;
  for (Reference r : sd.references) {
    ref_ok = ref_ok || r == c.reference;
    refs += (refs.empty() ? "" : ", ") + to_string(r);
  }
  if (!ref_ok) {
    throw core::ParamError(k + ".reference", "value " + to_string(c.reference) + ": subdevice " +
                                                 std::to_string(c.subdevice) + " supports " + (refs.empty() ? "none" : refs));
  }
  const bool signal_ok = input ? (c.signal == Signal::Position || c.signal == Signal::Velocity ||
                                  c.signal == Signal::Force || c.signal == Signal::ForceAux)
                               : (c.signal == Signal::Effort || c.signal == Signal::PositionRef);
  if (!signal_ok) {
    throw core::ParamError(k + ".signal", "value " + to_string(c.signal) + " (allowed: " +
                                              (input ? "position, velocity, force, force_aux" : "effort, position_ref") + ")");
  }
  if (static_cast<int>(c.axis) >= dof) {
    throw core::ParamError(k + ".axis", "value " + std::to_string(c.axis) + " is outside the allowed range [0, " +
                                            std::to_string(dof - 1) + "] (dof " + std::to_string(dof) + ")");
  }
  if (!std::isfinite(c.scale) || c.scale == 0.0) {
    throw core::ParamError(k + ".scale", "value " + core::fmt_value(c.scale) + " must be finite and non-zero");
  }
  if (!std::isfinite(c.offset)) throw core::ParamError(k + ".offset", "value " + core::fmt_value(c.offset) + " must be finite");
}
}  // namespace

void validate(const ComediParams& p, const BoardInfo& b) {
  const std::string& k = p.key;
  if (p.dof < 1 || p.dof > 3) {
    throw core::ParamError(k + ".dof", "value " + std::to_string(p.dof) + " is outside the allowed range [1, 3]");
  }
  if (p.inputs.empty() && p.outputs.empty()) {
    throw core::ParamError(k + ".inputs", "at least one input or output channel is required");
  }
  core::require_range(k + ".velocity_filter_hz", p.velocity_filter_hz, 0.0, 1e5);
  std::map<std::pair<Signal, unsigned>, std::string> signal_owner;
  std::map<std::pair<unsigned, unsigned>, std::string> channel_owner;
  for (int pass = 0; pass < 2; ++pass) {
    const bool input = pass == 0;
    const auto& list = input ? p.inputs : p.outputs;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string ki = idx(k, input ? "inputs" : "outputs", i);
      validate_channel(list[i], ki, input, p.dof, b);
      const auto sig = std::make_pair(list[i].signal, list[i].axis);
      if (auto [it, fresh] = signal_owner.emplace(sig, ki); !fresh) {
        throw core::ParamError(ki + ".signal", to_string(list[i].signal) + "[" + std::to_string(list[i].axis) +
                                                   "] is already carried by " + it->second);
      }
      const auto chan = std::make_pair(list[i].subdevice, list[i].channel);
      if (auto [it, fresh] = channel_owner.emplace(chan, ki); !fresh) {
        throw core::ParamError(ki + ".channel", "subdevice " + std::to_string(chan.first) + " channel " +
                                                    std::to_string(chan.second) + " is already used by " + it->second);
      }
    }
  }
  if (p.stream.enabled) {
    if (p.inputs.empty()) throw core::ParamError(k + ".stream.enabled", "streaming needs at least one input");
    const unsigned sub = p.inputs[0].subdevice;
    for (std::size_t i = 1; i < p.inputs.size(); ++i) {
      if (p.inputs[i].subdevice != sub) {
        throw core::ParamError(idx(k, "inputs", i) + ".subdevice",
                               "value " + std::to_string(p.inputs[i].subdevice) +
                                   ": a stream scans one subdevice, and inputs[0] is on subdevice " + std::to_string(sub));
      }
    }
    if (!b.subdevices[sub].streaming) {
      throw core::ParamError(k + ".stream.enabled", "subdevice " + std::to_string(sub) +
                                                        " cannot run streaming acquisitions (no command support)");
    }
    core::require_range(k + ".stream.scan_period_s", p.stream.scan_period_s, 1e-6, 10.0);
    if (p.stream.max_stale_reads < 0) {
      throw core::ParamError(k + ".stream.max_stale_reads", "value " + std::to_string(p.stream.max_stale_reads) + " must be >= 0");
    }
  }
}

ComediDevice::ComediDevice(const ComediParams& p)
    : ComediDevice(std::make_unique<ComediBoard>(p.file, p.key + ".file", p.calibration_file), p) {}

ComediDevice::ComediDevice(std::unique_ptr<Board> board, const ComediParams& p, std::function<double()> now_s)
    : board_(std::move(board)), p_(p), now_s_(std::move(now_s)) {
  if (!board_) throw core::ParamError("board", "a board is required");
  validate(p_, board_->info());
  for (const ChannelParams& c : p_.inputs) {
    board_->prepare(c.subdevice, c.channel, c.range, c.reference);
    in_conv_.push_back(board_->converter(c.subdevice, c.channel, c.range));
  }
  for (const ChannelParams& c : p_.outputs) {
    board_->prepare(c.subdevice, c.channel, c.range, c.reference);
    out_conv_.push_back(board_->converter(c.subdevice, c.channel, c.range));
  }
  phys_.assign(p_.inputs.size(), 0.0);
  held_.assign(p_.inputs.size(), 0.0);
  if (p_.stream.enabled) {
    std::vector<ScanChannel> scan;
    for (const ChannelParams& c : p_.inputs) scan.push_back(ScanChannel{c.channel, c.range, c.reference});
    try {
      acq_ = std::make_unique<Acquisition>(*board_, p_.inputs[0].subdevice, scan, p_.stream.scan_period_s);
    } catch (const core::ParamError& e) {
      throw core::ParamError(p_.key + "." + e.key(), e.detail());
    }
  }
  if (!now_s_) {
    const auto t0 = std::chrono::steady_clock::now();
    now_s_ = [t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  }
  if (p_.velocity_filter_hz > 0.0) {
    for (const ChannelParams& c : p_.inputs) {
      if (c.signal != Signal::Position) continue;
      bool measured = false;
      for (const ChannelParams& v : p_.inputs) measured = measured || (v.signal == Signal::Velocity && v.axis == c.axis);
      if (!measured) estimate_axes_.push_back(static_cast<int>(c.axis));
    }
  }
}

ComediDevice::~ComediDevice() {
  acq_.reset();
  // Leave the outputs at a zero command rather than at the last one.
  for (std::size_t i = 0; i < p_.outputs.size(); ++i) {
    const ChannelParams& c = p_.outputs[i];
    (void)board_->write(c.subdevice, c.channel, c.range, c.reference, out_conv_[i].from_phys(c.offset));
  }
}

Status ComediDevice::fail(Status s, std::string what) {
  error_ = std::move(what);
  return s;
}

Status ComediDevice::read_single(std::vector<double>& phys) {
  for (std::size_t i = 0; i < p_.inputs.size(); ++i) {
    const ChannelParams& c = p_.inputs[i];
    std::uint32_t raw = 0;
    const IoResult r = board_->read(c.subdevice, c.channel, c.range, c.reference, raw);
    if (!r.ok) return fail(Status::CommError, p_.key + ".inputs[" + std::to_string(i) + "]: " + r.error);
    if (in_conv_[i].saturated(raw)) {
      ++saturated_reads_;
      return fail(Status::Fault, p_.key + ".inputs[" + std::to_string(i) + "]: reading at the end of its range " +
                                     to_string(in_conv_[i].range()) + " (saturated, raw " + std::to_string(raw) + ")");
    }
    phys[i] = in_conv_[i].to_phys(raw);
  }
  return Status::Ok;
}

Status ComediDevice::read_stream(std::vector<double>& phys) {
  scans_.clear();
  std::size_t n = 0;
  const IoResult r = acq_->read(scans_, n);
  if (!r.ok) return fail(Status::CommError, p_.key + ".stream: " + r.error);
  if (acq_->saturated_channel() >= 0) {
    ++saturated_reads_;
    const auto i = static_cast<std::size_t>(acq_->saturated_channel());
    return fail(Status::Fault, p_.key + ".inputs[" + std::to_string(i) + "]: reading at the end of its range " +
                                   to_string(in_conv_[i].range()) + " (saturated, stream)");
  }
  const std::size_t m = p_.inputs.size();
  if (n == 0) {
    if (!have_scan_) return fail(Status::NotReady, p_.key + ".stream: no scan acquired yet");
    if (++stale_reads_ > p_.stream.max_stale_reads) {
      return fail(Status::Timeout, p_.key + ".stream: no new scan for " + std::to_string(stale_reads_) + " reads");
    }
    phys = held_;
    return Status::Ok;
  }
  stale_reads_ = 0;
  have_scan_ = true;
  stream_scans_ += n;
  for (std::size_t c = 0; c < m; ++c) {
    if (p_.stream.reduce == StreamReduce::Latest) {
      phys[c] = scans_[(n - 1) * m + c];
    } else {
      double sum = 0.0;
      for (std::size_t s = 0; s < n; ++s) sum += scans_[s * m + c];
      phys[c] = sum / static_cast<double>(n);
    }
  }
  held_ = phys;
  return Status::Ok;
}

Status ComediDevice::read(core::Measurement& out) {
  const Status s = acq_ ? read_stream(phys_) : read_single(phys_);
  if (s != Status::Ok) return s;
  const double t_s = now_s_();
  out.t_s = t_s;
  for (std::size_t i = 0; i < p_.inputs.size(); ++i) {
    const ChannelParams& c = p_.inputs[i];
    const double v = c.scale * phys_[i] + c.offset;
    switch (c.signal) {
      case Signal::Position: out.position(c.axis) = v; break;
      case Signal::Velocity: out.velocity(c.axis) = v; break;
      case Signal::Force: out.force(c.axis) = v; break;
      case Signal::ForceAux: out.force_aux(c.axis) = v; break;
      case Signal::Effort:
      case Signal::PositionRef: break;  // not an input signal (validated)
    }
  }
  const double dt_s = t_s - prev_t_s_;
  const bool step = !have_prev_ || dt_s > 0.0;  // two reads at one instant: keep the estimate
  const double alpha = have_prev_ && dt_s > 0.0 ? 1.0 - std::exp(-2.0 * kPi * p_.velocity_filter_hz * dt_s) : 0.0;
  for (int a : estimate_axes_) {
    if (step) {
      if (have_prev_) velocity_est_(a) += alpha * ((out.position(a) - prev_position_(a)) / dt_s - velocity_est_(a));
      prev_position_(a) = out.position(a);
    }
    out.velocity(a) = velocity_est_(a);
  }
  if (step) {
    prev_t_s_ = t_s;
    have_prev_ = true;
  }
  return Status::Ok;
}

Status ComediDevice::write(const core::Command& cmd) {
  for (std::size_t i = 0; i < p_.outputs.size(); ++i) {
    const ChannelParams& c = p_.outputs[i];
    const double v = c.signal == Signal::Effort ? cmd.effort(c.axis) : cmd.position_ref(c.axis);
    if (!std::isfinite(v)) {
      return fail(Status::Fault, p_.key + ".outputs[" + std::to_string(i) + "]: non-finite " + to_string(c.signal) +
                                     " command; nothing written");
    }
  }
  for (std::size_t i = 0; i < p_.outputs.size(); ++i) {
    const ChannelParams& c = p_.outputs[i];
    const double v = c.signal == Signal::Effort ? cmd.effort(c.axis) : cmd.position_ref(c.axis);
    const double phys = c.scale * v + c.offset;
    if (!out_conv_[i].in_range(phys)) ++clamped_writes_;
    const IoResult r = board_->write(c.subdevice, c.channel, c.range, c.reference, out_conv_[i].from_phys(phys));
    if (!r.ok) return fail(Status::CommError, p_.key + ".outputs[" + std::to_string(i) + "]: " + r.error);
  }
  return Status::Ok;
}

}  // namespace teleop::hw::daq
