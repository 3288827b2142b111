#pragma once
// The typed sections of an experiment file: a node's device, its world (the master's operator, the
// slave's environment), its safety settings, and the scheme. setup/parse.hpp fills them from the
// YAML once, with every key range-checked there; the factories (setup/factory.hpp, mms.hpp,
// piezo.hpp) only build objects from them. Most fields are the parameter structs of the objects
// they configure; seeds, rates and what the factory derives from the built plant are set there.
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "teleop/control/cantilever_hinf.hpp"
#include "teleop/control/cascade_p.hpp"
#include "teleop/control/parallel_stage_slave.hpp"
#include "teleop/control/passivity.hpp"
#include "teleop/control/pid_coupling.hpp"
#include "teleop/control/tdpa.hpp"
#include "teleop/control/wave.hpp"
#include "teleop/core/types.hpp"
#include "teleop/hw/can/can_device.hpp"
#include "teleop/hw/daq/comedi_device.hpp"
#include "teleop/plant/cantilever.hpp"
#include "teleop/plant/contact.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/hall_sensor.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/parallel_stage.hpp"
#include "teleop/plant/phantom.hpp"
#include "teleop/plant/scara.hpp"

namespace teleop::setup {

/// `device.kind`: a plant model, a DAQ card (comedi) or CANopen drives (can).
enum class DeviceKind { Sim, Comedi, Can };
/// `device.plant`: the arm (a model for kind sim; what the drives or the card move otherwise).
enum class PlantKind { Scara, Phantom, Mms, Cantilever, ParallelStage };
/// The pair of plants of a run, named by its slave: scara/scara, phantom/mms, phantom/cantilever,
/// phantom/parallel_stage.
enum class SetupKind { Scara, Mms, Cantilever, ParallelStage };
std::string_view to_string(DeviceKind k) noexcept;
std::string_view to_string(PlantKind k) noexcept;

/// slave.device for plant mms: the plant's parameters (seeds set by the factory) and its
/// sensor faults.
struct MmsModel {
  plant::MmsParams params;
  std::vector<plant::FaultSpec> primary_faults, secondary_faults;
};
/// slave.device for plant cantilever: the plant (rate from slave.rate_hz; seeds and the Hall
/// estimator set by the factory, which calibrates at start-up with `calibration`).
struct CantileverModel {
  plant::CantileverParams params;
  plant::CalibrationPattern calibration;
};
/// A simulated device: one plant model (seeds, and the stage's rate, set by the factory).
/// monostate: not parsed (a default-constructed config; it also keeps GCC 12 from a false
/// -Wdangling-pointer on ScaraParams' default member initialisers in every ExperimentConfig{}).
struct SimDevice {
  std::variant<std::monostate, plant::ScaraParams, plant::PhantomParams, MmsModel, CantileverModel,
               plant::ParallelStageParams>
      model;
};

struct DeviceConfig {
  PlantKind plant = PlantKind::Scara;
  std::variant<SimDevice, hw::daq::ComediParams, hw::can::CanDeviceParams> device;  ///< by DeviceKind
  DeviceKind kind() const noexcept { return static_cast<DeviceKind>(device.index()); }
};

/// slave.environment. kind free keeps the contact keys of the MMS setup (read and checked; no
/// object): `--set slave.environment.kind=free` on the contact example.
enum class EnvironmentKind { Free, Wall, Contact };
struct EnvironmentConfig {
  EnvironmentKind kind = EnvironmentKind::Free;
  /// none (free, or no simulated world); scara: a wall or a stiff contact; mms: a contact surface.
  std::variant<std::monostate, plant::SpringDamperWallParams, plant::StiffContactParams, plant::ContactParams> params;
};

/// <role>.safety: the user's values, checked; absent ones take the plant's defaults in
/// node_params() (setup/factory.cpp). Per-axis keys are already broadcast to three axes.
struct SafetyConfig {
  bool use_dds_deadline = true;  ///< default: true without an emulator, false behind one
  std::optional<core::Vec3> effort_limit, velocity_limit, align_speed, align_tolerance, hold_kp, hold_kd,
      hold_effort_limit;
  core::Vec3 workspace_min = core::Vec3::Constant(-1e300), workspace_max = core::Vec3::Constant(1e300);
  std::optional<double> max_abs_remote_position;
};

/// scheme.kind, over all setups (each setup allows its own subset).
enum class SchemeKind { PidCoupling, PositionForward, Wave, Tdpa, Passivity, Hinf, LocalPosition };
std::string_view to_string(SchemeKind k) noexcept;

/// SCARA pid_coupling: `feedforward` asks for the slave arm's inertia feed-forward (built by the
/// factory from the arm's model; the accel filter is params.feedforward.accel_filter_hz).
struct ScaraPidScheme {
  control::PidCouplingParams params;
  bool feedforward = false;
};
/// The PHANToM/MMS schemes: one struct per side (the slaves' models set by the factory).
struct MmsPassivityScheme {
  control::PassivityMasterParams master;
  control::PassivitySlaveParams slave;
};
struct MmsWaveScheme {
  control::WaveParams master;
  control::MmsWaveSlaveParams slave;
};
struct MmsTdpaScheme {
  control::TdpaParams master;
  control::MmsTdpaSlaveParams slave;
};
/// The cantilever's H∞ design (model and rate from slave.device / slave.rate_hz) and where its
/// synthesis is cached (scheme.design_cache; absent = the user's cache directory).
struct HinfScheme {
  control::CantileverHinfParams params;
  std::optional<std::string> design_cache;
};

struct SchemeConfig {
  SchemeKind kind = SchemeKind::PidCoupling;
  /// scara: ScaraPidScheme, CascadePParams (position_forward; follow_remote set by the factory),
  /// WaveParams, TdpaParams (torque_per_effort set by the factory); mms: the three Mms*Scheme;
  /// cantilever: HinfScheme; parallel_stage: ParallelStageSlaveParams (stage set by the factory).
  std::variant<ScaraPidScheme, control::CascadePParams, control::WaveParams, control::TdpaParams, MmsPassivityScheme,
               MmsWaveScheme, MmsTdpaScheme, HinfScheme, control::ParallelStageSlaveParams>
      params;
};

}  // namespace teleop::setup
