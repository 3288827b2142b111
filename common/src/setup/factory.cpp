#include "teleop/setup/factory.hpp"

#include <cmath>

#include "teleop/control/cascade_p.hpp"
#include "teleop/control/pid_coupling.hpp"
#include "teleop/control/tdpa.hpp"
#include "teleop/control/wave.hpp"
#include "teleop/control/zero_controller.hpp"
#include "teleop/hw/daq/comedi_device.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/parallel_stage.hpp"
#include "teleop/plant/scara.hpp"
#include "teleop/setup/can.hpp"
#include "teleop/setup/mms.hpp"
#include "teleop/setup/piezo.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::Vec3;

// ---- operator (master) and environment (slave) ----------------------------------------------

std::unique_ptr<plant::OperatorHand> make_operator(const NodeSettings& ns) {
  return core::with_prefix("master.operator", [&] { return std::make_unique<plant::OperatorHand>(*ns.operator_hand); });
}

std::unique_ptr<plant::Environment> make_environment(const EnvironmentConfig& env) {
  if (const auto* w = std::get_if<plant::SpringDamperWallParams>(&env.params)) {
    return core::with_prefix("slave.environment", [&] { return std::make_unique<plant::SpringDamperWall>(*w); });
  }
  if (const auto* c = std::get_if<plant::StiffContactParams>(&env.params)) {
    return core::with_prefix("slave.environment", [&] { return std::make_unique<plant::StiffContact>(*c); });
  }
  return std::make_unique<plant::FreeSpace>();
}

// ---- SCARA ----------------------------------------------------------------------------------

// torque_per_effort: N*m per V of the drive's torque-source part (Kt/Ra), for energies in joules.
std::unique_ptr<control::Controller> make_scara_controller(node::Role role, const SchemeConfig& sc, double torque_per_effort,
                                                          const plant::ScaraParams& arm) {
  const bool slave = role == node::Role::Slave;
  if (const auto* w = std::get_if<control::WaveParams>(&sc.params)) {
    control::WaveParams p = *w;
    p.torque_per_effort = torque_per_effort;
    if (!slave) return core::with_prefix("scheme", [&] { return std::make_unique<control::WaveMaster>(p); });
    return core::with_prefix("scheme", [&] { return std::make_unique<control::WaveSlave>(p); });
  }
  if (const auto* t = std::get_if<control::TdpaParams>(&sc.params)) {
    control::TdpaParams p = *t;
    p.torque_per_effort = torque_per_effort;
    const auto r = slave ? control::TdpaRole::Slave : control::TdpaRole::Master;
    return core::with_prefix("scheme", [&] { return std::make_unique<control::TdpaController>(r, p); });
  }
  if (const auto* pid = std::get_if<ScaraPidScheme>(&sc.params)) {
    control::PidCouplingParams p = pid->params;
    // Slave inertia feed-forward of the received master acceleration (docs/scara.md §6): the slave
    // arm's own model, inertia only; the master never gets it (it would lose its inertia under the hand).
    if (pid->feedforward && slave) {
      const double accel_filter_hz = p.feedforward.accel_filter_hz;
      p.feedforward = control::scara_feedforward(arm);
      p.feedforward.damping_V_s_per_rad = {0.0, 0.0};
      p.feedforward.accel_filter_hz = accel_filter_hz;
    }
    return core::with_prefix("scheme", [&] { return std::make_unique<control::PidCoupling>(p); });
  }
  // position_forward, the unilateral baseline: the slave's cascade P loop follows the received
  // master position; the master renders nothing.
  control::CascadePParams p = std::get<control::CascadePParams>(sc.params);
  p.follow_remote = slave;
  if (!slave) return std::make_unique<control::ZeroController>();
  return core::with_prefix("scheme", [&] { return std::make_unique<control::CascadeP>(p); });
}

// The scara's motor torque per volt (Kt/Ra), as in the model the gains were tuned on.
double scara_torque_per_V(const plant::ScaraParams& arm) {
  return arm.motor.torque_constant_Nm_per_A / arm.motor.resistance_ohm;
}

