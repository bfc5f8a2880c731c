<?xml version="1.0" encoding="UTF-8"?>
<!-- The graph's DDS transports (Fast DDS, the default RMW): shared memory between the processes, and UDPv4 on the
     loopback interface only, for discovery. No socket is bound to 0.0.0.0 or to a LAN address, so nothing of the
     graph is reachable from the network; scripts/env.sh points FASTRTPS_DEFAULT_PROFILES_FILE here.
     (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is not used: with it, rmw_fastrtps still binds 0.0.0.0 and the LAN
     address, as `ss -lunp` shows; test/graph/test_network_exposure.py checks a running node's sockets.) -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>merge_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>merge_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="merge_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>merge_shm</transport_id>
          <transport_id>merge_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
