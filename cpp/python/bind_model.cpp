// hwall_py._core.RobotModel: the KDL robot model for Python tools (map builder checks,
// plots, tests). Thin: it holds a RobotModel and its RobotData and converts arrays.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <string>

#include "bindings.hpp"
#include "hwall/model/robot_model.hpp"

namespace py = pybind11;

namespace hwall::python {
namespace {

using model::RobotData;
using model::RobotModel;
using model::RobotModelError;
using model::RobotModelErrorKind;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

RobotModel loadModel(const std::string& urdf_path, const std::string& base_frame,
                     const std::string& tip_frame) {
  try {
    return RobotModel::fromUrdfFile(urdf_path, base_frame, tip_frame);
  } catch (const RobotModelError& e) {
    if (e.kind() == RobotModelErrorKind::kFileNotFound) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
      throw py::error_already_set();
    }
    throw py::value_error(e.what());
  }
}

// One model with its own workspace. Calls hold the GIL, so one object is never used by two
// threads at once.
class PyRobotModel {
 public:
  PyRobotModel(const std::string& urdf_path, const std::string& base_frame, const std::string& tip_frame)
      : model_(loadModel(urdf_path, base_frame, tip_frame)), data_(model_) {}

  const RobotModel& model() const { return model_; }

  Eigen::Matrix4d fk(const DoubleArray& q, const std::optional<std::string>& frame) {
    const int index = frameIndex(frame);
    return model::frameForwardKinematics(model_, data_, configuration(q, "q"), index).matrix();
  }

  py::array_t<double> fkBatch(const DoubleArray& Q, const std::optional<std::string>& frame) {
    const int n = model_.numJoints();
    if (Q.ndim() != 2 || Q.shape(1) != n) {
      throw py::value_error("Q must have shape (N, " + std::to_string(n) + "), got " + shapeText(Q));
    }
    const int index = frameIndex(frame);
    const py::ssize_t rows = Q.shape(0);
    py::array_t<double> out({rows, py::ssize_t{4}, py::ssize_t{4}});
    auto Q_view = Q.unchecked<2>();
    auto out_view = out.mutable_unchecked<3>();
    Eigen::VectorXd q(n);
    for (py::ssize_t k = 0; k < rows; ++k) {
      for (int j = 0; j < n; ++j) q[j] = Q_view(k, j);
      if (!q.allFinite()) {
        throw py::value_error("Q[" + std::to_string(k) + "] has a NaN or infinite entry");
      }
      const Eigen::Matrix4d X = model::frameForwardKinematics(model_, data_, q, index).matrix();
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) out_view(k, r, c) = X(r, c);
      }
    }
    return out;
  }

  Eigen::MatrixXd jacobian(const DoubleArray& q) {
    return model::tipJacobian(model_, data_, configuration(q, "q"));
  }

 private:
  static std::string shapeText(const DoubleArray& a) {
    std::string s = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s + (a.ndim() == 1 ? ",)" : ")");
  }

  Eigen::Map<const Eigen::VectorXd> configuration(const DoubleArray& q, const char* name) const {
    const int n = model_.numJoints();
    if (q.ndim() != 1 || q.shape(0) != n) {
      throw py::value_error(std::string(name) + " must have shape (" + std::to_string(n) + ",) (one angle in rad per joint of " +
                            model_.baseFrame() + " -> " + model_.tipFrame() + "), got " + shapeText(q));
    }
    Eigen::Map<const Eigen::VectorXd> q_map(q.data(), n);
    if (!q_map.allFinite()) throw py::value_error(std::string(name) + " has a NaN or infinite entry");
    return q_map;
  }

  int frameIndex(const std::optional<std::string>& frame) const {
    // RobotModel::frameIndex throws std::invalid_argument, which pybind11 turns into ValueError.
    return frame ? model_.frameIndex(*frame) : static_cast<int>(model_.frameNames().size()) - 1;
  }

  RobotModel model_;
  RobotData data_;
};

}  // namespace

void bindModel(py::module_& m) {
  py::class_<PyRobotModel>(m, "RobotModel",
                           "KDL model of the chain base_frame -> tip_frame of a URDF (default: the rig's arm "
                           "from iiwa_link_0 to the panel). Angles in rad, lengths in m.")
      .def(py::init<const std::string&, const std::string&, const std::string&>(), py::arg("urdf_path"),
           py::arg("base_frame") = RobotModel::kDefaultBaseFrame, py::arg("tip_frame") = RobotModel::kDefaultTipFrame,
           "Load the URDF. FileNotFoundError for a missing file; ValueError for an unparsable URDF, a "
           "missing frame or fewer than 6 joints.")
      .def_property_readonly("num_joints", [](const PyRobotModel& self) { return self.model().numJoints(); })
      .def_property_readonly("joint_names", [](const PyRobotModel& self) { return self.model().jointNames(); })
      .def_property_readonly("frame_names", [](const PyRobotModel& self) { return self.model().frameNames(); },
                             "Frames on the chain, base first, tip last.")
      .def_property_readonly("base_frame", [](const PyRobotModel& self) { return self.model().baseFrame(); })
      .def_property_readonly("tip_frame", [](const PyRobotModel& self) { return self.model().tipFrame(); })
      .def_property_readonly("lower_limits_rad",
                             [](const PyRobotModel& self) { return Eigen::VectorXd(self.model().limits().lower_rad); })
      .def_property_readonly("upper_limits_rad",
                             [](const PyRobotModel& self) { return Eigen::VectorXd(self.model().limits().upper_rad); })
      .def_property_readonly("velocity_limits_rad_s",
                             [](const PyRobotModel& self) { return Eigen::VectorXd(self.model().limits().velocity_rad_s); })
      .def_property_readonly("effort_limits_nm",
                             [](const PyRobotModel& self) { return Eigen::VectorXd(self.model().limits().effort_Nm); })
      .def("fk", &PyRobotModel::fk, py::arg("q"), py::arg("frame") = py::none(),
           "X_BaseTip (or X_BaseFrame for a named frame on the chain) as a 4x4 array.")
      .def("fk_batch", &PyRobotModel::fkBatch, py::arg("Q"), py::arg("frame") = py::none(),
           "Forward kinematics of each row of Q (N, num_joints): an (N, 4, 4) array.")
      .def("jacobian", &PyRobotModel::jacobian, py::arg("q"),
           "Geometric Jacobian of the tip in the base frame, reference point at the tip: (6, num_joints), rows "
           "(vx, vy, vz, wx, wy, wz).")
      .def("__repr__", [](const PyRobotModel& self) {
        return "<hwall_py._core.RobotModel " + self.model().baseFrame() + " -> " + self.model().tipFrame() + ", " +
               std::to_string(self.model().numJoints()) + " joints>";
      });
}

}  // namespace hwall::python
