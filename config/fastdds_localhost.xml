<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS on loopback only: nothing binds or sends to an address but 127.0.0.1.
  What ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST does (discovery by unicast to 127.0.0.1, no
  multicast), with transports of its own: UDPv4 allowed on 127.0.0.1 only, and shared memory.
  Use it with the range SYSTEM_DEFAULT (in LOCALHOST, rmw_fastrtps appends an unrestricted
  UDPv4 transport that binds 0.0.0.0 and every interface):
    export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds_localhost.xml  # Jazzy, Fast DDS 2.x
    export FASTDDS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds_localhost.xml   # Kilted, Fast DDS 3.x
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  (one of the first two, for your distro; scripts/ros_env.sh does this). One file for both:
  Fast DDS 2.14 and 3.x both read this namespace and interfaceWhiteList.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
        <transport_descriptor>
            <transport_id>lbcs_loopback_udp</transport_id>
            <type>UDPv4</type>
            <!-- Participants per domain that discovery reaches (rmw_fastrtps' LOCALHOST value). -->
            <maxInitialPeersRange>32</maxInitialPeersRange>
            <interfaceWhiteList>
                <address>127.0.0.1</address>
            </interfaceWhiteList>
        </transport_descriptor>
        <transport_descriptor>
            <transport_id>lbcs_shm</transport_id>
            <type>SHM</type>
        </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lbcs_localhost" is_default_profile="true">
        <rtps>
            <builtin>
                <!-- Every participant re-announces itself (DATA(p)) every 0.25 s instead of Fast
                     DDS' 3 s. A new participant learns of those already running only from such an
                     announcement: their direct answer to its first one comes back before it listens
                     (Fast DDS announces, then registers its receivers; 2.14 does not even send that
                     answer: its best-effort SPDP writer is synchronous), and its later initial
                     announcements are only updates to them. With 3 s a node waited up to 3 s
                     (1.5 s on average, per peer) before its first message; the cost is 4 small
                     datagrams a second to each of the 32 loopback ports. -->
                <discovery_config>
                    <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
                </discovery_config>
                <!-- A unicast locator and no multicast one: no multicast socket at all. -->
                <metatrafficUnicastLocatorList>
                    <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
                </metatrafficUnicastLocatorList>
                <initialPeersList>
                    <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
                </initialPeersList>
            </builtin>
            <userTransports>
                <transport_id>lbcs_loopback_udp</transport_id>
                <transport_id>lbcs_shm</transport_id>
            </userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
        </rtps>
    </participant>
</profiles>
