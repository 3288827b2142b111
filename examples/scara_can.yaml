# The SCARA teleoperator with the SLAVE arm behind two CANopen CiA 402 servo drives on a CAN bus
# (docs/devices.md), in cyclic synchronous torque mode: the scheme's motor-volt commands become
# target torques (effort_to_Nm defaults to the identified motor's Kt/Ra = 0.0622 N*m/V).
# Without hardware, a virtual bus and the simulated drives (SCARA joint models) stand in:
#   sudo ip link add dev vcan0 type vcan && sudo ip link set vcan0 up
#   build/bin/teleop-candrive --interface vcan0 --node 1:0 --node 2:1 --counts-per-rad 1000 --rated-torque-Nm 2 &
#   build/bin/teleop run examples/scara_can.yaml --out runs/scara_can
# On a kernel without CAN (no vcan), run it inside the VM: tests/system/vm-run.sh (docs/system-tests.md).
# teleop-candrive stands in for hardware, which never waits for a CPU: give it a higher real-time
# priority than the nodes (80) when they run SCHED_FIFO on the same cores, e.g. `chrt -f 85 ...`.
# The node stays out of engagement (device not ready) until both drives are operation enabled;
# heartbeat loss, an EMCY or a drive fault put it in its safe state with the cause in metrics.json.
# With `--state-file drives.state` a killed and restarted teleop-candrive comes back as a drive that
# was cut off the bus: in Fault (EMCY 0x8250, RPDO timeout), and the adapter fault-resets it.
experiment: {name: scara_can, duration_s: 5, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 500, lease_ms: 1000, profile: localhost}  # lenient: TCG stalls
master:
  rate_hz: 200                # in the emulated VM: <= 250 Hz (1 kHz needs ~2.7 ms of vCPU per cycle under TCG: docs/devices.md), 1000 on hardware
  stale_timeout_ms: 500
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.3, 0.2], frequency_hz: 0.5}
slave:
  rate_hz: 200
  stale_timeout_ms: 500
  device:
    kind: can
    plant: scara              # the arm behind the drives (scheme and safety defaults)
    interface: vcan0
    mode: cst                 # csp needs a scheme that commands positions
    sync_period_ms: 5         # one SYNC per slave cycle at 200 Hz
    heartbeat_ms: 200         # drives' heartbeat (0x1017); TCG stalls reach 250 ms on a busy host
    heartbeat_timeout_factor: 2.5  # lost after 500 ms of silence: safe within 3 periods of a kill
    sdo_timeout_ms: 500       # generous: the emulated VM stalls processes for 100 ms and more
    start_timeout_ms: 10000
    nodes:
      - {id: 1, joint: 0, counts_per_rad: 1000, rated_torque_Nm: 2}
      - {id: 2, joint: 1, counts_per_rad: 1000, rated_torque_Nm: 2}
scheme:
  kind: pid_coupling
  gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}
log: {flush_ms: 100}
