<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a depth camera and the corrector on one machine.

  Fast DDS's default shared-memory segment is 512 KB: a 512x424 16UC1 depth image (434 KB)
  and its body index (217 KB) do not fit together, and on the best-effort (sensor-data)
  inputs over a third of the frames are lost before any node sees them. This profile gives
  the shared-memory transport a 16 MB segment.

  UDP is kept for discovery and restricted to the loopback interface, so nothing leaves this
  machine. To talk to other machines, add their interface addresses to interfaceWhiteList
  (or remove the list).

  Use it in every process of the pipeline (driver, tracker, corrector):
    export FASTRTPS_DEFAULT_PROFILES_FILE=<path to this file>
  `make run`, `make demo` and `make test` set it when it is not set already.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>kinhand_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>kinhand_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="kinhand_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>kinhand_shm</transport_id>
        <transport_id>kinhand_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
