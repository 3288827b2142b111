# The SCARA experiment of examples/scara_pid.yaml with the slave arm driven through a DAQ card
# (Comedi), as the papers' set-ups were: the joint potentiometers on analog inputs 0 and 1, the motor
# amplifiers on analog outputs 0 and 1. The master stays simulated (operator hand, SCARA model).
# Scales (adjust to the wiring): a potentiometer of 0.3 rad per V (±3 rad over ±10 V); an amplifier
# of gain 1.2 V/V, so the card's ±10 V is the motors' ±12 V supply (scale = 1/1.2 V per motor V).
# Channels, conversion and statuses: docs/daq.md.
#
# On a machine without the card it stops at validation (exit 2: "slave.device.file: '/dev/comedi0'
# does not exist ..."). In the QEMU VM of the system tests (docs/system-tests.md) comedi_test stands
# in for the card: its AI channel n reads back AO channel n, so the "arm" is x = 0.25 rad/V · u.
# That exercises the whole chain (both processes, DDS, the card's I/O) but is no arm: the PID
# coupling with these gains is not stable on it. The system test runs it with gains it is stable
# with, at 100 Hz (the emulated CPU stalls): tests/system/daq/daq_suite.sh, docs/daq.md.
experiment: {name: scara_daq, duration_s: 20, seed: 1}
dds: {domain_id: auto, qos: udp, deadline_ms: 20, lease_ms: 50, profile: localhost}
master:
  rate_hz: 1000
  device: {kind: sim, plant: scara}
  operator: {kind: sine, amplitude_rad: [0.5, 0.3], frequency_hz: 0.5}
slave:
  rate_hz: 1000
  device:
    kind: comedi
    plant: scara
    file: /dev/comedi0
    inputs:
      - {subdevice: 0, channel: 0, range: 0, reference: ground, signal: position, axis: 0, scale: 0.3}
      - {subdevice: 0, channel: 1, range: 0, reference: ground, signal: position, axis: 1, scale: 0.3}
    outputs:
      - {subdevice: 1, channel: 0, range: 0, reference: ground, signal: effort, axis: 0, scale: 0.8333}
      - {subdevice: 1, channel: 1, range: 0, reference: ground, signal: effort, axis: 1, scale: 0.8333}
scheme:
  kind: pid_coupling
  gains: {link1: {kp: 5, ki: 1, kd: 0.8}, link2: {kp: 3, ki: 0.6, kd: 0.2}}
log: {flush_ms: 100}
