<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 profile: everything on this host only (what tests and benchmarks use).
  Use: CYCLONEDDS_URI=file://$PWD/deploy/cyclone/localhost.xml, or dds.profile: localhost
  (teleop::dds::localhost_config_xml generates the same document).
  Measured with 0.10.2 on Linux: lo has no MULTICAST flag, so multicast is off and discovery goes
  to the unicast peer 127.0.0.1; ParticipantIndex auto gives every participant its own port,
  which unicast discovery needs. Up to 21 participants per domain on this host (index 0..20).
  Not expressible in this file (what dds.profile: localhost adds in the nodes): Cyclone 0.10 binds
  its receive sockets to 0.0.0.0 whatever the interface, and teleop's Participant then restricts
  them to lo (SO_BINDTODEVICE, teleop/dds/binding.hpp); and, when the process may, Cyclone's
  threads recv, dq.user, dq.builtins and tev run SCHED_FIFO (Domain/Threads, with
  Internal/MultipleReceiveThreads false; only where SCHED_FIFO is permitted, else Cyclone aborts:
  teleop/dds/threads.hpp). DDS Security: docs/security.md.
-->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
