<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of a graph split across two hosts (trms run's part and peer options):
  the writer settings of config/fastdds.xml (its comment says why), with UDPv4 as the only
  transport. Shared memory cannot cross hosts, and where the two "hosts" are network namespaces
  of one machine (the two-host test) it would cross them behind the network's back: with UDP
  only, every message between the two sides goes over the link.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>trms_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <data_writer profile_name="trms_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>20000000</nanosec>
        </nackSupressionDuration>
      </times>
    </data_writer>
    <participant profile_name="trms_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>trms_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
