#pragma once
// The experiment file's `device: {kind: comedi, ...}` section -> hw::daq::ComediParams (the SCARA
// setup's factory builds an hw::ComediDevice from it: examples/scara_daq.yaml, docs/daq.md):
//
//   device:
//     kind: comedi
//     file: /dev/comedi0
//     calibration_file: ""            # optional; default: the board's own calibration if present
//     velocity_filter_hz: 10           # velocity estimate of position-only axes (0: none)
//     inputs:                          # -> Measurement fields
//       - {subdevice: 0, channel: 0, range: 0, reference: ground, signal: position, axis: 0, scale: 1, offset: 0}
//     outputs:                         # <- Command fields
//       - {subdevice: 1, channel: 0, range: 0, reference: ground, signal: effort, axis: 0, scale: 1, offset: 0}
//     stream: {enabled: false, scan_period_s: 0.0001, reduce: mean, max_stale_reads: 3}
//
// Every key is checked (ConfigError naming e.g. `slave.device.inputs[1].reference` and the allowed
// values; unknown keys rejected); checks that need the board happen in ComediDevice's constructor.
// Keys the caller reads itself (kind, plant, ...) are passed as `accepted`.
#include "teleop/core/config.hpp"
#include "teleop/hw/daq/comedi_device.hpp"

#include <string>
#include <vector>

namespace teleop::setup {

hw::daq::ComediParams parse_comedi_params(core::ConfigNode& device, int dof, const std::vector<std::string>& accepted = {"kind"});

}  // namespace teleop::setup
