<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile of the test processes that wait for their reliable messages to be
     acknowledged before they exit (tire-traction play, test/helpers/bag_publisher.py, ...;
     test/helpers/dds.py FAST_ACKS): a reader acknowledges on a writer's heartbeat, sent
     every 3 s by default, so Publisher.wait_for_all_acked after the last message took up to
     3 s (measured: play of 150 messages "in 3.01 s", 0.06 s with this profile).  Heartbeats
     every 50 ms; nothing else differs from the defaults (QoS still comes from ROS). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="tire_traction_tests_fast_acks" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
