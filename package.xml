<?xml version="1.0"?>
<package format="2">
  <name>hwall</name>
  <version>0.1.0</version>
  <description>
    Encountered-type haptic display for room-scale VR: a torque-sensing KUKA LBR iiwa 7 R800
    places a board where the user's hand will touch a virtual wall, using per-plane
    reachability maps.
  </description>
  <maintainer email="hwall@example.org">hwall developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>std_srvs</depend>
  <exec_depend>message_runtime</exec_depend>
  <test_depend>rostest</test_depend>
</package>
