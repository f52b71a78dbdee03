<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tire_traction</name>
  <version>0.2.0</version>
  <description>
    Tractive performance of agricultural drive tyres on deformable soil: a
    pressure-sinkage / Mohr-Coulomb / Janosi-Hanamoto traction model (gross and
    net traction, rolling resistance, tractive efficiency over slip), an rclpy
    node that estimates slip and traction online from wheel speed, ground speed
    and drawbar force, and rosbag2 (MCAP) replay, calibration and playback tools.
  </description>
  <maintainer email="tire_traction@example.com">tire_traction maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages imported by the node, the player and the launch file -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python packages: rosdep keys of ros/rosdistro rosdep/python.yaml (checked by
       test/test_packaging.py).  mcap-ros2-support (pip) pulls mcap, which pulls zstandard
       and lz4; python3-rosbags-pip is rosbags from pip. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pyproj</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- tire_traction.schemas.validate only (the tests); the commands do not need it -->
  <test_depend>python3-jsonschema</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
