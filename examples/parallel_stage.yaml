# Teleoperated 3-DOF in-parallel piezo micromanipulator (Lee & Arjunan, "A Three-Degrees-of-Freedom
# Micromotion In-Parallel Actuated Manipulator"; docs/piezo.md): a PHANToM master at 1 kHz drives
# the platform pose (master x -> ΔZc, y -> R α, z -> R β; 1 µm per 0.1 m), the special
# configuration θ0 = 90° with R = 5.465 mm; per link an integral loop on the strain gauge at 10 kHz
# (eq. 15 link dynamics, 13.5 µm/100 V piezo through the eq. 14 lever: ±2.4 µm per link).
# Unilateral: no force feedback.
#   build/bin/teleop run examples/parallel_stage.yaml --out runs/stage            (live, DDS)
#   build/bin/teleop run examples/parallel_stage.yaml --out runs/stage-v --virtual
experiment: {name: parallel_stage, duration_s: 4, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: phantom, model: omni, hand_mass_kg: 0.3}
  # A circle in the (x, y) plane: ΔZc and R α trace 0.8 µm circles, β stays 0.
  operator: {kind: circle, radius_m: 0.08, frequency_hz: 0.5, stiffness: 100, damping: 8}
slave:
  rate_hz: 10000           # >= 10 samples per period of the 750 Hz link mode
  device: {kind: sim, plant: parallel_stage, R_m: 5.465e-3, beta_sign: rotation, gauge_noise_m: 1.0e-9}
scheme:
  kind: local_position
  scale: 1.0e-5            # stage m per master m
  ki_per_s: 50             # 8 Hz crossover, below the 164 Hz first link mode
log: {flush_ms: 100}
