#pragma once
// Simulated device and test doubles (docs/architecture.md "Devices": sim wraps a plant — the default
// everywhere; "mock and fault-injecting doubles for tests (as ros2_control does)").
//
// SimDevice owns a Plant and the Environment it touches. Per cycle the node calls read(), runs
// its controller, write()s, then advance(dt):
//   write(): stores the command (effort clamped per axis to ±effort_limit if given; a non-finite
//            effort is refused with Status::Fault and the previous command is kept);
//   advance(dt): τ_ext = env.effort(t, true position, true velocity) — evaluated at the TRUE state,
//            held over dt — then plant.step(command, τ_ext, dt), t += dt;
//   read(): plant.measure() with force = the external effort applied in the last advance (what a
//            force/torque sensor at the hand or tool would see, noise-free).
// Nothing here throws in the loop.
#include "teleop/hw/device.hpp"
#include "teleop/plant/plant.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace teleop::hw {

struct SimDeviceParams {
  core::Vec3 effort_limit = core::Vec3::Zero();  ///< |effort| clamp per axis; 0 = no clamp
  /// Keep the plant's own force reading (a modelled sensor: MMS strain gauge) instead of the ideal
  /// external effort.
  bool force_from_plant = false;
};

class SimDevice : public Device {
 public:
  /// Throws core::ParamError("plant"/"environment") on null, ("effort_limit[i]") if negative.
  SimDevice(std::unique_ptr<plant::Plant> plant, std::unique_ptr<plant::Environment> environment,
            const SimDeviceParams& p = {});
  Status read(core::Measurement& out) override;
  Status write(const core::Command& cmd) override;
  void advance(double dt_s) override;
  int dof() const override { return plant_->dof(); }

  plant::Plant& plant() { return *plant_; }
  const plant::Plant& plant() const { return *plant_; }
  plant::Environment& environment() { return *env_; }
  const core::Command& command() const { return cmd_; }
  const core::Vec3& external_effort() const { return ext_; }
  double time_s() const { return t_s_; }

 private:
  std::unique_ptr<plant::Plant> plant_;
  std::unique_ptr<plant::Environment> env_;
  SimDeviceParams p_;
  core::Command cmd_;
  core::Vec3 ext_ = core::Vec3::Zero();
  double t_s_ = 0.0;
};

/// Scripted measurements; records every command. read() number k (0-based) returns
/// script[min(k, size−1)] (or the generator's value) and status_script[k] if given (Ok beyond).
class MockDevice : public Device {
 public:
  explicit MockDevice(std::vector<core::Measurement> script, int dof = 3);
  explicit MockDevice(std::function<core::Measurement(std::int64_t cycle)> generator, int dof = 3);
  Status read(core::Measurement& out) override;
  Status write(const core::Command& cmd) override;
  void advance(double dt_s) override { advanced_s_ += dt_s; }
  int dof() const override { return dof_; }

  void set_status_script(std::vector<Status> s) { status_script_ = std::move(s); }
  void set_write_status(Status s) { write_status_ = s; }
  const std::vector<core::Command>& commands() const { return commands_; }
  std::int64_t reads() const { return reads_; }
  double advanced_s() const { return advanced_s_; }

 private:
  std::vector<core::Measurement> script_;
  std::function<core::Measurement(std::int64_t)> gen_;
  std::vector<Status> status_script_;
  Status write_status_ = Status::Ok;
  std::vector<core::Command> commands_;
  std::int64_t reads_ = 0;
  double advanced_s_ = 0.0;
  int dof_;
};

enum class FaultKind {
  Timeout,    ///< read() returns Status::Timeout, `out` untouched
  CommError,  ///< read() returns Status::CommError, `out` untouched
  NaN,        ///< read() returns Ok with NaN position and velocity (a garbage frame)
  WriteFault  ///< write() returns Status::CommError and the command is NOT forwarded
};

struct Fault {
  std::int64_t first_cycle = 0;  ///< cycle = index of the read() (and of the write() after it)
  std::int64_t cycles = 1;       ///< how many consecutive cycles
  FaultKind kind = FaultKind::Timeout;
};

/// Decorator injecting faults into another device at given cycles. A cycle starts at read();
/// write() belongs to the cycle of the last read(). Outside faults it forwards unchanged.
class FaultyDevice : public Device {
 public:
  /// Throws core::ParamError("inner") on null, ("faults[i]") on negative cycles.
  FaultyDevice(std::unique_ptr<Device> inner, std::vector<Fault> faults);
  Status read(core::Measurement& out) override;
  Status write(const core::Command& cmd) override;
  void advance(double dt_s) override { inner_->advance(dt_s); }
  int dof() const override { return inner_->dof(); }
  Device& inner() { return *inner_; }
  std::int64_t cycle() const { return cycle_; }
  std::int64_t injected() const { return injected_; }
  /// "injected timeout (cycle 150)" after an injected status, else the inner device's cause.
  std::string fault_cause() const override { return cause_.empty() ? inner_->fault_cause() : cause_; }

 private:
  bool active(FaultKind k, std::int64_t cycle) const;
  std::unique_ptr<Device> inner_;
  std::vector<Fault> faults_;
  std::int64_t cycle_ = -1;  // index of the last read()
  std::int64_t injected_ = 0;
  std::string cause_;
};

}  // namespace teleop::hw
