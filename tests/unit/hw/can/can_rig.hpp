#pragma once
// Test rig: CanDevice and simulated drives on one in-process LoopbackBus, one fake clock. Each
// cycle: device read(), write(command), then the drives handle what arrived and answer, and the
// clock advances one period. No socket, no real time.
#include "teleop/hw/can/can_device.hpp"
#include "teleop/hw/can/sim_drive.hpp"

#include <memory>
#include <vector>

namespace teleop::test_support {

inline plant::ScaraParams drive_plant() {
  plant::ScaraParams p;
  p.motor.input_delay_s = 0.0;  // a drive's own PWM: no USB-6008 path in between
  p.motor.current_sensor_delay_s = 0.0;
  p.dac_bits = 0;
  p.substep_s = 5e-4;  // as teleop-candrive runs it
  return p;
}

struct CanRig {
  hw::can::LoopbackBus bus;
  std::int64_t now_ns = 1'000'000'000;
  std::int64_t period_ns = 1'000'000;
  std::unique_ptr<hw::can::Transport> drive_port;
  std::unique_ptr<hw::can::SimDriveBus> drives;
  std::unique_ptr<hw::can::CanDevice> dev;
  hw::Status last_read = hw::Status::NotReady, last_write = hw::Status::NotReady;
  core::Measurement m;
  std::vector<hw::can::Frame> out;
  std::vector<hw::can::Frame>* tap = nullptr;  ///< if set: every frame the drives receive

  static hw::can::CanDeviceParams two_joints(hw::can::DriveMode mode = hw::can::DriveMode::Csp) {
    hw::can::CanDeviceParams p;
    p.nodes = {{1, 0, 1000.0, 2.0}, {2, 1, 1000.0, 2.0}};
    p.mode = mode;
    p.sync_period_ms = 1.0;
    p.heartbeat_ms = 20;
    return p;
  }
  static std::vector<hw::can::SimDriveParams> two_drives() {
    hw::can::SimDriveParams a, b;
    a.node = 1;
    a.joint = 0;
    b.node = 2;
    b.joint = 1;
    a.counts_per_rad = b.counts_per_rad = 1000.0;
    a.rated_torque_Nm = b.rated_torque_Nm = 2.0;
    return {a, b};
  }

  explicit CanRig(const hw::can::CanDeviceParams& p = two_joints(),
                  std::vector<hw::can::SimDriveParams> d = two_drives()) {
    drive_port = bus.endpoint();
    if (!d.empty()) start_drives(std::move(d));
    dev = std::make_unique<hw::can::CanDevice>(p, bus.endpoint(), [this] { return now_ns; });
  }
  /// (Re)starts the drive process: a fresh SimDriveBus powered on now (boot-up messages).
  void start_drives(std::vector<hw::can::SimDriveParams> d) {
    drives = std::make_unique<hw::can::SimDriveBus>(std::move(d), drive_plant());
    drive_port = bus.endpoint();
    out.clear();
    drives->power_on(now_ns, out);
    flush_drives();
  }
  /// Restarts the drive process as teleop-candrive --state-file does: the drives and the arm
  /// come back with what `before` (SimDriveBus::snapshot() of the killed one) kept.
  void restart_drives(std::vector<hw::can::SimDriveParams> d, const hw::can::SimBusSnapshot& before) {
    drives = std::make_unique<hw::can::SimDriveBus>(std::move(d), drive_plant());
    drive_port = bus.endpoint();
    out.clear();
    drives->power_on(now_ns, before, out);
    flush_drives();
  }
  void kill_drives() {
    drives.reset();
    drive_port.reset();
  }
  void flush_drives() {
    for (const auto& f : out) drive_port->send(f);
    out.clear();
  }
  void pump_drives() {
    if (!drives) return;
    hw::can::Frame f;
    while (drive_port->receive(f) == hw::can::IoStatus::Ok) {
      if (tap) tap->push_back(f);
      drives->on_frame(f, now_ns, out);
    }
    drives->poll(now_ns, out);
    flush_drives();
  }
  void cycle(const core::Command& c = {}) {
    last_read = dev->read(m);
    last_write = dev->write(c);
    pump_drives();
    now_ns += period_ns;
  }
  /// Runs until `pred` holds (true) or `max_cycles` passed (false).
  template <class P>
  bool run_until(P pred, int max_cycles, const core::Command& c = {}) {
    for (int i = 0; i < max_cycles; ++i) {
      cycle(c);
      if (pred()) return true;
    }
    return false;
  }
  bool run_until_ok(int max_cycles = 2000) {
    return run_until([this] { return last_read == hw::Status::Ok; }, max_cycles);
  }
};

}  // namespace teleop::test_support
