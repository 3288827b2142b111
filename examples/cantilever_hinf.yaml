# Teleoperated 2-DOF piezocantilever (Escareno, Abadie, Rakotondrabe, Piat, "H∞-based Position
# Control of a 2DOF Piezocantilever Using Magnetic Sensors"; docs/piezo.md): a PHANToM Omni-class
# master at 1 kHz drives the cantilever tip (master x -> tip y, master y -> tip z, 350 µm per m),
# whose H∞ loops run at 10 kHz on the Hall-sensor estimate (calibrated at start-up). The operator
# traces the paper's circle: 25 µm at the tip = 71.4 mm at the master, here at 1 Hz
# (--set master.operator.frequency_hz=0.1 --duration 12 for the 0.1 Hz figure). Unilateral: the
# cantilever has no force sensor, the master renders nothing.
# The controllers are synthesised at start-up (SLICOT SB10FD, about 1 s) and cached per config hash
# in ~/.cache/teleop (scheme.design_cache overrides; "" = no cache).
#   build/bin/teleop design hinf examples/cantilever_hinf.yaml          (γ, order, poles, steps)
#   build/bin/teleop run examples/cantilever_hinf.yaml --out runs/cant            (live, DDS)
#   build/bin/teleop run examples/cantilever_hinf.yaml --out runs/cant-v --virtual
experiment: {name: cantilever_hinf, duration_s: 3, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: phantom, model: omni, hand_mass_kg: 0.3}
  operator: {kind: circle, radius_m: 0.0714, frequency_hz: 1.0, stiffness: 100, damping: 8}
slave:
  rate_hz: 10000           # >= 10 samples per period of the 616 Hz mode of eq. 10
  device:
    kind: sim
    plant: cantilever
    form: reconstructed    # (s + 30) in Gy, Gz(0) = 2.5 µm/V; `printed` keeps eq. 10 verbatim
    hall_noise_mT: 0.02
    disturbance: {coupling_yz: 0.02, coupling_zy: 0.02, creep_fraction: 0.03, creep_time_constant_s: 1.0}
    calibration: {points_y: 9, points_z: 7, samples_per_point: 20, laser_noise_um: 0.01}
scheme:
  kind: hinf
  scale_um_per_m: 350      # ±0.1 m at the master -> ±35 µm at the tip
  # Design targets (docs/piezo.md §3): tighter than the paper's 30 ms / 1 % / 1 because γ ≈ 2.4.
  weights_y: {tr_s: 0.015, eps: 0.001, k: 0.5, tr_b_s: 0.010, eps_b: 0.02, delta_max_um: 35, u_max_V: 10}
  weights_z: {tr_s: 0.015, eps: 0.001, k: 0.5, tr_b_s: 0.010, eps_b: 0.02, delta_max_um: 20, u_max_V: 10}
  synthesis: {gamma_max: 100, rel_tol: 0.001, backoff: 0.01}
log: {flush_ms: 100}
