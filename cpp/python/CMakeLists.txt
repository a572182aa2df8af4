# hwall_py._core: thin pybind11 bindings over hwall_core.
set(PYBIND11_FINDPYTHON ON)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB HWALL_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${HWALL_PY_SOURCES})
target_link_libraries(_core PRIVATE hwall_core)
hwall_set_warnings(_core)

if(SKBUILD)
  install(TARGETS _core LIBRARY DESTINATION hwall_py)
else()
  # The Makefile's build drops the module next to the Python sources, so the editable
  # install in .venv (and rostest scripts) import it from the source tree.
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/hwall_py)
endif()
