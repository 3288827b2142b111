#include "teleop/hw/daq/comedi_board.hpp"

#include "teleop/core/error.hpp"

#include <comedilib.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace teleop::hw::daq {

namespace {
unsigned aref_of(Reference r) {
  switch (r) {
    case Reference::Ground: return AREF_GROUND;
    case Reference::Common: return AREF_COMMON;
    case Reference::Diff: return AREF_DIFF;
    case Reference::Other: return AREF_OTHER;
  }
  return AREF_GROUND;
}
std::string comedi_error() { return comedi_strerror(comedi_errno()); }
Polynomial from_comedi(const comedi_polynomial_t& c) {
  Polynomial p;
  for (std::size_t k = 0; k < p.coefficients.size(); ++k) p.coefficients[k] = c.coefficients[k];
  p.expansion_origin = c.expansion_origin;
  p.order = c.order;
  return p;
}
}  // namespace

struct ComediBoard::Impl {
  comedi_t* dev = nullptr;
  comedi_calibration_t* calibration = nullptr;
  int fd = -1;
  int stream_subdevice = -1;
  std::size_t sample_bytes = 2;
  std::vector<unsigned> chanlist;
  std::vector<unsigned char> partial;  // bytes of an incomplete sample
  std::vector<unsigned char> buf = std::vector<unsigned char>(1 << 16);
  ~Impl() {
    if (calibration) comedi_cleanup_calibration(calibration);
    if (dev) comedi_close(dev);
  }
};

std::vector<std::string> comedi_files_present() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("comedi", 0) == 0 && name.find('_') == std::string::npos) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

std::vector<ChannelInfo> query_channels(comedi_t* dev, unsigned su) {
  std::vector<ChannelInfo> out;
  const int n_chan = std::max(0, comedi_get_n_channels(dev, su));
  for (int c = 0; c < n_chan; ++c) {
    const auto cu = static_cast<unsigned>(c);
    ChannelInfo ch;
    ch.maxdata = comedi_get_maxdata(dev, su, cu);
    const int n_range = std::max(0, comedi_get_n_ranges(dev, su, cu));
    for (int r = 0; r < n_range; ++r) {
      const comedi_range* cr = comedi_get_range(dev, su, cu, static_cast<unsigned>(r));
      if (!cr) continue;
      ch.ranges.push_back(Range{cr->min, cr->max,
                                cr->unit == UNIT_volt ? Unit::Volt : cr->unit == UNIT_mA ? Unit::MilliAmpere
                                                                                       : Unit::None});
    }
    out.push_back(std::move(ch));
  }
  return out;
}

SubdeviceInfo query_subdevice(comedi_t* dev, unsigned su) {
  SubdeviceInfo sd;
  const int type = comedi_get_subdevice_type(dev, su);
  sd.type = type == COMEDI_SUBD_AI ? SubdeviceType::AnalogInput
            : type == COMEDI_SUBD_AO ? SubdeviceType::AnalogOutput
            : type == COMEDI_SUBD_UNUSED ? SubdeviceType::Unused : SubdeviceType::Other;
  const int flags = comedi_get_subdevice_flags(dev, su);
  if (flags >= 0) {
    const auto f = static_cast<unsigned>(flags);
    if (f & SDF_GROUND) sd.references.push_back(Reference::Ground);
    if (f & SDF_COMMON) sd.references.push_back(Reference::Common);
    if (f & SDF_DIFF) sd.references.push_back(Reference::Diff);
    if (f & SDF_OTHER) sd.references.push_back(Reference::Other);
    sd.streaming = (sd.type == SubdeviceType::AnalogInput && (f & SDF_CMD_READ)) ||
                   (sd.type == SubdeviceType::AnalogOutput && (f & SDF_CMD_WRITE));
    sd.soft_calibrated = (f & SDF_SOFT_CALIBRATED) != 0;
  }
  if (sd.type == SubdeviceType::AnalogInput || sd.type == SubdeviceType::AnalogOutput) sd.channels = query_channels(dev, su);
  return sd;
}

// The calibration file to parse: an explicit one must exist; the board's default path is used
// only when it exists; "" = none.
std::string calibration_path(comedi_t* dev, const std::string& calibration_file, const std::string& cal_key) {
  std::string cal = calibration_file;
  if (cal.empty()) {
    if (char* def = comedi_get_default_calibration_path(dev)) {
      if (std::filesystem::exists(def)) cal = def;
      std::free(def);
    }
  } else if (!std::filesystem::exists(cal)) {
    throw core::ParamError(cal_key, "'" + cal + "' does not exist");
  }
  return cal;
}

}  // namespace

