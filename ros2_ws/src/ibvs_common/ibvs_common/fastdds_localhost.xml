<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the stereo IBVS product.
  - Shared memory with a 16 MiB segment: the default 512 KiB segment drops 640x480 images between processes.
  - UDPv4 restricted to the loopback interface (127.0.0.1), so nothing leaves the machine.
  Point FASTRTPS_DEFAULT_PROFILES_FILE (and FASTDDS_DEFAULT_PROFILES_FILE) at this file;
  ibvs_common.ros_env does it for every entry point.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>ibvs_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <port_queue_capacity>512</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>ibvs_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ibvs_localhost_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>ibvs_shm</transport_id>
          <transport_id>ibvs_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
