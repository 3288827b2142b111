#include "teleop/setup/mms.hpp"

#include "teleop/control/passivity.hpp"
#include "teleop/control/tdpa.hpp"
#include "teleop/control/wave.hpp"
#include "teleop/hw/sim_device.hpp"
#include "teleop/plant/contact.hpp"
#include "teleop/plant/environment.hpp"
#include "teleop/plant/mms.hpp"
#include "teleop/plant/operator.hpp"
#include "teleop/plant/phantom.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;

std::unique_ptr<plant::MmsPlant> make_mms(const MmsModel& m, std::uint64_t seed) {
  plant::MmsParams p = m.params;
  p.primary.seed = seed * 2 + 1;
  p.secondary.seed = seed * 2 + 2;
  auto plant = core::with_prefix("slave.device", [&] { return std::make_unique<plant::MmsPlant>(p); });
  for (const auto& f : m.primary_faults) plant->inject_primary_fault(f);
  for (const auto& f : m.secondary_faults) plant->inject_secondary_fault(f);
  return plant;
}

std::unique_ptr<plant::Environment> make_mms_environment(const EnvironmentConfig& env) {
  // kind: free with the contact keys still present: the keys were checked, the object is absent.
  if (env.kind == EnvironmentKind::Free) return std::make_unique<plant::FreeSpace>();
  const auto& p = std::get<plant::ContactParams>(env.params);
  return core::with_prefix("slave.environment", [&] { return std::make_unique<plant::ContactSurface>(p); });
}

std::unique_ptr<control::Controller> master_controller(const SchemeConfig& sc) {
  return core::with_prefix("scheme", [&]() -> std::unique_ptr<control::Controller> {
    if (const auto* w = std::get_if<MmsWaveScheme>(&sc.params)) return std::make_unique<control::WaveMaster>(w->master);
    if (const auto* t = std::get_if<MmsTdpaScheme>(&sc.params)) {
      return std::make_unique<control::TdpaController>(control::TdpaRole::Master, t->master);
    }
    return std::make_unique<control::PassivityMaster>(std::get<MmsPassivityScheme>(sc.params).master);
  });
}

// The model-based slave laws use the same (exact) model as the plant.
std::unique_ptr<control::Controller> slave_controller(const SchemeConfig& sc, const plant::MmsParams& model) {
  return core::with_prefix("scheme", [&]() -> std::unique_ptr<control::Controller> {
    if (const auto* w = std::get_if<MmsWaveScheme>(&sc.params)) {
      control::MmsWaveSlaveParams wp = w->slave;
      wp.model = model;
      return std::make_unique<control::MmsWaveSlave>(wp);
    }
    if (const auto* t = std::get_if<MmsTdpaScheme>(&sc.params)) {
      control::MmsTdpaSlaveParams tp = t->slave;
      tp.model = model;
      return std::make_unique<control::MmsTdpaSlave>(tp);
    }
    control::PassivitySlaveParams sp = std::get<MmsPassivityScheme>(sc.params).slave;
    sp.model = model;
    return std::make_unique<control::PassivitySlave>(sp);
  });
}

}  // namespace

NodeParts phantom_master_parts(const ExperimentConfig& cfg) {
  NodeParts parts;
  const auto& pp = std::get<plant::PhantomParams>(std::get<SimDevice>(cfg.master.device.device).model);
  auto plant = core::with_prefix("master.device", [&] { return std::make_unique<plant::PhantomPlant>(pp); });
  auto hand = core::with_prefix("master.operator", [&] { return std::make_unique<plant::OperatorHand>(*cfg.master.operator_hand); });
  const plant::ReferenceTrajectory ref = hand->reference();
  parts.reference = [ref](double t) { return ref.sample(t).position; };
  parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(hand));
  return parts;
}

NodeParts build_mms_parts(node::Role role, const ExperimentConfig& cfg, std::uint64_t seed) {
  if (role == node::Role::Master) {
    NodeParts parts = phantom_master_parts(cfg);
    parts.controller = master_controller(cfg.scheme);
    return parts;
  }
  NodeParts parts;
  auto plant = make_mms(std::get<MmsModel>(std::get<SimDevice>(cfg.slave.device.device).model), seed);
  const plant::MmsParams model = plant->params();
  auto env = make_mms_environment(cfg.slave.environment);
  hw::SimDeviceParams dp;
  dp.force_from_plant = true;  // strain gauge + capacitive sensor models, faults included
  parts.device = std::make_unique<hw::SimDevice>(std::move(plant), std::move(env), dp);
  parts.controller = slave_controller(cfg.scheme, model);
  return parts;
}

SetupTraits mms_traits(const ExperimentConfig& cfg) {
  SetupTraits t;
  t.scheme = std::string(to_string(cfg.scheme.kind));
  double a_x = 0.0, a_f = 0.0, K_e = 1.0;  // wave and tdpa: u_m = -a_f F_s at rest (K_e = 1)
  if (const auto* w = std::get_if<MmsWaveScheme>(&cfg.scheme.params)) {
    a_x = w->slave.a_x;
    a_f = w->slave.a_f;
  } else if (const auto* td = std::get_if<MmsTdpaScheme>(&cfg.scheme.params)) {
    a_x = td->slave.a_x;
    a_f = td->slave.a_f;
  } else {
    const auto& pc = std::get<MmsPassivityScheme>(cfg.scheme.params);
    a_x = pc.slave.a_x;
    a_f = pc.master.a_f;
    K_e = pc.master.K_e;
  }
  const bool wave = cfg.scheme.kind == SchemeKind::Wave, tdpa = cfg.scheme.kind == SchemeKind::Tdpa;
  t.dof = 3;
  t.position_unit = "m";
  t.force_unit = "N";
  t.slave_per_master = 1.0 / a_x;
  // passivity, eq. 29 as reconstructed: u_m = -K_e a_f f_s - R(x_m'); wave: u_m = -F_m = -a_f F_s at rest.
  t.force_master_per_slave = -K_e * a_f;
  t.master_force_column = "u";
  t.has_force = true;
  // wave: each node's energy_J is its channel-port energy in master units (wave.hpp, MmsWaveSlave);
  // tdpa: E_in in energy_J, E_out in energy_out_J (master units).
  t.tracks_energy = wave || tdpa;
  t.energy_has_out = tdpa;
  if (cfg.slave.environment.kind == EnvironmentKind::Contact) {
    const auto& cp = std::get<plant::ContactParams>(cfg.slave.environment.params);
    t.contact_axis = cp.axis;
    t.contact_surface_m = cp.surface_m;
    t.contact_direction = cp.direction < 0 ? -1.0 : 1.0;
    t.contact_stiffness_N_per_m = cp.stiffness_N_per_m;
  }
  t.divergence_bound = 150e-6;  // the MMS has 200 um of fine travel: beyond 150 um it ran away
  return t;
}

}  // namespace teleop::setup
