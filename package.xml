<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- Every dependency by its rosdep key (docs/building.md has the rosdep install command). DART has no key in rosdep's base.yaml: deps/rosdep.yaml defines
     libdart-all-dev (add it to rosdep's sources as docs/building.md says). pybind11-dev is
     Debian 12's 2.10, older than the 2.12 the Python module needs: cpp/python/CMakeLists.txt
     finds a pip-installed one, or builds without the module and says so. -->
<package format="3">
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
  <buildtool_depend condition="$ROS_PYTHON_VERSION == 3">python3-setuptools</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <!-- ROS: the nodes' messages, services, tf and the Python nodes -->
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>std_srvs</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>  <!-- session.launch record:=true -->
  <exec_depend>rviz</exec_depend>    <!-- session.launch rviz:=true -->

  <!-- The core (robot model, maps, control), the tracker and the simulator -->
  <depend>eigen</depend>
  <depend>liborocos-kdl-dev</depend>
  <depend>liburdfdom-dev</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>zlib</depend>
  <depend>libssl-dev</depend>        <!-- SHA-256 of the URDF: the map's identity -->
  <depend>libpcl-all-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>libdart-all-dev</depend>   <!-- deps/rosdep.yaml -->
  <build_depend>pybind11-dev</build_depend>

  <!-- hwall_py in the ROS nodes (Debian's python3) -->
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>

  <!-- Tests: gtest, rostest (RViz's headless test under Xvfb), pytest; kdl_parser is the
       reference test_urdf_to_kdl compares hwall's URDF converter to. -->
  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>kdl_parser</test_depend>
  <test_depend>xvfb</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>
</package>
