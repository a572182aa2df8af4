# hwall_py._core: thin pybind11 bindings over hwall_core.
#
# pybind11 >= 2.12 is needed: Debian 12's 2.10 predates numpy 2, whose array descriptors it
# misreads (item size 0) when a numpy 2 is imported. Where it is looked for, in order:
#   1. pybind11_DIR or CMAKE_PREFIX_PATH (a CMake config package; the Makefile passes the
#      venv's with -Dpybind11_DIR);
#   2. `<python> -m pybind11 --cmakedir` for the build's Python, `python3` on PATH and an
#      activated virtual environment ($VIRTUAL_ENV): a `pip install "pybind11>=2.12"` there.
# Without one, the module is not built, with a warning that says how to get it; the C++
# nodes and the session do not need it, the Python nodes and the map fixtures do.
set(PYBIND11_FINDPYTHON ON)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)

find_package(pybind11 2.12 CONFIG QUIET)
if(NOT pybind11_FOUND)
  set(_hwall_pythons ${Python3_EXECUTABLE})
  find_program(_hwall_path_python3 NAMES python3 NO_CACHE)
  if(_hwall_path_python3)
    list(APPEND _hwall_pythons ${_hwall_path_python3})
  endif()
  if(DEFINED ENV{VIRTUAL_ENV})
    list(APPEND _hwall_pythons "$ENV{VIRTUAL_ENV}/bin/python")
  endif()
  list(REMOVE_DUPLICATES _hwall_pythons)
  foreach(_hwall_python ${_hwall_pythons})
    execute_process(COMMAND ${_hwall_python} -m pybind11 --cmakedir
                    OUTPUT_VARIABLE _hwall_pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE _hwall_rc ERROR_QUIET)
    if(_hwall_rc EQUAL 0 AND EXISTS "${_hwall_pybind11_dir}")
      find_package(pybind11 2.12 CONFIG QUIET PATHS ${_hwall_pybind11_dir} NO_DEFAULT_PATH)
      if(pybind11_FOUND)
        message(STATUS "hwall: pybind11 ${pybind11_VERSION} from ${_hwall_python} (${_hwall_pybind11_dir})")
        break()
      endif()
    endif()
  endforeach()
endif()
if(NOT pybind11_FOUND)
  message(WARNING
    "hwall: the Python module hwall_py._core is NOT built: no pybind11 >= 2.12 found (looked at "
    "pybind11_DIR, CMAKE_PREFIX_PATH and `-m pybind11` of ${_hwall_pythons}; Debian 12's "
    "pybind11-dev is 2.10, too old). The C++ nodes and the simulated session build without it; "
    "hwall_vr_node, hwall_rviz_markers, hwall_unity_bridge, the map tools and the rostests need "
    "it. Fix: `python3 -m pip install --user --break-system-packages \"pybind11>=2.12\"` (or in "
    "an activated venv: `pip install \"pybind11>=2.12\"`), or pass "
    "-Dpybind11_DIR=$(python -m pybind11 --cmakedir), then build again.")
  set(HWALL_HAS_PYTHON_MODULE OFF PARENT_SCOPE)
  return()
endif()
set(HWALL_HAS_PYTHON_MODULE ON PARENT_SCOPE)

file(GLOB HWALL_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${HWALL_PY_SOURCES})
target_link_libraries(_core PRIVATE hwall_core)
# calibrate_camera (bind_tracking.cpp): the tracker's library, and with it PCL's.
target_link_libraries(_core PRIVATE hwall_tracking)
hwall_set_warnings(_core)

if(HWALL_IN_WORKSPACE)
  # A catkin or colcon workspace: next to the devel space's hwall_py (catkin_python_setup's
  # forwarder, which extends the package's path to the sources), nothing in the source tree;
  # installed beside the installed hwall_py.
  set_target_properties(_core PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION}/hwall_py)
  install(TARGETS _core LIBRARY DESTINATION ${CATKIN_GLOBAL_PYTHON_DESTINATION}/hwall_py)
else()
  # The Makefile's build and scikit-build-core's: the module lands next to the Python sources,
  # where the Makefile's editable install in .venv and scikit-build-core's in-place editable
  # install both import it from.
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/hwall_py)
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION hwall_py)  # for a wheel (pip install .)
  endif()
endif()
