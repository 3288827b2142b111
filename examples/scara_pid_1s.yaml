# The SCARA experiment as the paper ran it: UDP-like QoS and about 1 s delay each way (the paper's
# "approximately 1 second"), here with 20 ms normal jitter, order preserved (as the paper's UDP on
# one path), through teleop-netem. 30 s, like figs. 16-17.
experiment: {name: scara_pid_1s, duration_s: 30, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 2000, lease_ms: 3000, profile: localhost}
master:
  rate_hz: 1000
  stale_timeout_ms: 2000      # samples arrive 1 s late but steadily: stale only if none for 2 s
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.5, 0.3], frequency_hz: 0.5}
slave:
  rate_hz: 1000
  stale_timeout_ms: 2000
  device: {kind: sim, plant: scara}
  environment: {kind: free}
scheme:
  kind: pid_coupling
  # The paper's printed gains are link1 (5, 1, 2), link2 (8, 2, 3) and are the library default, but
  # on the identified motor model (0.049 s dead time inside the loop, 15.9 Hz pot filter) joint 2
  # oscillates with them (RMS 0.85 rad, docs/scara.md). This set keeps link 1's kp/ki and lowers the
  # derivative gains below the dead-time limit. Try the printed ones with:
  #   --set scheme.gains.link1.kd=2 --set scheme.gains.link2.kp=8 --set scheme.gains.link2.ki=2 --set scheme.gains.link2.kd=3
  gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}
network:
  m2s: "delay 1000ms 20ms distribution normal order preserve"
  s2m: "delay 1000ms 20ms distribution normal order preserve"
log: {flush_ms: 100}
