# hwall_py._core: thin pybind11 bindings over hwall_core.
set(PYBIND11_FINDPYTHON ON)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB HWALL_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${HWALL_PY_SOURCES})
target_link_libraries(_core PRIVATE hwall_core)
hwall_set_warnings(_core)

# The module always lands next to the Python sources: the Makefile's editable install in
# .venv and scikit-build-core's in-place editable install both import it from there.
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/hwall_py)
if(SKBUILD)
  install(TARGETS _core LIBRARY DESTINATION hwall_py)  # for a wheel (pip install .)
endif()
