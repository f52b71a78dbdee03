<?xml version="1.0" encoding="UTF-8"?>
<!-- The Fast DDS profile of every process the suite runs (test/conftest.py sets it through
     FASTRTPS_DEFAULT_PROFILES_FILE, unless the caller chose one: test/helpers/dds.py).
     Two timings of the defaults cost the suite seconds per test, nothing else differs
     (QoS still comes from ROS; domain ids and localhost discovery from conftest.py):

     * leaseAnnouncement 3 s -> 0.25 s: a participant announces itself 5 times in its first
       0.5 s, then every 3 s, and an older participant does not answer a new one's
       announcement, so a process that is up only after the test's own participant's first
       0.5 s (any node or player subprocess: ~1 s to start) learnt of it up to 3 s later
       (measured: play's first message 3.7 s after its start, 2.2 s with this profile).
     * writer heartbeatPeriod 3 s -> 50 ms: a reliable reader acknowledges on a heartbeat,
       so Publisher.wait_for_all_acked after the last message (play, the helpers'
       publishers) took up to 3 s (play of 150 messages "in 3.01 s" -> 0.06 s). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="tire_traction_tests_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <publisher profile_name="tire_traction_tests_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
