# Teleoperated micromanipulation (Cahyadi & Yamamoto 2008, paper 000): a PHANToM Omni-class master
# and the piezo micromanipulation stage (MMS) as slave, passivity-based
# force-feedback scheme with fault-tolerant redundant force sensing (eq. 13, fig. 7): contact from
# about 3 s, then at 4.5 s, during the firm part of the press (f_s ~1e-4 N), the primary
# (strain-gauge) sensor takes a 1 mN bias jump; the output switches to the secondary (capacitive)
# sensor within two samples and the switch is logged as a fault (exit code 1).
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
    faults: [{sensor: primary, kind: bias_jump, t_s: 4.5, magnitude_N: 1.0e-3}]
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
