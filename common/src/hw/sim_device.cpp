#include "teleop/hw/sim_device.hpp"

#include "teleop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace teleop::hw {

SimDevice::SimDevice(std::unique_ptr<plant::Plant> plant, std::unique_ptr<plant::Environment> environment,
                     const SimDeviceParams& p)
    : plant_(std::move(plant)), env_(std::move(environment)), p_(p) {
  if (!plant_) throw core::ParamError("plant", "a plant is required");
  if (!env_) throw core::ParamError("environment", "an environment is required (FreeSpace for none)");
  for (int i = 0; i < 3; ++i) core::require_nonnegative("effort_limit[" + std::to_string(i) + "]", p.effort_limit(i));
}

Status SimDevice::read(core::Measurement& out) {
  out = plant_->measure();
  if (!p_.force_from_plant) out.force = ext_;
  return Status::Ok;
}

Status SimDevice::write(const core::Command& cmd) {
  if (!cmd.effort.allFinite() || !cmd.position_ref.allFinite()) return Status::Fault;
  cmd_ = cmd;
  for (int i = 0; i < 3; ++i) {
    const double lim = p_.effort_limit(i);
    if (lim > 0.0) cmd_.effort(i) = std::clamp(cmd_.effort(i), -lim, lim);
  }
  return Status::Ok;
}

void SimDevice::advance(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  core::Vec3 e = env_->effort(t_s_, plant_->true_position(), plant_->true_velocity());
  ext_ = e.allFinite() ? e : core::Vec3::Zero();
  plant_->step(cmd_, ext_, dt_s);
  t_s_ += dt_s;
}

MockDevice::MockDevice(std::vector<core::Measurement> script, int dof) : script_(std::move(script)), dof_(dof) {
  if (script_.empty()) throw core::ParamError("script", "needs at least one measurement");
  if (dof < 1 || dof > 3) throw core::ParamError("dof", "must be 1..3");
}

MockDevice::MockDevice(std::function<core::Measurement(std::int64_t)> generator, int dof)
    : gen_(std::move(generator)), dof_(dof) {
  if (!gen_) throw core::ParamError("generator", "must be callable");
  if (dof < 1 || dof > 3) throw core::ParamError("dof", "must be 1..3");
}

Status MockDevice::read(core::Measurement& out) {
  const std::int64_t k = reads_++;
  const Status s = k < static_cast<std::int64_t>(status_script_.size()) ? status_script_[static_cast<std::size_t>(k)]
                                                                         : Status::Ok;
  if (s != Status::Ok) return s;
  if (gen_) {
    out = gen_(k);
  } else {
    const auto i = std::min<std::size_t>(static_cast<std::size_t>(k), script_.size() - 1);
    out = script_[i];
  }
  return Status::Ok;
}

Status MockDevice::write(const core::Command& cmd) {
  commands_.push_back(cmd);
  return write_status_;
}

FaultyDevice::FaultyDevice(std::unique_ptr<Device> inner, std::vector<Fault> faults)
    : inner_(std::move(inner)), faults_(std::move(faults)) {
  if (!inner_) throw core::ParamError("inner", "a device to decorate is required");
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    if (faults_[i].first_cycle < 0 || faults_[i].cycles < 1) {
      throw core::ParamError("faults[" + std::to_string(i) + "]", "first_cycle must be >= 0 and cycles >= 1");
    }
  }
}

bool FaultyDevice::active(FaultKind k, std::int64_t cycle) const {
  return std::any_of(faults_.begin(), faults_.end(), [&](const Fault& f) {
    return f.kind == k && cycle >= f.first_cycle && cycle < f.first_cycle + f.cycles;
  });
}

Status FaultyDevice::read(core::Measurement& out) {
  ++cycle_;
  if (active(FaultKind::Timeout, cycle_)) {
    ++injected_;
    cause_ = "injected timeout (cycle " + std::to_string(cycle_) + ")";
    return Status::Timeout;
  }
  if (active(FaultKind::CommError, cycle_)) {
    ++injected_;
    cause_ = "injected comm error (cycle " + std::to_string(cycle_) + ")";
    return Status::CommError;
  }
  const Status s = inner_->read(out);
  if (s == Status::Ok && active(FaultKind::NaN, cycle_)) {
    ++injected_;
    out.position.setConstant(std::numeric_limits<double>::quiet_NaN());
    out.velocity.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  return s;
}

Status FaultyDevice::write(const core::Command& cmd) {
  if (active(FaultKind::WriteFault, std::max<std::int64_t>(cycle_, 0))) {
    ++injected_;
    cause_ = "injected write fault (cycle " + std::to_string(cycle_) + ")";
    return Status::CommError;
  }
  return inner_->write(cmd);
}

}  // namespace teleop::hw