ComediBoard::ComediBoard(const std::string& file, const std::string& key, const std::string& calibration_file)
    : impl_(std::make_unique<Impl>()) {
  struct stat st{};
  if (::stat(file.c_str(), &st) != 0) {
    std::string present;
    for (const std::string& f : comedi_files_present()) present += (present.empty() ? "" : ", ") + f;
    throw core::ParamError(key, "'" + file + "' does not exist (Comedi devices present: " +
                                    (present.empty() ? "none — is a Comedi driver loaded?" : present) + ")");
  }
  impl_->dev = comedi_open(file.c_str());
  if (!impl_->dev) throw core::ParamError(key, "'" + file + "' is not a usable Comedi device: " + comedi_error());
  info_.file = file;
  info_.driver = comedi_get_driver_name(impl_->dev);
  info_.board = comedi_get_board_name(impl_->dev);
  const int n_sub = comedi_get_n_subdevices(impl_->dev);
  for (int s = 0; s < n_sub; ++s) info_.subdevices.push_back(query_subdevice(impl_->dev, static_cast<unsigned>(s)));
  // "device.file" -> "device.calibration_file"
  const std::string cal_key = key.size() >= 4 && key.compare(key.size() - 4, 4, "file") == 0
                                  ? key.substr(0, key.size() - 4) + "calibration_file"
                                  : "calibration_file";
  const std::string cal = calibration_path(impl_->dev, calibration_file, cal_key);
  if (!cal.empty()) {
    impl_->calibration = comedi_parse_calibration_file(cal.c_str());
    if (!impl_->calibration) throw core::ParamError(cal_key, "'" + cal + "' cannot be parsed: " + comedi_error());
    calibration_file_ = cal;
  }
}

ComediBoard::~ComediBoard() { stop_stream(); }

Converter ComediBoard::converter(unsigned subdevice, unsigned channel, unsigned range) const {
  const ChannelInfo& ch = info_.subdevices.at(subdevice).channels.at(channel);
  const Range& r = ch.ranges.at(range);
  if (impl_->calibration) {
    comedi_polynomial_t to{}, from{};
    int a = -1, b = -1;
    if (info_.subdevices[subdevice].soft_calibrated) {
      a = comedi_get_softcal_converter(subdevice, channel, range, COMEDI_TO_PHYSICAL, impl_->calibration, &to);
      b = comedi_get_softcal_converter(subdevice, channel, range, COMEDI_FROM_PHYSICAL, impl_->calibration, &from);
    } else {
      a = comedi_get_hardcal_converter(impl_->dev, subdevice, channel, range, COMEDI_TO_PHYSICAL, &to);
      b = comedi_get_hardcal_converter(impl_->dev, subdevice, channel, range, COMEDI_FROM_PHYSICAL, &from);
    }
    if (a == 0 && b == 0) return Converter(r, ch.maxdata, from_comedi(to), from_comedi(from));
  }
  return Converter(r, ch.maxdata);
}

void ComediBoard::prepare(unsigned subdevice, unsigned channel, unsigned range, Reference ref) {
  if (impl_->calibration && !info_.subdevices.at(subdevice).soft_calibrated) {
    // A calibration file without an entry for this setting leaves the board as it is: not an error.
    (void)comedi_apply_parsed_calibration(impl_->dev, subdevice, channel, range, aref_of(ref), impl_->calibration);
  }
}

IoResult ComediBoard::read(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t& raw) {
  lsampl_t v = 0;
  if (comedi_data_read(impl_->dev, subdevice, channel, range, aref_of(ref), &v) < 0) {
    return IoResult::fail("comedi_data_read: " + comedi_error());
  }
  raw = v;
  return {};
}

IoResult ComediBoard::write(unsigned subdevice, unsigned channel, unsigned range, Reference ref, std::uint32_t raw) {
  if (comedi_data_write(impl_->dev, subdevice, channel, range, aref_of(ref), raw) < 0) {
    return IoResult::fail("comedi_data_write: " + comedi_error());
  }
  return {};
}

