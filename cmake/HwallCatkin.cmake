# ROS 1 package setup inside a plain CMake project: messages, services, the Python package
# and the devel space. Debian's ROS installs to /usr; catkin's CMake config is found there
# without setup.bash.
find_package(catkin REQUIRED COMPONENTS
  roscpp message_generation std_msgs geometry_msgs sensor_msgs visualization_msgs
  rosgraph_msgs tf2_msgs)

# setup.py: hwall_py into the devel space (a forwarder to the sources) and the install space.
catkin_python_setup()

add_message_files(DIRECTORY msg FILES
  UserState.msg HapticTarget.msg HapticStatus.msg SimTruth.msg)
add_service_files(DIRECTORY srv FILES QueryReachability.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime roscpp std_msgs geometry_msgs sensor_msgs
                              visualization_msgs rosgraph_msgs tf2_msgs)
