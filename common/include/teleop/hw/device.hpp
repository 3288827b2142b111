#pragma once
// Hardware behind read()/write() returning a status, never throwing in the loop (ros2_control).
#include "teleop/core/types.hpp"
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace teleop::hw {

enum class Status { Ok, Timeout, CommError, Fault, NotReady };

constexpr std::string_view to_string(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::Timeout: return "timeout";
    case Status::CommError: return "comm_error";
    case Status::Fault: return "fault";
    case Status::NotReady: return "not_ready";
  }
  return "?";
}

class Device {
 public:
  virtual ~Device() = default;
  virtual Status read(core::Measurement& out) = 0;
  virtual Status write(const core::Command& cmd) = 0;
  /// Simulated devices advance their plant here; real hardware ignores it (time passes by itself).
  virtual void advance(double /*dt_s*/) {}
  virtual int dof() const = 0;
  /// Why the device last reported a non-Ok status, in words ("heartbeat lost node 2 ...");
  /// empty when it has nothing to say. Read by the node when a status is not Ok.
  virtual std::string fault_cause() const { return {}; }
  /// Named counters for the run's summary (<role>.json "device_counters"): frames, lost PDOs,
  /// fault resets ...; empty for a device that keeps none (the simulated ones). Not in the loop.
  virtual std::vector<std::pair<std::string, std::uint64_t>> summary_counters() const { return {}; }
};

}  // namespace teleop::hw
