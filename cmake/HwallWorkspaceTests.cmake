# The rostests and the pytest suite in a catkin or colcon workspace (tests/CMakeLists.txt
# registers the gtests). Each runs in the devel space's environment (catkin's env.sh), as
# scripts/run-tests runs them in the Makefile's build.
find_package(rostest REQUIRED)

# The rostests' fixtures (tests/ros/make_fixtures.py: the ball maps, a long-tool URDF) need
# hwall_py._core; every .test file takes their folder as fixtures:=.
if(HWALL_HAS_PYTHON_MODULE)
  set(_hwall_fixtures ${CMAKE_BINARY_DIR}/test-data)
  add_custom_target(hwall_rostest_fixtures
    COMMAND ${CATKIN_ENV} ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/ros/make_fixtures.py ${_hwall_fixtures}
    DEPENDS _core
    VERBATIM)
  add_dependencies(hwall_rostest_fixtures ${PROJECT_NAME}_generate_messages)
  add_dependencies(tests hwall_rostest_fixtures)
  file(GLOB _hwall_rostests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/ros/*.test)
  foreach(_hwall_rostest ${_hwall_rostests})
    add_rostest(${_hwall_rostest} ARGS fixtures:=${_hwall_fixtures}
                DEPENDENCIES hwall_rostest_fixtures)
  endforeach()
else()
  message(WARNING "hwall: the rostests are not registered: their fixtures and the Python nodes "
                  "need hwall_py._core (see the pybind11 warning above)")
endif()

# The pytest suite needs the Python packages of pyproject.toml (casadi, Pinocchio, ...), which
# a ROS workspace's python3 may not have: registered only where they import.
execute_process(COMMAND ${PYTHON_EXECUTABLE} -c "import pytest, casadi, pinocchio, adam, viser, yourdfpy"
                RESULT_VARIABLE _hwall_pytest_rc OUTPUT_QUIET ERROR_QUIET)
if(HWALL_HAS_PYTHON_MODULE AND _hwall_pytest_rc EQUAL 0)
  catkin_run_tests_target("pytest" "tests_python" "pytest-tests_python.xml"
    COMMAND "${PYTHON_EXECUTABLE} -m pytest ${PROJECT_SOURCE_DIR}/tests/python -q -p no:cacheprovider --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-tests_python.xml"
    DEPENDENCIES _core)
else()
  message(STATUS "hwall: the pytest suite (tests/python) is not registered: ${PYTHON_EXECUTABLE} "
                 "lacks pytest or the packages of pyproject.toml (pip install -e '.[dev]'; "
                 "`make test` runs it in the project's .venv)")
endif()

# The rostests one at a time and after the gtests and the pytest suite, as scripts/run-tests
# runs them in the Makefile's build. Each rostest runs the simulator and the nodes on wall-clock
# deadlines (the simulated Kinect at real time, the tracker's 0.3 s track timeout): beside
# another rostest or the gtests on a small machine they starve. `catkin_make run_tests` and
# `catkin test` run catkin's run_tests targets with make -j<cores>, so each rostest's hidden
# run target (what run_tests builds) waits for the one before; under ctest (`colcon test`, with
# or without -j) the rostests run alone (RUN_SERIAL). A rostest run on its own
# (run_tests_hwall_rostest_<name>) is not chained.
get_property(_hwall_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
set(_hwall_before "")
foreach(_hwall_group gtest pytest)
  if(TARGET _run_tests_${PROJECT_NAME}_${_hwall_group})
    list(APPEND _hwall_before _run_tests_${PROJECT_NAME}_${_hwall_group})
  endif()
endforeach()
foreach(_hwall_target ${_hwall_targets})
  if(_hwall_target MATCHES "^_run_tests_${PROJECT_NAME}_rostest_.")
    if(_hwall_before)
      add_dependencies(${_hwall_target} ${_hwall_before})
    endif()
    set(_hwall_before ${_hwall_target})
  endif()
endforeach()
get_property(_hwall_ctests DIRECTORY PROPERTY TESTS)
foreach(_hwall_ctest ${_hwall_ctests})
  if(_hwall_ctest MATCHES "^_ctest_${PROJECT_NAME}_rostest_")
    set_tests_properties(${_hwall_ctest} PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()
