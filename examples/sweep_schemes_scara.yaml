# Scheme-by-delay study for the SCARA pair (examples/scara_wave.yaml's soft grip, free motion,
# 0.25 Hz): pid_coupling (the retuned gains, and the follower gains with the slave's inertia
# feed-forward of docs/scara.md §6),
# wave (5 Hz filter) and tdpa, one-way delay 0-1 s each way, 30 s each, in virtual time.
#   build/bin/teleop sweep examples/sweep_schemes_scara.yaml --out runs/sweep_schemes_scara --jobs 2
#   build/bin/teleop report runs/sweep_schemes_scara
base: scara_wave.yaml
set:
  master.stale_timeout_ms: 2000
  slave.stale_timeout_ms: 2000
  dds.deadline_ms: 2000
  dds.lease_ms: 3000
axes:
  - key: scheme
    name: scheme_variant
    values:
      - {kind: pid_coupling, gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}}
      - {kind: pid_coupling, gains: {link1: {kp: 5, ki: 0, kd: 0.8}, link2: {kp: 3, ki: 0, kd: 0.3}}, feedforward: true}
      - {kind: wave, b: 0.3, filter_hz: 5}
      - {kind: tdpa}
  - name: one_way_delay_ms
    values: [0, 100, 250, 500, 750, 1000]
    set:
      network.m2s: "delay {}ms"
      network.s2m: "delay {}ms"
