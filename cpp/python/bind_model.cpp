// hwall_py._core.RobotModel: the KDL robot model for Python tools (the map builder's
// kinematics, plots, tests). Thin: it holds a RobotModel and its RobotData and converts
// arrays. chain_kinematics_batch is the map builder's forward kinematics: the panel pose, the
// joint axes and points (for its Jacobians) and the collision-sphere centres, all from the
// KDL chain's segments, for a whole batch in one allocation-free loop.
// urdf_geometry reads what KDL does not hold (the robot's name and the links' collision
// shapes) with urdfdom, the parser the RobotModel itself is built with.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "hwall/model/chain_kinematics.hpp"
#include "hwall/model/robot_dynamics.hpp"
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

  // g(q), N m: the joint torques that hold the chain against gravity g_Base (m/s^2, base frame).
  Eigen::VectorXd gravityTorques(const DoubleArray& q, const Eigen::Vector3d& g_Base_m_s2) {
    const Eigen::VectorXd config = configuration(q, "q");
    if (!g_Base_m_s2.allFinite()) throw py::value_error("g_base_m_s2 has a NaN or infinite entry");
    model::DynamicsData dynamics(model_, g_Base_m_s2);
    return model::gravityTorques(model_, dynamics, config);
  }

  // Per row of Q: X_BaseTip (R, p); with_axes: each moving joint's axis and a point on it
  // (its origin), base frame; with sphere_frames (S,) and sphere_centers (S, 3): each point
  // sphere_centers[m], given in chain frame sphere_frames[m], in the base frame
  // (model::computeChainKinematics: KDL's segment products, one pass per row).
  py::tuple chainKinematicsBatch(const DoubleArray& Q, bool with_axes, const std::optional<py::array_t<int>>& sphere_frames,
                                 const std::optional<DoubleArray>& sphere_centers) const {
    const int n = model_.numJoints();
    if (Q.ndim() != 2 || Q.shape(1) != n) {
      throw py::value_error("Q must have shape (N, " + std::to_string(n) + "), got " + shapeText(Q));
    }
    const KDL::Chain& chain = model_.chain();
    const int segments = static_cast<int>(chain.getNrOfSegments());
    py::ssize_t spheres = 0;
    if (sphere_frames.has_value() != sphere_centers.has_value()) {
      throw py::value_error("give both sphere_frames and sphere_centers, or neither");
    }
    if (sphere_frames) {
      spheres = sphere_frames->ndim() == 1 ? sphere_frames->shape(0) : -1;
      if (spheres < 0 || sphere_centers->ndim() != 2 || sphere_centers->shape(0) != spheres ||
          sphere_centers->shape(1) != 3) {
        throw py::value_error("sphere_frames must have shape (S,) and sphere_centers (S, 3), got " +
                              shapeText(*sphere_centers) + " centres");
      }
      auto frames = sphere_frames->unchecked<1>();
      for (py::ssize_t m = 0; m < spheres; ++m) {
        if (frames(m) < 0 || frames(m) > segments) {
          throw py::value_error("sphere_frames[" + std::to_string(m) + "] = " + std::to_string(frames(m)) +
                                " is not a chain frame index (0 .. " + std::to_string(segments) + ")");
        }
      }
    }
    const py::ssize_t rows = Q.shape(0);
    std::optional<py::detail::unchecked_reference<int, 1>> frames;
    std::optional<py::detail::unchecked_reference<double, 2>> centers;
    if (spheres) {
      frames.emplace(sphere_frames->unchecked<1>());
      centers.emplace(sphere_centers->unchecked<2>());
    }
    py::array_t<double> R_out({rows, py::ssize_t{3}, py::ssize_t{3}});
    py::array_t<double> p_out({rows, py::ssize_t{3}});
    // Outputs not asked for are empty (0 rows) and returned as None.
    py::array_t<double> axes_out({with_axes ? rows : 0, py::ssize_t{n}, py::ssize_t{3}});
    py::array_t<double> points_out({with_axes ? rows : 0, py::ssize_t{n}, py::ssize_t{3}});
    py::array_t<double> centers_out({spheres ? rows : 0, spheres, py::ssize_t{3}});
    auto Q_view = Q.unchecked<2>();
    auto R_view = R_out.mutable_unchecked<3>();
    auto p_view = p_out.mutable_unchecked<2>();
    auto axes_view = axes_out.mutable_unchecked<3>();
    auto points_view = points_out.mutable_unchecked<3>();
    auto centers_view = centers_out.mutable_unchecked<3>();
    model::ChainKinematics kinematics(chain);  // once per call, not per row
    for (py::ssize_t k = 0; k < rows; ++k) {
      if (!model::computeChainKinematics(chain, &Q_view(k, 0), with_axes, kinematics)) {
        throw py::value_error("Q[" + std::to_string(k) + "] has a NaN or infinite entry");
      }
      if (with_axes) {
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < 3; ++i) {
            axes_view(k, j, i) = kinematics.axis_Base(i, j);
            points_view(k, j, i) = kinematics.point_Base_m(i, j);
          }
        }
      }
      const KDL::Frame& X = kinematics.X_BaseFrame.back();
      for (int r = 0; r < 3; ++r) {
        p_view(k, r) = X.p(r);
        for (int c = 0; c < 3; ++c) R_view(k, r, c) = X.M(r, c);
      }
      if (spheres) {
        for (py::ssize_t m = 0; m < spheres; ++m) {
          const KDL::Vector c_Base =
              kinematics.X_BaseFrame[static_cast<std::size_t>((*frames)(m))] * KDL::Vector((*centers)(m, 0), (*centers)(m, 1), (*centers)(m, 2));
          for (int i = 0; i < 3; ++i) centers_view(k, m, i) = c_Base(i);
        }
      }
    }
    return py::make_tuple(R_out, p_out, with_axes ? py::object(axes_out) : py::object(py::none()),
                          with_axes ? py::object(points_out) : py::object(py::none()),
                          spheres ? py::object(centers_out) : py::object(py::none()));
  }

  // "revolute" (KDL rotational axis; a continuous joint has infinite limits) or "prismatic",
  // per moving joint in chain order.
  std::vector<std::string> jointTypes() const {
    std::vector<std::string> types;
    const KDL::Chain& chain = model_.chain();
    for (unsigned int s = 0; s < chain.getNrOfSegments(); ++s) {
      const KDL::Joint& joint = chain.getSegment(s).getJoint();
      if (joint.getType() == KDL::Joint::Fixed) continue;
      const bool translational = joint.getType() == KDL::Joint::TransAxis || joint.getType() == KDL::Joint::TransX ||
                                 joint.getType() == KDL::Joint::TransY || joint.getType() == KDL::Joint::TransZ;
      types.push_back(translational ? "prismatic" : "revolute");
    }
    return types;
  }

  // Chain frame index (into frame_names) of the link each moving joint moves first (its
  // segment): joint j moves every frame from there on.
  std::vector<int> jointFrameIndices() const {
    std::vector<int> indices;
    const KDL::Chain& chain = model_.chain();
    for (unsigned int s = 0; s < chain.getNrOfSegments(); ++s) {
      if (chain.getSegment(s).getJoint().getType() != KDL::Joint::Fixed) indices.push_back(static_cast<int>(s) + 1);
    }
    return indices;
  }

 private:
  static std::string shapeText(const py::array& a) {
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

Eigen::Matrix4d matrixOf(const urdf::Pose& pose) {
  // As urdf_to_kdl.cpp converts joint origins: through the quaternion urdfdom holds.
  const KDL::Rotation M = KDL::Rotation::Quaternion(pose.rotation.x, pose.rotation.y, pose.rotation.z, pose.rotation.w);
  Eigen::Matrix4d X = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X(r, c) = M(r, c);
  }
  X(0, 3) = pose.position.x;
  X(1, 3) = pose.position.y;
  X(2, 3) = pose.position.z;
  return X;
}

