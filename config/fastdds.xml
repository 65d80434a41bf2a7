<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the TRMS graph: the default transports (shared memory, then UDPv4), with
  three changes (docs/performance.md): the shared-memory port health check gives up after 100 ms
  instead of 1000 ms; a writer's nack suppression lasts 20 ms, not 0 (a 0 restarts a timer, and
  wakes the event thread, for every sample to a reader in another process); and its heartbeat
  period is 100 ms, not 3 s (a node that has finished waits for its last messages to be
  acknowledged before it exits; with 3 s the /diagnostics to the launcher took the whole wait).

  Why the health check: a writer that opens the port of another participant checks that the port's listeners are
  alive, and sleeps a third of this timeout between two looks while holding the send path's
  lock. With the default 1000 ms, a publisher stopped for 0.33 s about 2.5 s after a group of
  nodes started: in 13 of 20 runs of a 1 kHz publisher joined by six nodes (test/dds_probe.py),
  and in a realtime rig run, which lost two thirds of a second of control to two such stops.
  With 100 ms: the longest publish in 10 runs was 31 ms, all others under 5 ms.

  `trms run`, the tests and the launch file set FASTRTPS_DEFAULT_PROFILES_FILE to this file for
  every node they start, unless it is already set. With `ros2 run`, export it yourself.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>trms_shm</transport_id>
        <type>SHM</type>
        <healthy_check_timeout_ms>100</healthy_check_timeout_ms>
      </transport_descriptor>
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
          <transport_id>trms_shm</transport_id>
          <transport_id>trms_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
