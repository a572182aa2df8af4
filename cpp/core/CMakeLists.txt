# hwall_core: the algorithms (robot model, reachability map, estimation, control), no ROS.
# It links no ROS library either: URDF comes in through urdfdom (see model/urdf_to_kdl.hpp).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
# libcrypto's SHA-256: a map's identity is the hash of its URDF (map/map_identity.hpp).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

# Sources are globbed so that a new algorithm file is one file, not two edits.
file(GLOB_RECURSE HWALL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(hwall_core ${HWALL_CORE_SOURCES})
target_include_directories(hwall_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hwall_core
  PUBLIC Eigen3::Eigen ${orocos_kdl_LIBRARIES}
  PRIVATE ${urdfdom_LIBRARIES} nlohmann_json::nlohmann_json ZLIB::ZLIB OpenSSL::Crypto)
target_include_directories(hwall_core SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS}
  PRIVATE ${urdfdom_INCLUDE_DIRS})
hwall_set_warnings(hwall_core)
