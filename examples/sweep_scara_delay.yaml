# Delay sweep of the SCARA PID coupling (Cahyadi et al., IJRA 2012): the same experiment at one-way
# delays from 0 to 1.5 s, both directions, 30 s each, in virtual time.
#   build/bin/teleop sweep examples/sweep_scara_delay.yaml --out runs/sweep_scara_delay --jobs 2
#   build/bin/teleop report runs/sweep_scara_delay
# Format: docs/sweeps.md. Add --live to run every point as real processes (one at a time, 8 x 30 s).
base: scara_pid.yaml
set:
  experiment.duration_s: 30
  # The operator moves at 0.25 Hz here (the base file: 0.5 Hz). Tracking error is measured at the
  # same instant, and for a periodic motion a pure delay d alone gives an error that is periodic in
  # d: at 0.5 Hz it peaks at d = 1 s (half a period) and falls again by 1.5 s, hiding the trend.
  # With a 4 s period the whole range 0-1.5 s stays below half a period.
  master.operator.frequency_hz: 0.25
  # Samples arrive up to 1.5 s late but steadily (one per ms): stale means none for 2 s. The DDS
  # deadline/lease watch the link between the processes (live runs), so they get the same slack.
  master.stale_timeout_ms: 2000
  slave.stale_timeout_ms: 2000
  dds.deadline_ms: 2000
  dds.lease_ms: 3000
axes:
  - name: one_way_delay_ms
    values: [0, 100, 250, 500, 750, 1000, 1250, 1500]
    set:
      network.m2s: "delay {}ms"
      network.s2m: "delay {}ms"
