# Teleoperated micromanipulation (Cahyadi & Yamamoto 2008, paper 000): a PHANToM Omni-class master
# and the piezo micromanipulation stage (MMS) as slave, coupled by the reconstructed passivity-based
# force-feedback scheme (eq. 28-29, fig. 10; docs/schemes.md). Free motion, then contact with a
# micro-object 20 um from the slave's rest position. Slave = master / a_x (a_x = 1200: mm -> um);
# the operator feels -K_e a_f f_s (a_f = 1000).
#   build/bin/teleop run examples/mms_passivity.yaml --out runs/mms            (live, DDS)
#   build/bin/teleop run examples/mms_passivity.yaml --out runs/mms-v --virtual
experiment: {name: mms_passivity, duration_s: 12, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: phantom, model: omni, hand_mass_kg: 0.3}
  operator: {kind: trace, trace: mms_contact_trace.csv, stiffness: 100, damping: 8}
slave:
  rate_hz: 1000
  device: {kind: sim, plant: mms, natural_frequency_hz: 6, damping_ratio: 0.01}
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
