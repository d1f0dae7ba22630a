<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS 2.x participant profile for talking to `stamo serve` (Cyclone DDS) on loopback.

     Use: FASTRTPS_DEFAULT_PROFILES_FILE=examples/fastdds/profile.xml your_fastdds_program
     (docs/service.md, "Other DDS vendors").

     Cyclone disables multicast on `lo`, so discovery there is unicast only. The initial peer
     127.0.0.1 has no port on purpose: Fast DDS then sends its discovery to the well-known
     unicast ports of participant indices 0 .. maxInitialPeersRange-1 of the participant's own
     domain (7400 + 250 x domain + 10 + 2 x index, the same formula Cyclone uses), so the one
     profile works for every domain id and no port is listed by hand. 32 covers Cyclone's
     <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex> of the project's loopback
     configuration. Only UDPv4 on 127.0.0.1 (no shared memory, no multicast). For a real
     network, replace 127.0.0.1 by the service hosts' addresses (or use multicast). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>stamo_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="stamo_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>stamo_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
