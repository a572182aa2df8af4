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
list(FILTER HWALL_CORE_SOURCES EXCLUDE REGEX "/src/tracking/")  # hwall_tracking's (below)
add_library(hwall_core ${HWALL_CORE_SOURCES})
target_include_directories(hwall_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hwall_core
  PUBLIC Eigen3::Eigen ${orocos_kdl_LIBRARIES}
  PRIVATE ${urdfdom_LIBRARIES} nlohmann_json::nlohmann_json ZLIB::ZLIB OpenSSL::Crypto)
target_include_directories(hwall_core SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS}
  PRIVATE ${urdfdom_INCLUDE_DIRS})
hwall_set_warnings(hwall_core)

# hwall_tracking: the depth-camera tracker (hand and head from a cloud), on PCL. A library of
# its own so that PCL stays out of hwall_core and of everything that links only that.
# Debian's PCLConfig finds VTK for segmentation (through 2d), and VTK's config needs MPI's
# imported target MPI::MPI_C (VTK::mpi): found first. Only the PCL libraries used are linked,
# not ${PCL_LIBRARIES} (which would bring VTK and Qt).
enable_language(C)  # FindMPI looks for MPI_C with the C compiler
find_package(MPI COMPONENTS C QUIET)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters search kdtree segmentation sample_consensus)
file(GLOB HWALL_TRACKING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/tracking/*.cpp)
add_library(hwall_tracking ${HWALL_TRACKING_SOURCES})
target_include_directories(hwall_tracking PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_include_directories(hwall_tracking SYSTEM PUBLIC ${PCL_INCLUDE_DIRS} PRIVATE ${urdfdom_INCLUDE_DIRS})
target_compile_definitions(hwall_tracking PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(hwall_tracking PUBLIC Eigen3::Eigen ${PCL_COMMON_LIBRARIES} ${PCL_FILTERS_LIBRARIES}
  ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES} ${PCL_SAMPLE_CONSENSUS_LIBRARIES}
  PRIVATE ${urdfdom_LIBRARIES})
hwall_set_warnings(hwall_tracking)
