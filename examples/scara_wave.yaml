# The SCARA teleoperator (papers 001/004) with wave variables (Niemeyer & Slotine 1991/2004; the fix
# for delay the MMS paper 000 names; docs/schemes.md ## wave) at 250 ms each way, with a SOFT grip
# on the master (0.3 N*m/rad, 0.01 N*m*s/rad instead of the default 2 / 0.05): there the m->s->m
# loop matters and the PID position coupling of scara_pid.yaml falls into a large limit cycle.
#   build/bin/teleop run examples/scara_wave.yaml --out runs/scara_wave --virtual
# The same setup with the existing scheme (docs/schemes.md has both results):
#   build/bin/teleop run examples/scara_wave.yaml --out runs/scara_pid_soft --virtual \
#     --set 'scheme={kind: pid_coupling, gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}}'
# and with time-domain passivity:  --set 'scheme={kind: tdpa}'
experiment: {name: scara_wave, duration_s: 30, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 2000, lease_ms: 3000, profile: localhost}
master:
  rate_hz: 1000
  stale_timeout_ms: 2000      # samples arrive 250 ms late but steadily
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.5, 0.3], frequency_hz: 0.25, stiffness: 0.3, damping: 0.01}
slave:
  rate_hz: 1000               # wave: the same rate on both sides (checked)
  stale_timeout_ms: 2000
  device: {kind: sim, plant: scara}
  environment: {kind: free}
scheme:
  kind: wave
  b: 0.3                      # wave impedance, V*s/rad (one value = both joints, or [link1, link2])
  filter_hz: 5                # first-order wave filter on both received waves (0 = off)
  drift_gain_per_s: 0         # position drift correction, energy-budgeted (0 = off)
  kp: 3                       # slave PD on x_sd - x_s, V/rad
  kd: 0.2                     # V*s/rad
  output_limit_V: 12
network:
  m2s: "delay 250ms"
  s2m: "delay 250ms"
log: {flush_ms: 100}
