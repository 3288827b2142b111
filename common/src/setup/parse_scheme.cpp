// scheme -> SchemeConfig, per setup: the SCARA's (pid_coupling, position_forward, wave, tdpa), the
// PHANToM/MMS's (passivity, wave, tdpa), the cantilever's H∞ and the parallel stage's local loop.
// Every key is read and range-checked here; the controllers' own checks run when the factory
// builds them.
#include "teleop/setup/parse.hpp"

namespace teleop::setup {
namespace {

using core::ConfigError;
using core::ConfigNode;
using core::Vec3;

// ---- SCARA ----------------------------------------------------------------------------------

// Per-axis gains of the delay-robust schemes: one value = both joints, [link1, link2] otherwise.
Vec3 joint_gains(ConfigNode& s, const std::string& key, double def, double lo, double hi) {
  std::vector<double> v = s.get_doubles(key, {def}, lo, hi);
  if (v.size() > 2) s.fail(key, "the scara has 2 joints; give one value or [link1, link2]");
  if (v.size() == 1) v.push_back(v[0]);
  return Vec3(v[0], v[1], v[1]);
}

control::WaveParams parse_scara_wave(ConfigNode& s) {
  // Defaults (docs/schemes.md ## wave): b below the drive's damping limit (kd <= ~0.65 V*s/rad with
  // the 49 ms dead time), the slave PD at the retuned link-2 pid_coupling gains.
  control::WaveParams p;
  p.b = joint_gains(s, "b", 0.3, 1e-6, 1e3);
  p.kp = joint_gains(s, "kp", 3.0, 0.0, 1e4);
  p.kd = joint_gains(s, "kd", 0.2, 0.0, 1e4);
  p.filter_hz = s.get_double("filter_hz", p.filter_hz, 0.0, 1e5);
  p.drift_gain_per_s = s.get_double("drift_gain_per_s", p.drift_gain_per_s, 0.0, 1e4);
  p.output_limit = s.get_double_gt("output_limit_V", p.output_limit, 0.0, 1e3);
  return p;
}

control::TdpaParams parse_scara_tdpa(ConfigNode& s) {
  control::TdpaParams p;
  const std::string c = s.get_enum("coupling", "position_position", {"position_position", "position_force"});
  p.coupling = c == "position_force" ? control::TdpaCoupling::PositionForce : control::TdpaCoupling::PositionPosition;
  p.kp = joint_gains(s, "kp", 3.0, 0.0, 1e4);
  p.kd = joint_gains(s, "kd", 0.2, 0.0, 1e4);
  p.force_gain = s.get_double("force_gain", p.force_gain, 0.0, 1e6);
  p.passivity_controller = s.get_bool("passivity_controller", p.passivity_controller);
  p.alpha_max = s.get_double_gt("alpha_max", p.alpha_max, 0.0, 1e9);
  p.output_limit = s.get_double_gt("output_limit_V", p.output_limit, 0.0, 1e3);
  return p;
}

ScaraPidScheme parse_scara_pid(ConfigNode& s) {
  ScaraPidScheme out;
  control::PidCouplingParams& p = out.params;
  auto g = s.child("gains");
  for (const char* link : {"link1", "link2"}) {
    auto l = g.child(link);
    control::PidGains& pg = std::string(link) == "link1" ? p.gains.link1 : p.gains.link2;
    pg.kp = l.get_double("kp", pg.kp, 0.0, 1e4);
    pg.ki = l.get_double("ki", pg.ki, 0.0, 1e4);
    pg.kd = l.get_double("kd", pg.kd, 0.0, 1e4);
    l.finish();
  }
  g.finish();
  p.integral_limit_V = s.get_double("integral_limit_V", p.integral_limit_V, 0.0, 1e3);
  p.output_limit_V = s.get_double_gt("output_limit_V", p.output_limit_V, 0.0, 1e3);
  const std::string sign = s.get_enum("sign", "stabilizing", {"stabilizing", "as_printed"});
  p.sign = sign == "stabilizing" ? control::CouplingSign::Stabilizing : control::CouplingSign::AsPrinted;
  out.feedforward = s.get_bool("feedforward", false);
  p.feedforward.accel_filter_hz = s.get_double_gt("feedforward_accel_filter_hz", p.feedforward.accel_filter_hz, 0.0, 1e4);
  return out;
}

control::CascadePParams parse_position_forward(ConfigNode& s) {
  control::CascadePParams p;
  p.position_gain_A_per_rad = s.get_double("position_gain_A_per_rad", p.position_gain_A_per_rad, 0.0, 1e3);
  p.current_gain_V_per_A = s.get_double("current_gain_V_per_A", p.current_gain_V_per_A, 0.0, 1e3);
  p.output_limit_V = s.get_double_gt("output_limit_V", p.output_limit_V, 0.0, 1e3);
  return p;
}

SchemeConfig parse_scara_scheme(ConfigNode& s) {
  SchemeConfig out;
  const std::string kind =
      s.get_enum("kind", "pid_coupling", {"pid_coupling", "position_forward", "wave", "tdpa", "passivity"});
  if (kind == "wave") {
    out.kind = SchemeKind::Wave;
    out.params = parse_scara_wave(s);
  } else if (kind == "tdpa") {
    out.kind = SchemeKind::Tdpa;
    out.params = parse_scara_tdpa(s);
  } else if (kind == "pid_coupling") {
    out.kind = SchemeKind::PidCoupling;
    out.params = parse_scara_pid(s);
  } else if (kind == "position_forward") {
    out.kind = SchemeKind::PositionForward;
    out.params = parse_position_forward(s);
  } else {
    s.fail("kind", "scheme '" + kind + "' is not available for the scara plant (use pid_coupling, position_forward, wave or tdpa)");
  }
  return out;
}

// ---- PHANToM / MMS --------------------------------------------------------------------------

// Slave-side estimation keys shared by the passivity and the wave slaves (control::MmsEstimator).
void parse_estimator(ConfigNode& s, control::MmsEstimatorParams& e) {
  e.compensator_drive =
      s.get_enum("compensator_drive", "command", {"command", "observed_velocity"}) == "command" ? control::DahlDrive::Command
                                                                                              : control::DahlDrive::ObservedVelocity;
  e.hysteresis_compensation = s.get_bool("hysteresis_compensation", true);
  e.redundant_sensing = s.get_bool("redundant_sensing", true);
  e.observer_pole_rad_s = s.get_double_gt("observer_pole_rad_s", 10.0, 0.0, 1e6);
  e.observer_bias_pole_rad_s = s.get_double("observer_bias_pole_rad_s", e.observer_bias_pole_rad_s, 0.0, 1e6);
  // Fusion (control/redundant_force.hpp): zero band derived from the secondary's noise unless fixed.
  control::RedundantForceParams& r = e.redundant_force;
  r.zero_band_N = s.get_double("zero_band_N", r.zero_band_N, 0.0, 1.0);
  r.zero_band_sigmas = s.get_double_gt("zero_band_sigmas", r.zero_band_sigmas, 0.0, 100.0);
  r.contact_lowpass_hz = s.get_double_gt("contact_lowpass_hz", r.contact_lowpass_hz, 0.0, 1e4);
  r.drift_tracking_hz = s.get_double("drift_tracking_hz", r.drift_tracking_hz, 0.0, 1e4);
}

MmsPassivityScheme parse_passivity(ConfigNode& s) {
  MmsPassivityScheme c;
  c.master.lambda = c.slave.lambda = s.get_double_gt("lambda", 0.1, 0.0, 1e6);
  c.slave.a_x = s.get_double_gt("a_x", 1.2e3, 0.0, 1e9);
  c.master.a_f = s.get_double_gt("a_f", 1e3, 0.0, 1e9);
  c.master.K_e = s.get_double("K_e", 10.0, 0.0, 1e9);
  c.slave.K_s = s.get_double("K_s", 10.0, 0.0, 1e9);
  c.master.damping_Ns_per_m = s.get_double("damping_Ns_per_m", 0.1, 0.0, 1e6);
  c.slave.feedforward_hz = s.get_double("feedforward_hz", c.slave.feedforward_hz, 0.0, 1e5);
  // λ scheduled on contact (docs/schemes.md): lambda in contact, lambda_free in free space (0 = off).
  c.slave.lambda_free = s.get_double("lambda_free", c.slave.lambda_free, 0.0, 1e6);
  c.slave.lambda_ramp_s = s.get_double("lambda_ramp_s", c.slave.lambda_ramp_s, 0.0, 1e3);
  parse_estimator(s, c.slave.estimator);
  return c;
}

// Per-axis channel gains: one value = every axis, or [x, y, z].
Vec3 axis_gains(ConfigNode& s, const std::string& key, double def, double lo, double hi) {
  const std::vector<double> v = s.get_doubles(key, {def}, lo, hi);
  if (v.size() == 1) return Vec3::Constant(v[0]);
  if (v.size() != 3) s.fail(key, "give one value (every axis) or [x, y, z]");
  return Vec3(v[0], v[1], v[2]);
}

// Wave variables for the PHANToM/MMS pair. Convention: the channel lives in MASTER units after
// scaling (m, N): the slave side converts its position/velocity with a_x (x^m = a_x y_s) and its
// force with a_f (F^m = a_f F_s), so both ports exchange one power variable pair and b, kp, kd,
// output_limit_N are master-side quantities (N*s/m, N/m, N*s/m, N). control/wave.hpp (MmsWaveSlave).
MmsWaveScheme parse_mms_wave(ConfigNode& s) {
  MmsWaveScheme c;
  // Scalings are positive (the metrics divide by a_x; a sign flip is not a scaling).
  c.slave.a_x = s.get_double_gt("a_x", c.slave.a_x, 0.0, 1e12);
  // a_f = 1e4 by default: the passivity scheme's K_e*a_f, the same amplification on the operator.
  c.slave.a_f = s.get_double_gt("a_f", c.slave.a_f, 0.0, 1e12);
  control::WaveParams& w = c.master;
  // b = 5 N*s/m: in contact at delay T the channel is a spring b/T (50 N/m at 100 ms, about the
  // hand's 100 N/m), in free motion a mass b*T (0.5 kg, about the hand + stylus); docs/schemes.md.
  w.b = axis_gains(s, "b", 5.0, -1e9, 1e9);
  // The 5 Hz wave filter (N&S 2004 §4.1): passive (|H| <= 1), keeps the reflected waves from
  // exciting the 6 Hz, zeta 0.01 flexure and the observer.
  w.filter_hz = s.get_double("filter_hz", 5.0, -1e6, 1e6);
  w.drift_gain_per_s = s.get_double("drift_gain_per_s", 0.0, -1e6, 1e6);
  // Slave PD in master units: kd 50 N*s/m = 6 N*s/m on the stage (M/kd = 8 ms), kp/kd = 50 rad/s.
  w.kp = axis_gains(s, "kp", 2500.0, -1e12, 1e12);
  w.kd = axis_gains(s, "kd", 50.0, -1e12, 1e12);
  w.output_limit = s.get_double("output_limit_N", 10.0, -1e6, 1e6);
  w.torque_per_effort = 1.0;  // N and m on both ports (master units)
  c.slave.wave = w;
  parse_estimator(s, c.slave.estimator);
  return c;
}

// TDPA for the PHANToM/MMS pair (control/tdpa.hpp, MmsTdpaSlave): the channel in master units, as
// for wave; gains N/m, N*s/m, limits in master N.
MmsTdpaScheme parse_mms_tdpa(ConfigNode& s) {
  MmsTdpaScheme c;
  c.slave.a_x = s.get_double_gt("a_x", c.slave.a_x, 0.0, 1e12);
  c.slave.a_f = s.get_double_gt("a_f", c.slave.a_f, 0.0, 1e12);
  control::TdpaParams p = control::mms_tdpa_params(control::TdpaRole::Slave, c.slave.a_x);
  p.kp = axis_gains(s, "kp", p.kp[0], 0.0, 1e9);
  p.kd = axis_gains(s, "kd", p.kd[0], 0.0, 1e9);
  p.passivity_controller = s.get_bool("passivity_controller", p.passivity_controller);
  p.alpha_max = s.get_double_gt("alpha_max", p.alpha_max, 0.0, 1e9);
  p.output_limit = s.get_double_gt("output_limit_N", p.output_limit, 0.0, 1e6);
  parse_estimator(s, c.slave.estimator);
  c.slave.tdpa = p;
  c.master = p;
  c.master.remote_scale = c.slave.a_x;  // the slave sends slave metres
  return c;
}

SchemeConfig parse_mms_scheme(ConfigNode& s) {
  SchemeConfig out;
  const std::string kind = s.get_string("kind", "passivity");
  if (kind != "passivity" && kind != "wave" && kind != "tdpa") {
    s.fail("kind", "'" + kind + "' is not available for the phantom/mms setup (use passivity, wave or tdpa)");
  }
  if (kind == "wave") {
    out.kind = SchemeKind::Wave;
    out.params = parse_mms_wave(s);
  } else if (kind == "tdpa") {
    out.kind = SchemeKind::Tdpa;
    out.params = core::with_prefix("scheme", [&] { return parse_mms_tdpa(s); });
  } else {
    out.kind = SchemeKind::Passivity;
    out.params = parse_passivity(s);
  }
  return out;
}

// ---- piezo slaves ---------------------------------------------------------------------------

void parse_weights(ConfigNode w, control::MixedSensitivityWeights& out) {
  out.form = w.get_enum("form", "reconstructed", {"reconstructed", "printed"}) == "printed" ? control::WeightForm::Printed
                                                                                           : control::WeightForm::Reconstructed;
  out.tr_s = w.get_double_gt("tr_s", out.tr_s, 0.0, 1e3);
  out.eps = w.get_double_gt("eps", out.eps, 0.0, 10.0);
  out.k = w.get_double_gt("k", out.k, 0.0, 1e6);
  out.tr_b_s = w.get_double_gt("tr_b_s", out.tr_b_s, 0.0, 1e3);
  out.eps_b = w.get_double_gt("eps_b", out.eps_b, 0.0, 10.0);
  out.k_b = w.get_double_gt("k_b", out.k_b, 0.0, 1e6);
  out.delta_max_um = w.get_double_gt("delta_max_um", out.delta_max_um, 0.0, 1e6);
  out.u_max_V = w.get_double_gt("u_max_V", out.u_max_V, 0.0, 1e6);
  w.finish();
}

// The cantilever's H∞ scheme, designed for the model the plant runs at slave.rate_hz.
HinfScheme parse_hinf(ConfigNode& s, const SchemeContext& ctx) {
  HinfScheme out;
  control::CantileverHinfParams& p = out.params;
  p.model = ctx.slave_form;
  p.rate_hz = ctx.slave_rate_hz;
  p.scale_um_per_m = s.get_double("scale_um_per_m", p.scale_um_per_m, -1e9, 1e9);
  p.ref_limit_y_um = s.get_double_gt("ref_limit_y_um", p.ref_limit_y_um, 0.0, 1e3);
  p.ref_limit_z_um = s.get_double_gt("ref_limit_z_um", p.ref_limit_z_um, 0.0, 1e3);
  if (auto w = s.get_node("weights_y")) parse_weights(ConfigNode(*w, s.key_path("weights_y")), p.weights_y);
  if (auto w = s.get_node("weights_z")) parse_weights(ConfigNode(*w, s.key_path("weights_z")), p.weights_z);
  if (auto syn = s.get_node("synthesis")) {
    ConfigNode n(*syn, s.key_path("synthesis"));
    p.synthesis.gamma_max = n.get_double_gt("gamma_max", p.synthesis.gamma_max, 0.0, 1e12);
    p.synthesis.rel_tol = n.get_double_gt("rel_tol", p.synthesis.rel_tol, 0.0, 0.5);
    p.synthesis.backoff = n.get_double("backoff", p.synthesis.backoff, 0.0, 1.0);
    n.finish();
  }
  if (s.has("design_cache")) out.design_cache = s.get_string("design_cache", "");
  s.accept("design_cache");
  core::with_prefix("scheme", [&] { control::validate(p); return 0; });
  return out;
}

control::ParallelStageSlaveParams parse_local_position(ConfigNode& s) {
  control::ParallelStageSlaveParams p;
  p.scale = s.get_double_gt("scale", p.scale, 0.0, 1.0);
  p.ki_per_s = s.get_double("ki_per_s", p.ki_per_s, 0.0, 1e4);
  return p;
}

// The piezo setups have one scheme each; scheme.kind must name it.
void require_kind(ConfigNode& s, const std::string& want, const std::string& slave) {
  const std::string kind = s.get_string("kind", "");
  if (kind != want) s.fail("kind", "'" + kind + "' is not available for the phantom/" + slave + " setup (use " + want + ")");
}

}  // namespace

SchemeConfig parse_scheme(ConfigNode s, const SchemeContext& ctx) {
  SchemeConfig out;
  switch (ctx.setup) {
    case SetupKind::Scara: out = parse_scara_scheme(s); break;
    case SetupKind::Mms: out = parse_mms_scheme(s); break;
    case SetupKind::Cantilever:
      require_kind(s, "hinf", "cantilever");
      out.kind = SchemeKind::Hinf;
      out.params = parse_hinf(s, ctx);
      break;
    case SetupKind::ParallelStage:
      require_kind(s, "local_position", "parallel_stage");
      out.kind = SchemeKind::LocalPosition;
      out.params = parse_local_position(s);
      break;
  }
  if (out.kind == SchemeKind::Wave && ctx.master_rate_hz != ctx.slave_rate_hz) {
    // The wave receivers budget each arriving sample as one local cycle of wave power.
    throw ConfigError::at("slave.rate_hz", core::fmt_value(ctx.slave_rate_hz) + " differs from master.rate_hz " +
                                               core::fmt_value(ctx.master_rate_hz) + " (scheme wave needs one rate on both sides)");
  }
  s.finish();
  return out;
}

std::string_view to_string(SchemeKind k) noexcept {
  switch (k) {
    case SchemeKind::PidCoupling: return "pid_coupling";
    case SchemeKind::PositionForward: return "position_forward";
    case SchemeKind::Wave: return "wave";
    case SchemeKind::Tdpa: return "tdpa";
    case SchemeKind::Passivity: return "passivity";
    case SchemeKind::Hinf: return "hinf";
    case SchemeKind::LocalPosition: return "local_position";
  }
  return "?";
}

}  // namespace teleop::setup
