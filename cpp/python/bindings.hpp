// One function per area of hwall_core; module.cpp calls each once.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>

namespace KDL {
class Chain;
}

namespace hwall::python {

void bindMap(pybind11::module_& m);    // bind_map.cpp: map file reader, reachability lookup
void bindModel(pybind11::module_& m);  // bind_model.cpp: robot model (KDL)
void bindMapBuild(pybind11::module_& m);  // bind_mapbuild.cpp: the map builder's line projection
// The KDL chain of an hwall_py._core.RobotModel (TypeError for anything else); bind_model.cpp.
std::shared_ptr<const KDL::Chain> robotModelChain(const pybind11::handle& robot_model);
void bindEval(pybind11::module_& m);   // bind_eval.cpp: touch metrics of a recorded session
void bindControl(pybind11::module_& m);  // bind_control.cpp: the controller configuration's schema, target rules
void bindTracking(pybind11::module_& m);  // bind_tracking.cpp: the markerless camera calibration

}  // namespace hwall::python
