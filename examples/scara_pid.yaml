# The SCARA experiment of Cahyadi et al. (IJRA 2012): two 2-link SCARA arms, PID position-position
# coupling (eq. 14-15, stabilizing sign; gains see below), master moved by an operator hand that
# follows a 0.5 Hz sine. Run:  build/bin/teleop run examples/scara_pid.yaml --out runs/scara_pid
experiment: {name: scara_pid, duration_s: 20, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.5, 0.3], frequency_hz: 0.5}
slave:
  rate_hz: 1000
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
log: {flush_ms: 100}
