<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 profile: machines on one LAN segment, discovery and data over multicast.
  Pin the interface: where a host or namespace has a second interface (a TAP without carrier,
  a docker bridge) Cyclone may pick it and discovery then fails silently. Replace eth0 with
  the interface that faces the other machine (name= or address=).
  Equivalent: dds.profile: lan, dds.interface: eth0.
-->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>
      </Interfaces>
      <AllowMulticast>default</AllowMulticast>
    </General>
  </Domain>
</CycloneDDS>
