// hwall_py._core.controller_config_schema / validate_controller_params: the controller's
// configuration as hwall::control::visitFields describes it, for Python checks of
// launch_ros1/config/controller.yaml (tests/python/test_controller_yaml.py). Thin: the list
// and the checks are hwall_core's.
// hwall_py._core.TargetValidator: the controller's own target rules (validateTarget,
// target_validation.hpp) for a VR side written in Python (the Unity bridge), so that it
// sends only targets the controller accepts, snapped as the controller snaps.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "bindings.hpp"
#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/control/target_validation.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_lookup.hpp"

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
// Sets each field named in `params`; returns the problems (unknown names, wrong types).
std::string setFields(const py::dict& params, ControllerConfig& config) {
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
  return problems;
}

std::string validateParams(const py::dict& params, int num_joints) {
  ControllerConfig config;
  const std::string problems = setFields(params, config);
  return problems + control::validateControllerConfig(config, num_joints);
}

// validateTarget with one configuration and one map, built once.
class TargetValidator {
 public:
  TargetValidator(const py::dict& params, map::MapData map_data, int num_joints)
      : lookup_(std::move(map_data)) {
    std::string problems = setFields(params, config_);  // first: the check below reads config_
    problems += control::validateControllerConfig(config_, num_joints);
    if (!problems.empty())
      throw py::value_error("TargetValidator: the controller configuration is not valid:\n" + problems);
  }

  // (fault code, fault text, message, sample_index, sample_yaw_rad, redirection_rad, reachable, lookup status)
  py::tuple validate(int kind, double wall_yaw_rad, std::int32_t sample_index, double cx, double cy, double cz,
                     double hx, double hy, double hz, double width_m, double stiffness_N_per_m,
                     double damping_Ns_per_m) const {
    control::HapticTarget t;
    t.kind = static_cast<control::TargetKind>(static_cast<std::uint8_t>(std::clamp(kind, 0, 255)));
    t.wall_yaw_rad = wall_yaw_rad;
    t.sample_index = sample_index;
    t.p_BaseContact_m = Eigen::Vector3d(cx, cy, cz);
    t.p_BaseHinge_m = Eigen::Vector3d(hx, hy, hz);
    t.door_width_m = width_m;
    t.door_stiffness_N_per_m = stiffness_N_per_m;
    t.door_damping_Ns_per_m = damping_Ns_per_m;
    const control::TargetVerdict v = control::validateTarget(config_, lookup_, t);
    return py::make_tuple(static_cast<int>(v.fault), std::string(control::toString(v.fault)),
                          std::string(v.message.data()), v.sample_index,
                          v.sample_yaw_rad,
                          v.fault == control::Fault::kNone && t.kind != control::TargetKind::kNone
                              ? geometry::wrapToPi(v.sample_yaw_rad - wall_yaw_rad)
                              : 0.0,
                          v.lookup.reachable,
                          static_cast<int>(v.lookup.status));
  }

  double redirectionBound_rad() const { return control::redirectionBound_rad(lookup_.map()); }
  double maxTargetDistance_m() const { return config_.max_target_distance_m; }

 private:
  ControllerConfig config_;
  map::ReachabilityLookup lookup_;
};

}  // namespace

void bindControl(py::module_& m) {
  m.def("controller_config_schema", &schema,
        "Every ControllerConfig field (hwall::control::visitFields): list of dicts with name, key (ROS parameter), "
        "type, default, min, max, min_open, max_open, range, doc (and choices for motion.path).");
  m.def("validate_controller_params", &validateParams, py::arg("params"), py::arg("num_joints") = 7,
        "Problems of a ControllerConfig given as {dotted name: value} (unknown names, wrong types, "
        "validateControllerConfig's lines); empty when valid. Fields left out keep their defaults.");
  py::class_<TargetValidator>(
      m, "TargetValidator",
      "The controller's target rules (hwall::control::validateTarget) with one configuration ({dotted name: "
      "value}, fields left out keep their defaults; ValueError if invalid) and its own copy of a map.")
      .def(py::init<const py::dict&, map::MapData, int>(), py::arg("params"), py::arg("map_data"),
           py::arg("num_joints") = 7)
      .def("validate", &TargetValidator::validate, py::arg("kind"), py::arg("wall_yaw_rad"), py::arg("sample_index"),
           py::arg("cx"), py::arg("cy"), py::arg("cz"), py::arg("hx") = 0.0, py::arg("hy") = 0.0, py::arg("hz") = 0.0,
           py::arg("door_width_m") = 0.0, py::arg("door_stiffness_N_per_m") = 0.0,
           py::arg("door_damping_Ns_per_m") = 0.0,
           "One target (kind 0 NONE, 1 STATIC_WALL, 2 DOOR; base frame, m): (fault, fault_text, message, "
           "sample_index, sample_yaw_rad, redirection_rad, reachable, lookup_status). fault is 0 when valid, "
           "else the hwall::control::Fault code, fault_text its description and message the field and value; "
           "sample_index is the sample the board takes, redirection_rad the avatar's turn.")
      .def_property_readonly("redirection_bound_rad", &TargetValidator::redirectionBound_rad,
                             "Half the map's widest yaw-sample gap: the farthest a wall yaw may be from its sample.")
      .def_property_readonly("max_target_distance_m", &TargetValidator::maxTargetDistance_m);
}

}  // namespace hwall::python
