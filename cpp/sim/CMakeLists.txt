# hwall_sim: the DART world of the rig (arm, user, depth camera), no ROS.
find_package(DART 6.12 REQUIRED COMPONENTS utils-urdf CONFIG)
find_package(yaml-cpp REQUIRED)  # scenario files of the simulated user

file(GLOB_RECURSE HWALL_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(hwall_sim ${HWALL_SIM_SOURCES})
target_include_directories(hwall_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hwall_sim PUBLIC hwall_core dart dart-utils-urdf PRIVATE yaml-cpp)
hwall_set_warnings(hwall_sim)