// The URDF's robot name and every link's collision shapes (what a KDL chain does not hold),
// read with urdfdom. The file's other problems are RobotModel's to report; this one only
// refuses what it cannot read.
py::dict urdfGeometry(const std::string& urdf_path) {
  std::ifstream in(urdf_path);
  if (!in) {
    PyErr_SetString(PyExc_FileNotFoundError, ("URDF '" + urdf_path + "' does not exist or cannot be read").c_str());
    throw py::error_already_set();
  }
  std::stringstream text;
  text << in.rdbuf();
  urdf::ModelInterfaceSharedPtr urdf_model;
  try {
    urdf_model = urdf::parseURDF(text.str());
  } catch (const std::exception& e) {
    throw py::value_error("could not parse URDF '" + urdf_path + "': " + e.what());
  }
  if (!urdf_model) throw py::value_error("could not parse URDF '" + urdf_path + "' (not well-formed XML or not a valid URDF)");
  py::dict links;
  for (const auto& [name, link] : urdf_model->links_) {
    py::list shapes;
    std::vector<urdf::CollisionSharedPtr> collisions = link->collision_array;
    if (collisions.empty() && link->collision) collisions.push_back(link->collision);
    for (const urdf::CollisionSharedPtr& collision : collisions) {
      if (!collision || !collision->geometry) continue;
      py::dict shape;
      shape["X_LinkShape"] = matrixOf(collision->origin);
      const urdf::Geometry& g = *collision->geometry;
      switch (g.type) {
        case urdf::Geometry::SPHERE:
          shape["shape"] = "sphere";
          shape["radius_m"] = static_cast<const urdf::Sphere&>(g).radius;
          break;
        case urdf::Geometry::CYLINDER:
          shape["shape"] = "cylinder";
          shape["radius_m"] = static_cast<const urdf::Cylinder&>(g).radius;
          shape["length_m"] = static_cast<const urdf::Cylinder&>(g).length;
          break;
        case urdf::Geometry::BOX: {
          const urdf::Vector3& dim = static_cast<const urdf::Box&>(g).dim;
          shape["shape"] = "box";
          shape["size_m"] = Eigen::Vector3d(dim.x, dim.y, dim.z);
          break;
        }
        case urdf::Geometry::MESH:
          shape["shape"] = "mesh";
          break;
        default:
          shape["shape"] = "unknown";
      }
      shapes.append(shape);
    }
    links[py::str(name)] = shapes;
  }
  py::dict out;
  out["robot_name"] = urdf_model->getName();
  out["links"] = links;
  return out;
}

}  // namespace