std::uint64_t ComediBoard::start_stream(unsigned subdevice, const std::vector<ScanChannel>& scan,
                                        std::uint64_t scan_period_ns) {
  stop_stream();
  if (scan.empty()) throw core::ParamError("stream", "empty scan");
  const std::string where = "subdevice " + std::to_string(subdevice);
  if (scan_period_ns == 0 || scan_period_ns > 0xffffffffULL) {
    throw core::ParamError("stream.scan_period_s", "scan period must be 1 ns .. 4.29 s");
  }
  impl_->chanlist.clear();
  for (const ScanChannel& c : scan) impl_->chanlist.push_back(CR_PACK(c.channel, c.range, aref_of(c.reference)));
  comedi_cmd cmd{};
  if (comedi_get_cmd_generic_timed(impl_->dev, subdevice, &cmd, static_cast<unsigned>(scan.size()),
                                   static_cast<unsigned>(scan_period_ns)) < 0) {
    throw core::ParamError("stream", where + " cannot run a timed acquisition: " + comedi_error());
  }
  cmd.chanlist = impl_->chanlist.data();
  cmd.chanlist_len = static_cast<unsigned>(impl_->chanlist.size());
  cmd.scan_end_arg = cmd.chanlist_len;
  cmd.stop_src = TRIG_NONE;
  cmd.stop_arg = 0;
  // comedi_command_test adjusts arguments (returns 3/4 after a fix); 1/2 mean unsupported sources.
  int rc = 0;
  for (int i = 0; i < 3; ++i) {
    rc = comedi_command_test(impl_->dev, &cmd);
    if (rc <= 0 || rc == 1 || rc == 2) break;
  }
  if (rc != 0) {
    throw core::ParamError("stream", where + " refused the acquisition command (comedi_command_test returned " +
                                         std::to_string(rc) + (rc < 0 ? ": " + comedi_error() : "") + ")");
  }
  const int flags = comedi_get_subdevice_flags(impl_->dev, subdevice);
  impl_->sample_bytes = (flags >= 0 && (static_cast<unsigned>(flags) & SDF_LSAMPL)) ? sizeof(lsampl_t) : sizeof(sampl_t);
  impl_->fd = comedi_fileno(impl_->dev);
  const int fl = ::fcntl(impl_->fd, F_GETFL);
  if (fl < 0 || ::fcntl(impl_->fd, F_SETFL, fl | O_NONBLOCK) < 0) {
    throw core::ParamError("stream", std::string("cannot make the device non-blocking: ") + std::strerror(errno));
  }
  if (comedi_command(impl_->dev, &cmd) < 0) {
    throw core::ParamError("stream", where + ": comedi_command failed: " + comedi_error());
  }
  impl_->stream_subdevice = static_cast<int>(subdevice);
  impl_->partial.clear();
  const std::uint64_t period = cmd.scan_begin_src == TRIG_TIMER
                                   ? cmd.scan_begin_arg
                                   : static_cast<std::uint64_t>(cmd.convert_arg) * cmd.chanlist_len;
  return period;
}

IoResult ComediBoard::read_stream(std::vector<std::uint32_t>& samples) {
  if (impl_->stream_subdevice < 0) return IoResult::fail("no acquisition running");
  const std::size_t sb = impl_->sample_bytes;
  // Bounded: at most 64 buffers (4 MiB) per call, more than the driver's default buffer holds.
  for (int i = 0; i < 64; ++i) {
    const ssize_t n = ::read(impl_->fd, impl_->buf.data(), impl_->buf.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return {};
      if (errno == EPIPE) return IoResult::fail("acquisition buffer overflow (read too slowly; EPIPE)");
      return IoResult::fail(std::string("read: ") + std::strerror(errno));
    }
    if (n == 0) return IoResult::fail("acquisition ended (end of file)");
    impl_->partial.insert(impl_->partial.end(), impl_->buf.begin(), impl_->buf.begin() + n);
    const std::size_t whole = impl_->partial.size() / sb;
    for (std::size_t k = 0; k < whole; ++k) {
      const unsigned char* p = impl_->partial.data() + k * sb;
      if (sb == sizeof(lsampl_t)) {
        lsampl_t v;
        std::memcpy(&v, p, sizeof v);
        samples.push_back(v);
      } else {
        sampl_t v;
        std::memcpy(&v, p, sizeof v);
        samples.push_back(v);
      }
    }
    impl_->partial.erase(impl_->partial.begin(), impl_->partial.begin() + static_cast<std::ptrdiff_t>(whole * sb));
    if (static_cast<std::size_t>(n) < impl_->buf.size()) return {};
  }
  return {};
}

void ComediBoard::stop_stream() {
  if (impl_ && impl_->stream_subdevice >= 0) {
    comedi_cancel(impl_->dev, static_cast<unsigned>(impl_->stream_subdevice));
    impl_->stream_subdevice = -1;
  }
}

}  // namespace teleop::hw::daq
