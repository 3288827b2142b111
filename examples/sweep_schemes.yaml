# Scheme-by-delay study for the micromanipulation contact task (PHANToM master, piezo MMS slave,
# examples/mms_passivity.yaml: approach, press 4-9 s against the object at 20 um, retreat): the three
# schemes with their defaults, one-way delay 0-1 s each way, 12 s each, in virtual time.
#   build/bin/teleop sweep examples/sweep_schemes.yaml --out runs/sweep_schemes --jobs 2
#   build/bin/teleop report runs/sweep_schemes
# stability_map.png: scheme x delay, colour = verdict (metrics.json `stability`: side and rule,
# e.g. contact_bounce on the slave), rms_vs_one_way_delay_ms.png: tracking RMS per scheme.
# docs/schemes.md ("Scheme by delay") reads the numbers.
base: mms_passivity.yaml
set:
  # Samples arrive up to 1 s late but steadily: stale means none for 2 s (as sweep_scara_delay.yaml).
  master.stale_timeout_ms: 2000
  slave.stale_timeout_ms: 2000
  dds.deadline_ms: 2000
  dds.lease_ms: 3000
axes:
  - name: scheme_kind
    values: [passivity, wave, tdpa]
    set:
      scheme: "{kind: {}}"
  - name: one_way_delay_ms
    values: [0, 10, 50, 100, 250, 500, 1000]
    set:
      network.m2s: "delay {}ms"
      network.s2m: "delay {}ms"
