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
  # on the identified motor model (0.049 s dead time inside the loop) joint 2 oscillates with them
  # (docs/scara.md §6: the dead time's place in the loop decides it). Here: PD gains below the
  # dead-time limits and the slave's inertia feed-forward of the received master acceleration, so
  # the slave follows at the master's amplitude (1.03 / 1.10 instead of 1.32 / 1.25, unit test).
  # Try the printed ones with:
  #   --set 'scheme={kind: pid_coupling}'
  gains: {link1: {kp: 5, ki: 0, kd: 0.8}, link2: {kp: 3, ki: 0, kd: 0.3}}
  feedforward: true          # slave only: u += J Ra/Kt * received master acceleration
log: {flush_ms: 100}
