# The install space (catkin_make install, catkin build with an install space, colcon build):
# the nodes, the Python nodes, and the data the launch files name through $(find hwall).
# The messages and hwall_py install themselves (generate_messages, catkin_python_setup), and
# _core next to hwall_py (cpp/python). The core libraries are static: nothing to install.
foreach(_hwall_node hwall_map_node hwall_controller_node hwall_tracker_node hwall_sim_node
                    hwall_target_source_node)
  if(TARGET ${_hwall_node})
    install(TARGETS ${_hwall_node} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()
endforeach()
# catkin_install_python points the shebang at the build's Python (the system's python3).
catkin_install_python(PROGRAMS scripts/hwall_rviz_markers scripts/hwall_unity_bridge
                               scripts/hwall_vr_node scripts/hwall_virtual_user
                               scripts/hwall_target_script scripts/hwall_camera_pose scripts/hwall_view
                      DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch_ros1 description maps scenarios scenes sessions tours
        DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
