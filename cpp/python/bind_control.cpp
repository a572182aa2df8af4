// hwall_py._core.controller_config_schema / validate_controller_params: the controller's
// configuration as hwall::control::visitFields describes it, for Python checks of
// launch_ros1/config/controller.yaml (tests/python/test_controller_yaml.py). Thin: the list
// and the checks are hwall_core's.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "bindings.hpp"
#include "hwall/control/controller_config.hpp"

namespace py = pybind11;

namespace hwall::python {
namespace {

using control::BoardPath;
using control::ControllerConfig;
using control::FieldSpec;

py::object bound(double value) { return std::isfinite(value) ? py::object(py::float_(value)) : py::object(py::none()); }

// One dict per field: name, key (the ROS parameter under the node's namespace), type, default,
// min/max (None: unbounded), min_open/max_open, range (text), doc, choices (motion.path only).
py::list schema() {
  py::list fields;
  visitFields(ControllerConfig{}, [&](const FieldSpec& f, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    py::dict d;
    std::string key(f.name);
    for (char& c : key) c = c == '.' ? '/' : c;
    d["name"] = f.name;
    d["key"] = key;
    d["doc"] = f.doc;
    d["min"] = bound(f.range.min);
    d["max"] = bound(f.range.max);
    d["min_open"] = f.range.min_open;
    d["max_open"] = f.range.max_open;
    d["range"] = f.range.text();
    if constexpr (std::is_same_v<T, double>) {
      d["type"] = "float";
      d["default"] = value;
    } else if constexpr (std::is_same_v<T, int>) {
      d["type"] = "int";
      d["default"] = value;
    } else if constexpr (std::is_same_v<T, BoardPath>) {
      d["type"] = "choice";
      d["default"] = control::toString(value);
      d["choices"] = std::vector<std::string>{control::toString(BoardPath::kCylindrical),
                                              control::toString(BoardPath::kCartesian)};
    } else {
      d["type"] = T::SizeAtCompileTime == 3 ? "vector3" : "vector";
      d["default"] = std::vector<double>(value.data(), value.data() + value.size());
    }
    fields.append(d);
  });
  return fields;
}

// Sets each field named in `params` (dotted names, e.g. {"observer.gain_per_s": 400.0});
// returns the problems: unknown names, values of the wrong type, then validateControllerConfig's.
std::string validateParams(const py::dict& params, int num_joints) {
  ControllerConfig config;
  std::string problems;
  std::vector<std::string> seen;
  visitFields(config, [&](const FieldSpec& f, auto& value) {
    using T = std::decay_t<decltype(value)>;
    if (!params.contains(f.name)) return;
    seen.emplace_back(f.name);
    const py::handle given = params[f.name];
    try {
      if constexpr (std::is_same_v<T, BoardPath>) {
        value = control::boardPathFromString(given.cast<std::string>());
      } else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, int>) {
        value = given.cast<T>();
      } else {
        const auto list = given.cast<std::vector<double>>();
        if constexpr (T::SizeAtCompileTime == 3) {
          if (list.size() != 3) throw py::cast_error("not 3 numbers");
          value = T(list[0], list[1], list[2]);
        } else {
          value = Eigen::Map<const Eigen::VectorXd>(list.data(), static_cast<Eigen::Index>(list.size()));
        }
      }
    } catch (const std::exception& e) {
      problems += std::string(f.name) + " has the wrong type (" + e.what() + ")\n";
    }
  });
  for (const auto& item : params) {
    const std::string name = py::str(item.first);
    if (std::find(seen.begin(), seen.end(), name) == seen.end())
      problems += name + " is not a ControllerConfig field\n";
  }
  return problems + control::validateControllerConfig(config, num_joints);
}

}  // namespace

void bindControl(py::module_& m) {
  m.def("controller_config_schema", &schema,
        "Every ControllerConfig field (hwall::control::visitFields): list of dicts with name, key (ROS parameter), "
        "type, default, min, max, min_open, max_open, range, doc (and choices for motion.path).");
  m.def("validate_controller_params", &validateParams, py::arg("params"), py::arg("num_joints") = 7,
        "Problems of a ControllerConfig given as {dotted name: value} (unknown names, wrong types, "
        "validateControllerConfig's lines); empty when valid. Fields left out keep their defaults.");
}

}  // namespace hwall::python
