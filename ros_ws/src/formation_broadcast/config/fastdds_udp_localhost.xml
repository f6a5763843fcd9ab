<?xml version="1.0" encoding="UTF-8" ?>
<!-- UDPv4 on the loopback only, no shared memory: a SIGKILLed process can leave a shared-memory
     port locked and block every writer that pushes into it for seconds (docs/RELIABILITY.md).
     Discovery by unicast to 127.0.0.1 (initial peers), so nothing leaves the host. Used with
     ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET: with LOCALHOST, rmw_fastrtps replaces these transports. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>omni_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>64</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="omni_formation_udp_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>omni_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
