<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of mlg: every participant of a process that loads this file talks over the
  loopback interface only (UDPv4 on 127.0.0.1, and shared memory between processes of this
  machine). Nothing is bound on 0.0.0.0 or another interface; discovery uses unicast to
  127.0.0.1 (no multicast), so peers on the network can neither discover nor reach the nodes.

  Select it with (see docs/ros_interface.md):
    FASTRTPS_DEFAULT_PROFILES_FILE=<this file> RMW_IMPLEMENTATION=rmw_fastrtps_cpp
  `mlg-sweep-node --loopback` / `mlg-solver-node --loopback` and `mlg demo` set it themselves;
  `python -m mlg_ros.config` prints its path.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>mlg_loopback_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="mlg_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>mlg_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
