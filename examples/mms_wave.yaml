# Teleoperated micromanipulation with wave variables (Niemeyer & Slotine 1991/2004), the fix paper 000
# (§5) names for delay: the contact example of mms_passivity.yaml (PHANToM Omni-class master, piezo
# MMS slave, micro-object 20 um from the slave's rest position) at 100 ms one-way delay, where the
# passivity scheme bounces on the object (docs/schemes.md, "### wave for the micromanipulation setup").
# The channel lives in master units: the slave converts with a_x (slave = master / a_x, mm -> um)
# and a_f (the operator feels a_f times the slave force, the passivity scheme's K_e*a_f = 1e4).
#   build/bin/teleop run examples/mms_wave.yaml --out runs/mms-wave --virtual
#   build/bin/teleop run examples/mms_wave.yaml --out runs/mms-wave-10 --virtual \
#     --set 'network.m2s=delay 10ms' --set 'network.s2m=delay 10ms'
experiment: {name: mms_wave, duration_s: 12, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000          # wave needs one rate on both sides (each sample is one cycle of wave power)
  device: {kind: sim, plant: phantom, model: omni, hand_mass_kg: 0.3}
  operator: {kind: trace, trace: mms_contact_trace.csv, stiffness: 100, damping: 8}
  stale_timeout_ms: 300  # longer than the 100 ms delay plus its jitter
slave:
  rate_hz: 1000
  device: {kind: sim, plant: mms, natural_frequency_hz: 6, damping_ratio: 0.01}
  environment: {kind: contact, axis: 0, surface_m: 20.0e-6, stiffness_N_per_m: 100, damping_Ns_per_m: 0.02}
  stale_timeout_ms: 300
scheme:
  kind: wave
  a_x: 1200              # x_master = a_x * x_slave, and velocities alike
  a_f: 1.0e4             # F_master = a_f * F_slave
  # Wave impedance b (N*s/m, master side). Over a delay T the channel behaves like a spring b/T in
  # contact and a mass b*T in free motion: larger b = stiffer contact, heavier free motion.
  b: 5
  # First-order low-pass on each received wave (N&S 2004 §4.1): |H| <= 1, so it stays passive; it
  # keeps the reflected waves from exciting the 6 Hz, zeta 0.01 flexure. 0 = off.
  filter_hz: 5
  kp: 2500               # slave PD on the wave's position x_sd (master units: N/m, N*s/m)
  kd: 50
  output_limit_N: 10     # |F| clamp per axis on both ports (master N; 1 mN at the slave)
network:
  m2s: "delay 100ms"
  s2m: "delay 100ms"
log: {flush_ms: 100}
