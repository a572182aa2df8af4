// One function per area of hwall_core; module.cpp calls each once.
#pragma once

#include <pybind11/pybind11.h>

namespace hwall::python {

void bindMap(pybind11::module_& m);    // bind_map.cpp: map file reader, reachability lookup
void bindModel(pybind11::module_& m);  // bind_model.cpp: robot model (KDL)
void bindEval(pybind11::module_& m);   // bind_eval.cpp: touch metrics of a recorded session
void bindControl(pybind11::module_& m);  // bind_control.cpp: the controller configuration's schema, target rules
void bindTracking(pybind11::module_& m);  // bind_tracking.cpp: the markerless camera calibration

}  // namespace hwall::python
