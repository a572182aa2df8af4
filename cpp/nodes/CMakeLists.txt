# Thin roscpp nodes: parameters, topics, timing. No algorithms here.
add_executable(hwall_map_node map_node.cpp)
target_link_libraries(hwall_map_node PRIVATE hwall_core ${catkin_LIBRARIES})
target_include_directories(hwall_map_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
add_dependencies(hwall_map_node ${PROJECT_NAME}_generate_messages_cpp)
# roslaunch and rostest find a package's executables in <devel>/lib/<package>.
set_target_properties(hwall_map_node PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
hwall_set_warnings(hwall_map_node)

# The rig simulated in DART (hwall_sim), on its own /clock.
if(TARGET hwall_sim)
  add_executable(hwall_sim_node sim_node.cpp)
  target_link_libraries(hwall_sim_node PRIVATE hwall_sim hwall_core ${catkin_LIBRARIES})
  target_include_directories(hwall_sim_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  add_dependencies(hwall_sim_node ${PROJECT_NAME}_generate_messages_cpp)
  set_target_properties(hwall_sim_node PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  hwall_set_warnings(hwall_sim_node)
endif()

# The haptic controller at the robot's state rate. std_srvs (~reset_fault) is header-only.
find_package(std_srvs REQUIRED)
add_executable(hwall_controller_node controller_node.cpp)
target_link_libraries(hwall_controller_node PRIVATE hwall_core ${catkin_LIBRARIES})
target_include_directories(hwall_controller_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS} ${std_srvs_INCLUDE_DIRS})
add_dependencies(hwall_controller_node ${PROJECT_NAME}_generate_messages_cpp)
set_target_properties(hwall_controller_node PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
hwall_set_warnings(hwall_controller_node)

# The scripted stand-in for the VR side (sessions/*.yaml), fed by the simulator's truth.
if(TARGET hwall_sim)
  add_executable(hwall_target_source_node target_source_node.cpp)
  target_link_libraries(hwall_target_source_node PRIVATE hwall_sim hwall_core ${catkin_LIBRARIES})
  target_include_directories(hwall_target_source_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  add_dependencies(hwall_target_source_node ${PROJECT_NAME}_generate_messages_cpp)
  set_target_properties(hwall_target_source_node PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  hwall_set_warnings(hwall_target_source_node)
endif()
