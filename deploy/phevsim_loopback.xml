<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The phevsim default participant written as a Fast DDS profile (services/dds_setup.cpp
  builds the same in code, so no XML is needed): shared memory plus UDPv4 bound to
  127.0.0.1 only, discovery by initial peers on 127.0.0.1, lease 2 s.
  Use:  PHEVSIM_DDS_XML=deploy/phevsim_loopback.xml [PHEVSIM_DDS_PROFILE=phevsim_participant] phevsim ...
  A multi-host deployment copies this profile and names its own interfaces and peers
  (or a Discovery Server); topic QoS always comes from the code (docs/dds-interface.md).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>phevsim_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>phevsim_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="phevsim_participant">
      <rtps>
        <userTransports>
          <transport_id>phevsim_shm</transport_id>
          <transport_id>phevsim_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>400000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
