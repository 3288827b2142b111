# The two-host topology in containers: master and slave on two networks joined only by the
# emulator in link mode (every Ethernet frame between them crosses teleop-netem), plus a sweep.
#   podman compose -f deploy/container/compose.yaml up --abort-on-container-exit   (or docker compose)
#   podman compose -f deploy/container/compose.yaml --profile sweep run --rm sweep
# Results land in the volume `runs` (/runs in every service): runs/compose/master.json has rtt_ms.
# The two networks are the halves of 10.78.0.0/24: the nodes' eth0 gets an on-link route to the
# other half (TELEOP_ROUTES, set by the entrypoint as root, which then drops to the user teleop), so
# master and slave talk directly at layer 2 across the emulator, which has no route between them.
# tests/cluster/container_test.sh runs exactly these service commands.
name: teleop

x-teleop: &teleop
  image: localhost/teleop:latest
  build: {context: ../.., dockerfile: deploy/container/Containerfile}
  volumes: ["runs:/runs"]
  ulimits: {rtprio: 99}        # SCHED_FIFO for the non-root user (see the Containerfile)
  cap_add: [SYS_NICE]

services:
  slave:
    <<: *teleop
    user: "0"                  # the entrypoint adds the routes, then runs as teleop
    cap_add: [SYS_NICE, NET_ADMIN]
    networks: {sside: {ipv4_address: 10.78.0.130}}
    environment: {TELEOP_ROUTES: "10.78.0.0/25 224.0.0.0/4"}
    command: ["teleop-slave", "--config", "/opt/teleop/examples/scara_pid.yaml", "--out", "/runs/compose",
              "--set", "experiment.duration_s=10", "--set", "dds.profile=lan", "--set", "dds.interface=eth0",
              "--set", "network.mode=link"]
  netem:
    <<: *teleop
    cap_add: [SYS_NICE, NET_RAW]
    networks:
      mside: {ipv4_address: 10.78.0.3}
      sside: {ipv4_address: 10.78.0.131}
    environment: {TELEOP_LINK_SUBNETS: "10.78.0.0/25 10.78.0.128/25"}
    command: ["teleop-netem", "--netem-m2s", "delay 50ms", "--netem-s2m", "delay 50ms", "--duration", "45",
              "--out", "/runs/compose"]
  master:
    <<: *teleop
    user: "0"
    cap_add: [SYS_NICE, NET_ADMIN]
    depends_on: [slave, netem]
    networks: {mside: {ipv4_address: 10.78.0.2}}
    environment: {TELEOP_ROUTES: "10.78.0.128/25 224.0.0.0/4"}
    command: ["teleop-master", "--config", "/opt/teleop/examples/scara_pid.yaml", "--out", "/runs/compose",
              "--set", "experiment.duration_s=10", "--set", "dds.profile=lan", "--set", "dds.interface=eth0",
              "--set", "network.mode=link"]
  sweep:                       # the example delay sweep in virtual time: --profile sweep
    <<: *teleop
    profiles: [sweep]
    network_mode: none
    command: ["teleop", "sweep", "/opt/teleop/examples/sweep_scara_delay.yaml", "--out", "/runs/sweep", "--jobs", "2"]

networks:
  mside:
    internal: true
    ipam: {config: [{subnet: 10.78.0.0/25}]}
  sside:
    internal: true
    ipam: {config: [{subnet: 10.78.0.128/25}]}

volumes:
  runs: {}
