// hwall_py._core: the compiled part of hwall_py. The bindings stay thin: every
// algorithm lives in hwall_core, and Python-facing conveniences live in hwall_py.
#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "hwall core: reachability map lookup, robot model, touch metrics and camera calibration (C++)";
  hwall::python::bindMap(m);
  hwall::python::bindModel(m);
  hwall::python::bindMapBuild(m);
  hwall::python::bindEval(m);
  hwall::python::bindControl(m);
  hwall::python::bindTracking(m);
}
