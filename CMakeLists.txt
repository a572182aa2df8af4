# One build for all of hwall: the ROS-free core, the DART simulator, the Python module
# hwall_py._core, this package's ROS 1 messages and nodes, the gtests and the benchmarks.
# Three drivers: the Makefile (`make build`: a standalone build in build/, its own devel
# space), a catkin or colcon workspace (catkin_make, catkin build, colcon build: this folder
# is one package in <ws>/src, docs/building.md), and scikit-build-core (pyproject.toml), which
# builds only the core and the Python module (SKBUILD is set then).
cmake_minimum_required(VERSION 3.16)
project(hwall VERSION 0.1.0 LANGUAGES CXX)

# A workspace build: catkin_make adds this folder as a subdirectory of the workspace's
# CMakeLists; catkin build passes the package's devel prefix; colcon passes
# CATKIN_INSTALL_INTO_PREFIX_ROOT. The Makefile's standalone build does none of these.
if(NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR OR DEFINED CATKIN_DEVEL_PREFIX
   OR DEFINED CATKIN_INSTALL_INTO_PREFIX_ROOT)
  set(HWALL_IN_WORKSPACE ON)
else()
  set(HWALL_IN_WORKSPACE OFF)
endif()

if(SKBUILD)
  set(_hwall_full OFF)
else()
  set(_hwall_full ON)
endif()
# In a workspace the tests follow catkin's switch (CATKIN_ENABLE_TESTING, on by default) and
# the benchmarks are off (`make bench` is the way to run them).
set(_hwall_tests ${_hwall_full})
set(_hwall_bench ${_hwall_full})
if(HWALL_IN_WORKSPACE)
  if(DEFINED CATKIN_ENABLE_TESTING AND NOT CATKIN_ENABLE_TESTING)
    set(_hwall_tests OFF)
  endif()
  set(_hwall_bench OFF)
endif()
option(HWALL_BUILD_PYTHON "Build the pybind11 module hwall_py._core" ON)
option(HWALL_BUILD_SIM "Build the DART simulator library" ${_hwall_full})
option(HWALL_BUILD_ROS "Build the ROS 1 messages and nodes (catkin)" ${_hwall_full})
option(HWALL_BUILD_TESTS "Build the gtests" ${_hwall_tests})
option(HWALL_BUILD_BENCH "Build the C++ benchmarks" ${_hwall_bench})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# hwall's libraries are static in every build (catkin's set-up turns BUILD_SHARED_LIBS on in a
# workspace): linked into the nodes, the module and the tests; an install space needs none.
set(BUILD_SHARED_LIBS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HwallWarnings)

add_subdirectory(cpp/core)
if(HWALL_BUILD_SIM)
  add_subdirectory(cpp/sim)
endif()
if(HWALL_BUILD_ROS)
  # catkin must be found from the top-level project so that the devel space lands in
  # ${CMAKE_BINARY_DIR}/devel and roslaunch/rostest find this package there. Before the
  # Python module: in a workspace _core goes to the devel space's hwall_py.
  include(HwallCatkin)
endif()
if(HWALL_BUILD_PYTHON)
  add_subdirectory(cpp/python)
endif()
if(HWALL_BUILD_ROS)
  add_subdirectory(cpp/nodes)
  include(HwallInstall)
endif()
if(HWALL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HWALL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