std::shared_ptr<const KDL::Chain> robotModelChain(const py::handle& robot_model) {
  if (!py::isinstance<PyRobotModel>(robot_model)) {
    throw py::type_error("expected an hwall_py._core.RobotModel, got " + std::string(py::str(py::type::of(robot_model))));
  }
  return robot_model.cast<const PyRobotModel&>().model().sharedChain();
}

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
      .def_property_readonly("joint_types", &PyRobotModel::jointTypes,
                             "Per moving joint: 'revolute' (continuous: infinite limits) or 'prismatic'.")
      .def_property_readonly("joint_frame_indices", &PyRobotModel::jointFrameIndices,
                             "Per moving joint: the index in frame_names of the first frame it moves.")
      .def("chain_kinematics_batch", &PyRobotModel::chainKinematicsBatch, py::arg("Q"), py::arg("with_axes") = false,
           py::arg("sphere_frames") = py::none(), py::arg("sphere_centers") = py::none(),
           "For each row of Q (N, num_joints), base frame: (R (N, 3, 3), p (N, 3)) of the tip; with_axes: "
           "also the joint axes and a point on each (N, num_joints, 3) each; sphere_frames (S,) with "
           "sphere_centers (S, 3): also those points, each given in its chain frame, (N, S, 3). None where not "
           "asked for.")
      .def("jacobian", &PyRobotModel::jacobian, py::arg("q"),
           "Geometric Jacobian of the tip in the base frame, reference point at the tip: (6, num_joints), rows "
           "(vx, vy, vz, wx, wy, wz).")
      .def("gravity_torques", &PyRobotModel::gravityTorques, py::arg("q"),
           py::arg("g_base_m_s2") = Eigen::Vector3d(0.0, 0.0, -9.81),
           "g(q): the joint torques (N m) that hold the chain still against gravity g_base_m_s2 (base frame), "
           "the controller's gravity compensation (hwall::model::gravityTorques).")
      .def("__repr__", [](const PyRobotModel& self) {
        return "<hwall_py._core.RobotModel " + self.model().baseFrame() + " -> " + self.model().tipFrame() + ", " +
               std::to_string(self.model().numJoints()) + " joints>";
      });
  m.def("urdf_geometry", &urdfGeometry, py::arg("urdf_path"),
        "What a KDL chain does not hold, read with urdfdom: {'robot_name': str, 'links': {link: [shape, ...]}}, "
        "each shape a dict with 'shape' ('sphere', 'cylinder', 'box', 'mesh' or 'unknown'), 'X_LinkShape' (4x4) "
        "and its sizes ('radius_m', 'length_m', 'size_m'). FileNotFoundError or ValueError naming the problem.");
}

}  // namespace hwall::python
