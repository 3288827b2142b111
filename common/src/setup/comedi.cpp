#include "teleop/setup/comedi.hpp"

namespace teleop::setup {

using hw::daq::ChannelParams;
using hw::daq::ComediParams;
using hw::daq::Reference;
using hw::daq::Signal;
using hw::daq::StreamReduce;

namespace {
Reference parse_reference(core::ConfigNode& n) {
  const std::string r = n.get_enum("reference", "ground", {"ground", "common", "diff", "other"});
  if (r == "common") return Reference::Common;
  if (r == "diff") return Reference::Diff;
  if (r == "other") return Reference::Other;
  return Reference::Ground;
}

Signal parse_signal(core::ConfigNode& n, bool input) {
  const std::string s = input ? n.get_enum("signal", "position", {"position", "velocity", "force", "force_aux"})
                              : n.get_enum("signal", "effort", {"effort", "position_ref"});
  if (s == "velocity") return Signal::Velocity;
  if (s == "force") return Signal::Force;
  if (s == "force_aux") return Signal::ForceAux;
  if (s == "effort") return Signal::Effort;
  if (s == "position_ref") return Signal::PositionRef;
  return Signal::Position;
}

std::vector<ChannelParams> parse_channels(core::ConfigNode& device, const std::string& key, bool input, int dof) {
  std::vector<ChannelParams> out;
  const auto list = device.get_node(key);
  if (!list || list->IsNull()) return out;
  if (!list->IsSequence()) {
    throw core::ConfigError(device.key_path(key) + ": expected a list of channels ({subdevice, channel, range, ...})");
  }
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string path = device.key_path(key) + "[" + std::to_string(i) + "]";
    const YAML::Node item = (*list)[i];
    if (!item.IsMap()) throw core::ConfigError(path + ": expected a map {subdevice, channel, range, ...}");
    core::ConfigNode n(item, path);
    ChannelParams c;
    c.subdevice = static_cast<unsigned>(n.get_int("subdevice", input ? 0 : 1, 0, 255));
    c.channel = static_cast<unsigned>(n.get_int("channel", 0, 0, 65535));
    c.range = static_cast<unsigned>(n.get_int("range", 0, 0, 255));
    c.reference = parse_reference(n);
    c.signal = parse_signal(n, input);
    c.axis = static_cast<unsigned>(n.get_int("axis", 0, 0, dof - 1));
    c.scale = n.get_double("scale", 1.0, -1e9, 1e9);
    c.offset = n.get_double("offset", 0.0, -1e9, 1e9);
    n.finish();
    out.push_back(c);
  }
  return out;
}
}  // namespace

ComediParams parse_comedi_params(core::ConfigNode& device, int dof, const std::vector<std::string>& accepted) {
  for (const std::string& k : accepted) device.accept(k);
  ComediParams p;
  p.key = device.path();
  p.dof = dof;
  p.file = device.get_string("file", "/dev/comedi0");
  p.calibration_file = device.get_string("calibration_file", "");
  p.velocity_filter_hz = device.get_double("velocity_filter_hz", p.velocity_filter_hz, 0.0, 1e5);
  p.inputs = parse_channels(device, "inputs", true, dof);
  p.outputs = parse_channels(device, "outputs", false, dof);
  core::ConfigNode s = device.child("stream");
  p.stream.enabled = s.get_bool("enabled", false);
  p.stream.scan_period_s = s.get_double_gt("scan_period_s", 1e-4, 0.0, 10.0);
  p.stream.reduce = s.get_enum("reduce", "mean", {"mean", "latest"}) == "latest" ? StreamReduce::Latest : StreamReduce::Mean;
  p.stream.max_stale_reads = static_cast<int>(s.get_int("max_stale_reads", 3, 0, 1000000));
  s.finish();
  device.finish();
  if (p.inputs.empty() && p.outputs.empty()) {
    throw core::ConfigError(device.key_path("inputs") + ": a comedi device needs at least one input or output channel");
  }
  return p;
}

}  // namespace teleop::setup