NodeParts build_scara_parts(node::Role role, const ExperimentConfig& cfg, std::uint64_t seed) {
  const bool master = role == node::Role::Master;
  const NodeSettings& ns = master ? cfg.master : cfg.slave;
  const std::string dpath = std::string(to_string(role)) + ".device";
  NodeParts parts;
  if (const auto* cp = std::get_if<hw::daq::ComediParams>(&ns.device.device)) {
    // The arm itself through a DAQ card (pots on analog inputs, motor amplifiers on outputs): no
    // plant model and no simulated operator or environment; the real hand and world act on it.
    try {
      parts.device = std::make_unique<hw::ComediDevice>(*cp);
    } catch (const core::ParamError& e) {
      throw ConfigError(e.key(), e.what());  // the key is already the full path (slave.device.inputs[1].channel)
    }
    const plant::ScaraParams arm;
    parts.controller = make_scara_controller(role, cfg.scheme, scara_torque_per_V(arm), arm);
    return parts;
  }
  if (const auto* cp = std::get_if<hw::can::CanDeviceParams>(&ns.device.device)) {
    // The arm is real (or teleop-candrive's model) behind CANopen drives; the scheme is the
    // scara's, commanding motor volts.
    const plant::ScaraParams arm;
    if (master) {
      auto hand = make_operator(ns);
      const plant::ReferenceTrajectory ref = hand->reference();
      parts.reference = [ref](double t) { return ref.sample(t).position; };
    }
    parts.device = make_can_device(*cp, dpath);
    parts.controller = make_scara_controller(role, cfg.scheme, scara_torque_per_V(arm), arm);
    return parts;
  }
  plant::ScaraParams sp = std::get<plant::ScaraParams>(std::get<SimDevice>(ns.device.device).model);
  sp.seed = seed;
  auto plant = core::with_prefix(dpath, [&] { return std::make_unique<plant::ScaraPlant>(sp); });
  const plant::ScaraParams arm = plant->params();  // the plant moves into the device below
  std::unique_ptr<plant::Environment> world;
  if (master) {
    auto hand = make_operator(ns);
    const plant::ReferenceTrajectory ref = hand->reference();
    parts.reference = [ref](double t) { return ref.sample(t).position; };
    world = std::move(hand);
  } else {
    world = make_environment(ns.environment);
  }
  parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(world));
  parts.controller = make_scara_controller(role, cfg.scheme, scara_torque_per_V(arm), arm);
  return parts;
}

}  // namespace

NodeParts build_parts(node::Role role, const ExperimentConfig& cfg) {
  const std::uint64_t seed = cfg.seed * 1000003u + (role == node::Role::Master ? 1u : 2u);
  switch (cfg.setup) {
    case SetupKind::Scara: return build_scara_parts(role, cfg, seed);
    case SetupKind::Mms: return build_mms_parts(role, cfg, seed);
    case SetupKind::Cantilever:
    case SetupKind::ParallelStage: return build_piezo_parts(role, cfg, seed);
  }
  throw ConfigError("slave.device.plant", "slave.device.plant: no factory for this setup");
}

SetupTraits setup_traits(const ExperimentConfig& cfg) {
  SetupTraits t;
  switch (cfg.setup) {
    case SetupKind::Mms: return mms_traits(cfg);
    case SetupKind::Cantilever:
    case SetupKind::ParallelStage: return piezo_traits(cfg);
    case SetupKind::Scara: break;
  }
  t.scheme = std::string(to_string(cfg.scheme.kind));
  t.dof = 2;
  t.position_unit = "rad";
  t.force_unit = "N*m";
  t.divergence_bound = 50.0;  // rad: several turns means the coupling ran away
  // wave: each node's energy_J is its port energy into the channel, so their sum is the channel's
  // energy (wave.hpp). tdpa: energy_J is E_in and energy_out_J E_out of each port; the channel's
  // net energy is E_in,m + E_in,s − E_out,m − E_out,s.
  t.tracks_energy = cfg.scheme.kind == SchemeKind::Wave || cfg.scheme.kind == SchemeKind::Tdpa;
  t.energy_has_out = cfg.scheme.kind == SchemeKind::Tdpa;
  return t;
}

void validate_parts(const ExperimentConfig& cfg) {
  // The keys were checked by the parser; this builds every object once so that what only the
  // objects check (a plant's own parameters, a device's file or interface) fails here (exit 2).
  (void)build_parts(node::Role::Master, cfg);
  (void)build_parts(node::Role::Slave, cfg);
  (void)node_params(node::Role::Master, cfg);
  (void)node_params(node::Role::Slave, cfg);
}

}  // namespace teleop::setup

