# The SCARA experiment of Cahyadi et al. (IJRA 2012): two 2-link SCARA arms, PID position-position
# coupling (eq. 14-15, stabilizing sign, the paper's gains), master moved by an operator hand that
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
  gains: {link1: {kp: 5, ki: 1, kd: 2}, link2: {kp: 8, ki: 2, kd: 3}}
log: {flush_ms: 100}
