# Thin roscpp nodes: parameters, topics, timing. No algorithms here.

# hwall_add_node(<name> <source> <libraries>...): a node linked to the given hwall libraries
# and roscpp, built after the messages, in <devel>/lib/<package> where roslaunch and rostest
# find a package's executables.
function(hwall_add_node name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} ${catkin_LIBRARIES})
  target_include_directories(${name} SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  add_dependencies(${name} ${PROJECT_NAME}_generate_messages_cpp)
  set_target_properties(${name} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  hwall_set_warnings(${name})
endfunction()

hwall_add_node(hwall_map_node map_node.cpp hwall_core)

# The haptic controller at the robot's state rate. std_srvs (~reset_fault) is header-only.
find_package(std_srvs REQUIRED)
hwall_add_node(hwall_controller_node controller_node.cpp hwall_core)
target_include_directories(hwall_controller_node SYSTEM PRIVATE ${std_srvs_INCLUDE_DIRS})

# The depth-camera tracker (hwall_tracking, PCL); the camera's pose from tf2_ros.
find_package(tf2_ros REQUIRED)
hwall_add_node(hwall_tracker_node tracker_node.cpp hwall_tracking hwall_core ${tf2_ros_LIBRARIES})
target_include_directories(hwall_tracker_node SYSTEM PRIVATE ${tf2_ros_INCLUDE_DIRS})

if(TARGET hwall_sim)
  # The rig simulated in DART (hwall_sim), on its own /clock.
  hwall_add_node(hwall_sim_node sim_node.cpp hwall_sim hwall_core)
  # The scripted stand-in for the VR side (sessions/*.yaml), fed by the simulator's truth.
  hwall_add_node(hwall_target_source_node target_source_node.cpp hwall_sim hwall_core)
endif()
