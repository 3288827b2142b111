<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 profile: no multicast (routed networks, containers, Wi-Fi that drops
  multicast); every machine lists the others as unicast peers. ParticipantIndex auto is
  required: a peer is probed on the ports of participant indices 0..MaxAutoParticipantIndex.
  Replace the interface and the peer addresses with your machines (documentation addresses
  from RFC 5737 below). Equivalent: dds.profile: peers, dds.interface, dds.peers.
-->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="192.0.2.10"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="192.0.2.10"/>
        <Peer address="192.0.2.11"/>
        <Peer address="192.0.2.12"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