namespace teleop::setup {
namespace {

struct SafetyDefaults {
  double effort_limit, velocity_limit, align_speed, align_tolerance, hold_kp, hold_kd, hold_effort;
  double max_abs_position;
};

SafetyDefaults safety_defaults(PlantKind plant, node::Role role) {
  if (plant == PlantKind::Scara) {
    // V, rad/s, rad/s, rad, V/rad, V*s/rad, V, rad
    return {12.0, 20.0, 2.0, 0.05, role == node::Role::Slave ? 3.0 : 0.0, role == node::Role::Slave ? 0.3 : 0.0, 6.0, 100.0};
  }
  if (plant == PlantKind::Mms) return {10.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 10.0, 1.0};   // piezo drive: V; metres
  // Piezo slaves (docs/piezo.md): ±10 V cantilever drive, 0–150 V stage links; no velocity sensor
  // (velocity reads 0); alignment as for the MMS.
  if (plant == PlantKind::Cantilever) return {10.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 10.0, 1.0};
  if (plant == PlantKind::ParallelStage) return {150.0, 1.0, 5e-3, 5e-3, 0.0, 0.0, 150.0, 1.0};
  return {10.0, 5.0, 0.05, 2e-3, 0.0, 0.0, 10.0, 1.0};                       // phantom: N; metres
}

}  // namespace

node::NodeParams node_params(node::Role role, const ExperimentConfig& cfg) {
  const bool master = role == node::Role::Master;
  const NodeSettings& ns = master ? cfg.master : cfg.slave;
  const PlantKind plant = ns.device.plant;
  const SetupTraits tr = setup_traits(cfg);
  const SafetyDefaults d = safety_defaults(plant, role);
  const SafetyConfig& s = ns.safety;
  node::NodeParams p;
  p.role = role;
  p.session_id = cfg.session_id;
  p.rate_hz = ns.rate_hz;
  p.slave_per_master = tr.slave_per_master;
  p.watchdog.stale_timeout_s = ns.stale_timeout_ms * 1e-3;  // longer than a cycle (the parser checks)
  p.watchdog.lease_s = cfg.dds.lease_ms * 1e-3;
  p.watchdog.deadline_s = s.use_dds_deadline ? cfg.dds.deadline_ms * 1e-3 : 0.0;
  const Vec3 effort = s.effort_limit.value_or(Vec3::Constant(d.effort_limit));
  p.limits.effort_min = -effort;
  p.limits.effort_max = effort;
  p.limits.velocity_max = s.velocity_limit.value_or(Vec3::Constant(d.velocity_limit));
  p.limits.workspace_min = s.workspace_min;
  p.limits.workspace_max = s.workspace_max;
  p.aligner.max_speed = s.align_speed.value_or(Vec3::Constant(d.align_speed));
  p.aligner.tolerance = s.align_tolerance.value_or(Vec3::Constant(d.align_tolerance));
  p.hold.kp = s.hold_kp.value_or(Vec3::Constant(d.hold_kp));
  p.hold.kd = s.hold_kd.value_or(Vec3::Constant(d.hold_kd));
  p.hold.effort_limit = s.hold_effort_limit.value_or(Vec3::Constant(d.hold_effort));
  if (plant == PlantKind::Mms) {
    // The MMS drive is biased (0-10 V D/A -> 0-150 V, rest at mid-range): hold at the voltage that
    // produces no actuator force, not at 0 V (the end of the stroke).
    const double v0 = plant::dac_command_V(plant::MmsParams{}, 0.0);
    p.neutral_effort = Vec3::Constant(v0);
  }
  if (plant == PlantKind::ParallelStage) {
    // The links rest mid-stroke at the bias voltage: hold there, not at 0 V (the end of the stroke).
    p.neutral_effort = Vec3::Constant(plant::ParallelStageParams{}.bias_V);
  }
  p.validator.max_abs_position =
      s.max_abs_remote_position.value_or(d.max_abs_position / (master ? tr.slave_per_master : 1.0) * 1.0);
  return core::with_prefix(std::string(to_string(role)) + ".safety", [&] {
    // Construct once here so a bad combination fails at validation, not in the loop.
    safety::CommandLimiter check(p.limits);
    safety::SafeHold hold(p.hold);
    safety::Aligner al(p.aligner);
    return p;
  });
}

}  // namespace teleop::setup
