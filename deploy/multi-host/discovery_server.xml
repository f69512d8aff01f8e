<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The phevsim Discovery Server profile, a template: discovery_server.sh puts the
  server's address in place of SERVER_IP and hands it to `fast-discovery-server -x`
  (whose -i, -l and -p set the server id, GUID prefix 44.53.<id>.5f.45.50.52.4f.53.49.4d.41,
  and the listening address and port).
  - UDPv4 only, white-listed to SERVER_IP. Without the white list the server would
    "optimise" clients on its own host (the farm and its logger next to the server) by
    sending to 127.0.0.1, where a phevsim client bound to PHEVSIM_DDS_INTERFACE does not
    listen: they would never be discovered. No shared memory, like the phevsim clients
    (services/dds_setup.h).
  - Participant lease 2 s, announced every 0.4 s (the phevsim values): a client that
    dies is dropped after 2 s, not Fast DDS' default 20 s.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>phevsim_ds_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>SERVER_IP</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="phevsim_discovery_server" is_default_profile="true">
      <rtps>
        <name>phevsim-discovery-server</name>
        <userTransports>
          <transport_id>phevsim_ds_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>400000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
