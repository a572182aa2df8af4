# Every tests/cpp/test_*.cpp is its own gtest executable. The Makefile's build registers each
# test with ctest (gtest_discover_tests; scripts/run-tests runs the suites). A catkin or colcon
# workspace registers them with catkin instead (CATKIN_ENABLE_TESTING): the gtests, the
# rostests in tests/ros and, where the build's Python has its packages, the pytest suite, so
# that `catkin_make run_tests`, `catkin test` and `colcon test` run them (docs/building.md).
find_package(GTest REQUIRED)
include(GoogleTest)
# ROS's kdl_parser, only as the reference that test_urdf_to_kdl compares hwall's converter to.
find_package(kdl_parser REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB HWALL_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/test_*.cpp)
foreach(test_source ${HWALL_CPP_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  if(HWALL_IN_WORKSPACE)
    # catkin's convention: built by the `tests` target, which run_tests builds first.
    add_executable(${test_name} EXCLUDE_FROM_ALL ${test_source})
    add_dependencies(tests ${test_name})
  else()
    add_executable(${test_name} ${test_source})
  endif()
  target_link_libraries(${test_name} PRIVATE hwall_core GTest::gtest_main nlohmann_json::nlohmann_json)
  # Out of catkin's devel/lib/hwall, where roslaunch looks for the package's executables.
  set_target_properties(${test_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(TARGET hwall_sim)
    target_link_libraries(${test_name} PRIVATE hwall_sim)
  endif()
  # The depth-camera tracker's tests (test_tracking_*, test_tracker) link its PCL library.
  if(test_name MATCHES "^test_track" AND TARGET hwall_tracking)
    target_link_libraries(${test_name} PRIVATE hwall_tracking)
  endif()
  if(test_name STREQUAL "test_urdf_to_kdl")
    target_link_libraries(${test_name} PRIVATE ${kdl_parser_LIBRARIES})
    target_include_directories(${test_name} SYSTEM PRIVATE ${kdl_parser_INCLUDE_DIRS})
  endif()
  # Test support shared by tests and benchmarks (hwall/testing/...).
  target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/cpp/testing)
  # The nodes' ROS-free helpers (lock_free_handoff.hpp, control_loop.hpp).
  target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/cpp/nodes)
  target_compile_definitions(${test_name} PRIVATE HWALL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  hwall_set_warnings(${test_name})
  if(HWALL_IN_WORKSPACE)
    catkin_run_tests_target("gtest" ${test_name} "gtest-${test_name}.xml"
      COMMAND "${CMAKE_BINARY_DIR}/tests/${test_name} --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-${test_name}.xml"
      DEPENDENCIES ${test_name})
  else()
    gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endif()
endforeach()

if(HWALL_IN_WORKSPACE)
  include(HwallWorkspaceTests)
endif()
