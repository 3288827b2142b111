# The two-host topology in containers: master and slave on two networks joined only by the
# emulator in link mode (every Ethernet frame between them crosses teleop-netem), plus a sweep.
#   podman-compose -p teleop -f deploy/container/compose.yaml up master netem slave   (or docker compose)
#   podman-compose -p teleop -f deploy/container/compose.yaml run --rm sweep
# Every service ends by itself: the nodes after the experiment (10 s + discovery), the emulator
# after --duration 30. Name the three services: podman-compose 1.0 ignores `profiles`.
# (No fixed addresses: podman-compose 1.0 (Debian 12) cannot set them; discovery is by multicast
# and the routes and the emulator's interfaces are found by subnet.)
# Results land in the volume `runs` (/runs in every service): runs/compose/master.json has rtt_ms.
# Master and slave each sit on their own network (mside, sside); the emulator is on both and
# forwards frames between them. The nodes talk over an address of their own, 10.78.0.1/24 and
# 10.78.0.2/24 (TELEOP_ADDR: the entrypoint adds it as root, then drops to the user teleop), one
# subnet across the two networks that only the emulator joins.
# tests/cluster/container_test.sh runs exactly these service commands.
x-teleop: &teleop
  image: ${TELEOP_IMAGE:-localhost/teleop:latest}
  build: {context: ../.., dockerfile: deploy/container/Containerfile}
  volumes: ["runs:/runs"]
  ulimits: {rtprio: 99}        # SCHED_FIFO for the non-root user (see the Containerfile)
  cap_add: [SYS_NICE]

services:
  slave:
    <<: *teleop
    user: "0"                  # the entrypoint adds the routes, then runs as teleop
    cap_add: [SYS_NICE, NET_ADMIN]
    networks: [sside]
    environment: {TELEOP_ADDR: 10.78.0.2/24}
    command: ["teleop-slave", "--config", "/opt/teleop/examples/scara_pid.yaml", "--out", "/runs/compose",
              "--set", "experiment.duration_s=10", "--set", "dds.profile=lan", "--set", "dds.interface=10.78.0.2",
              "--set", "network.mode=link"]
  netem:
    <<: *teleop
    cap_add: [SYS_NICE, NET_RAW]
    networks: [mside, sside]
    environment: {TELEOP_LINK_SUBNETS: "10.78.1.0/24 10.78.2.0/24"}
    command: ["teleop-netem", "--netem-m2s", "delay 50ms", "--netem-s2m", "delay 50ms", "--duration", "30",
              "--out", "/runs/compose"]
  master:
    <<: *teleop
    user: "0"
    cap_add: [SYS_NICE, NET_ADMIN]
    depends_on: [slave, netem]
    networks: [mside]
    environment: {TELEOP_ADDR: 10.78.0.1/24}
    command: ["teleop-master", "--config", "/opt/teleop/examples/scara_pid.yaml", "--out", "/runs/compose",
              "--set", "experiment.duration_s=10", "--set", "dds.profile=lan", "--set", "dds.interface=10.78.0.1",
              "--set", "network.mode=link"]
  sweep:                       # the example delay sweep in virtual time: --profile sweep
    <<: *teleop
    profiles: [sweep]
    network_mode: none
    command: ["teleop", "sweep", "/opt/teleop/examples/sweep_scara_delay.yaml", "--out", "/runs/sweep", "--jobs", "2"]

networks:
  mside:
    internal: true
    ipam: {config: [{subnet: 10.78.1.0/24}]}
  sside:
    internal: true
    ipam: {config: [{subnet: 10.78.2.0/24}]}

volumes:
  runs: {}
