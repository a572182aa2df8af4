# One build for all of hwall: the ROS-free core, the DART simulator, the Python module
# hwall_py._core, this package's ROS 1 messages and nodes, the gtests and the benchmarks.
# The Makefile drives it (`make build`); scikit-build-core (pyproject.toml) builds only the
# core and the Python module (SKBUILD is set then).
cmake_minimum_required(VERSION 3.16)
project(hwall VERSION 0.1.0 LANGUAGES CXX)

if(SKBUILD)
  set(_hwall_full OFF)
else()
  set(_hwall_full ON)
endif()
option(HWALL_BUILD_PYTHON "Build the pybind11 module hwall_py._core" ON)
option(HWALL_BUILD_SIM "Build the DART simulator library" ${_hwall_full})
option(HWALL_BUILD_ROS "Build the ROS 1 messages and nodes (catkin)" ${_hwall_full})
option(HWALL_BUILD_TESTS "Build the gtests" ${_hwall_full})
option(HWALL_BUILD_BENCH "Build the C++ benchmarks" ${_hwall_full})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HwallWarnings)

add_subdirectory(cpp/core)
if(HWALL_BUILD_SIM)
  add_subdirectory(cpp/sim)
endif()
if(HWALL_BUILD_PYTHON)
  add_subdirectory(cpp/python)
endif()
if(HWALL_BUILD_ROS)
  # catkin must be found from the top-level project so that the devel space lands in
  # ${CMAKE_BINARY_DIR}/devel and roslaunch/rostest find this package there.
  include(HwallCatkin)
  add_subdirectory(cpp/nodes)
endif()
if(HWALL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HWALL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
