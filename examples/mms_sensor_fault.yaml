# Teleoperated micromanipulation (Cahyadi & Yamamoto 2008, paper 000): a PHANToM Omni-class master
# and the piezo micromanipulation stage (MMS) as slave, passivity-based
# force-feedback scheme with fault-tolerant redundant force sensing (eq. 13, fig. 7-8): contact from
# about 3.3 s, sustained to 9 s; at 7.5 s, under the sustained contact (the paper's fig. 8), the
# primary (strain-gauge) sensor takes a 1 mN bias jump on the contact axis (x) only, for 1 s; the
# output switches to the secondary (capacitive) sensor within two samples, the switch is logged as a
# fault (exit code 1), and 200 clean samples after the fault region the primary is used again.
# `teleop report` draws both sensors and the fused output on the contact axis (sensors.png, fig. 8).
#   build/bin/teleop run examples/mms_sensor_fault.yaml --out runs/mms-fault            (live, DDS)
#   build/bin/teleop run examples/mms_sensor_fault.yaml --out runs/mms-fault-v --virtual
experiment: {name: mms_sensor_fault, duration_s: 12, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: phantom, model: omni, hand_mass_kg: 0.3}
  operator: {kind: trace, trace: mms_contact_trace.csv, stiffness: 100, damping: 8}
slave:
  rate_hz: 1000
  device:
    kind: sim
    plant: mms
    faults: [{sensor: primary, kind: bias_jump, axis: 0, t_s: 7.5, duration_s: 1.0, magnitude_N: 1.0e-3}]
  environment: {kind: contact, axis: 0, surface_m: 20.0e-6, stiffness_N_per_m: 100, damping_Ns_per_m: 0.02}
scheme:
  kind: passivity
  lambda: 0.1
  a_x: 1200
  a_f: 1000
  K_e: 10
  K_s: 10
  damping_Ns_per_m: 0.1      # R(x_m') = 0.1 diag(x_m')
log: {flush_ms: 100}
