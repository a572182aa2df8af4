// hwall_py._core.calibrate_camera: the markerless camera calibration of
// hwall/tracking/camera_calibration.hpp for `hwall calibrate camera` (hwall_py/calibration).
// Thin: numpy clouds and joint vectors in, the result's fields out; the algorithm and its
// checks live in hwall_tracking, where the gtests and bench_camera_calibration use it too.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "bindings.hpp"
#include "hwall/tracking/camera_calibration.hpp"
#include "hwall/tracking/robot_surface.hpp"

namespace py = pybind11;

namespace hwall::python {

void bindTracking(py::module_& m) {
  m.def(
      "calibrate_camera",
      [](const std::string& urdf_path, const std::vector<std::string>& joint_names, const py::list& clouds,
         const std::vector<Eigen::VectorXd>& q_rad, const Eigen::Matrix4d& X_BaseCamera_guess, int min_views,
         const std::vector<double>& gates_m, int min_points_per_view, double max_rms_m,
         const std::vector<double>& joint_stiffness_Nm_per_rad, const std::vector<Eigen::VectorXd>& tau_J_Nm) {
        if (clouds.size() != q_rad.size())
          throw py::value_error("calibrate_camera: " + std::to_string(clouds.size()) + " clouds but " +
                                std::to_string(q_rad.size()) + " joint states (one each)");
        const tracking::RobotShapes shapes = [&] {
          try {
            return tracking::RobotShapes::fromUrdfFile(urdf_path, joint_names);
          } catch (const std::runtime_error& error) {
            throw py::value_error(error.what());
          }
        }();
        std::vector<tracking::CalibrationView> views(clouds.size());
        for (std::size_t v = 0; v < views.size(); ++v) {
          const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(clouds[v]);
          if (!a || a.ndim() != 2 || a.shape(1) != 3)
            throw py::value_error("calibrate_camera: cloud " + std::to_string(v) + " must be an N x 3 array (m, camera frame)");
          const float* p = a.data();
          views[v].p_Camera_m.resize(static_cast<std::size_t>(a.shape(0)));
          for (std::size_t i = 0; i < views[v].p_Camera_m.size(); ++i)
            views[v].p_Camera_m[i] = Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
          views[v].q_rad = q_rad[v];
        }
        tracking::CalibrationParams params;
        params.min_views = min_views;
        if (!joint_stiffness_Nm_per_rad.empty()) {
          params.joint_stiffness_Nm_per_rad =
              Eigen::Map<const Eigen::VectorXd>(joint_stiffness_Nm_per_rad.data(),
                                                static_cast<Eigen::Index>(joint_stiffness_Nm_per_rad.size()));
          if (tau_J_Nm.size() != views.size())
            throw py::value_error("calibrate_camera: a joint stiffness needs one torque vector per view (tau_J_Nm)");
          for (std::size_t v = 0; v < views.size(); ++v) views[v].tau_J_Nm = tau_J_Nm[v];
        }
        if (!gates_m.empty()) params.gates_m = gates_m;
        params.min_points_per_view = min_points_per_view;
        params.max_rms_m = max_rms_m;
        Eigen::Isometry3d guess(X_BaseCamera_guess);
        tracking::CalibrationOutput out;
        {
          py::gil_scoped_release release;
          out = tracking::calibrateCamera(shapes, views, guess, params);
        }
        py::dict d;
        d["result"] = tracking::toString(out.result);
        d["diagnostic"] = out.diagnostic;
        d["X_BaseCamera"] = Eigen::Matrix4d(out.X_BaseCamera.matrix());
        d["iterations"] = out.iterations;
        d["rms_m"] = out.rms_m;
        d["points_per_view"] = out.points_per_view;
        d["correction_m"] = out.correction_m;
        d["correction_deg"] = out.correction_deg;
        return d;
      },
      py::arg("urdf_path"), py::arg("joint_names"), py::arg("clouds"), py::arg("q_rad"),
      py::arg("X_BaseCamera_guess"), py::arg("min_views") = tracking::CalibrationParams{}.min_views,
      py::arg("gates_m") = std::vector<double>{},
      py::arg("min_points_per_view") = tracking::CalibrationParams{}.min_points_per_view,
      py::arg("max_rms_m") = tracking::CalibrationParams{}.max_rms_m,
      py::arg("joint_stiffness_Nm_per_rad") = std::vector<double>{}, py::arg("tau_J_Nm") = std::vector<Eigen::VectorXd>{},
      "The camera's optical frame in the base frame from clouds (N x 3, camera frame, NaN allowed) and "
      "the joint states nearest them (hwall/tracking/camera_calibration.hpp). Returns a dict: result "
      "('ok' or why not), diagnostic, X_BaseCamera (4 x 4, valid when ok), iterations, rms_m, "
      "points_per_view, correction_m, correction_deg. With joint_stiffness_Nm_per_rad the links are posed at "
      "q - tau_J / K (tau_J_Nm: one measured torque vector per view).");

  m.def(
      "sample_robot_surface",
      [](const std::string& urdf_path, const std::vector<std::string>& joint_names, const Eigen::VectorXd& q_rad,
         double spacing_m, const std::vector<std::string>& exclude_links) {
        const tracking::RobotShapes shapes = [&] {
          try {
            return tracking::RobotShapes::fromUrdfFile(urdf_path, joint_names);
          } catch (const std::runtime_error& error) {
            throw py::value_error(error.what());
          }
        }();
        const tracking::SurfacePoints s = tracking::sampleRobotSurface(shapes, q_rad, spacing_m, exclude_links);
        Eigen::MatrixXf p(static_cast<Eigen::Index>(s.size()), 3), n(static_cast<Eigen::Index>(s.size()), 3);
        for (std::size_t k = 0; k < s.size(); ++k) {
          p.row(static_cast<Eigen::Index>(k)) = s.p_Base_m[k].transpose();
          n.row(static_cast<Eigen::Index>(k)) = s.n_Base[k].transpose();
        }
        return py::make_tuple(p, n);
      },
      py::arg("urdf_path"), py::arg("joint_names"), py::arg("q_rad"), py::arg("spacing_m"),
      py::arg("exclude_links") = std::vector<std::string>{"board_link"},
      "Points (N x 3, base frame) and outward normals on the URDF's collision shapes at q "
      "(hwall/tracking/robot_surface.hpp): the calibration's model, and synthetic clouds for tests.");
}

}  // namespace hwall::python
