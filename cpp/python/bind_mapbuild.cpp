// hwall_py._core.LineProjector: the map builder's Gauss-Newton projection onto map lines
// (hwall::mapbuild::LineProjector) over a batch. Thin: it checks shapes, converts arrays and
// loops over the rows; hwall_py/mapbuild/projection.py is its Python face.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <utility>

#include "bindings.hpp"
#include "hwall/mapbuild/line_projection.hpp"

namespace py = pybind11;

namespace hwall::python {
namespace {

using mapbuild::LineProjectionSettings;
using mapbuild::LineProjector;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

std::string shapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

Eigen::VectorXd vectorOf(const DoubleArray& a, const char* name) {
  if (a.ndim() != 1) throw py::value_error(std::string(name) + " must be one-dimensional, got " + shapeText(a));
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

// One projector with its own workspace. Calls hold the GIL, so one object is never used by
// two threads at once.
class PyLineProjector {
 public:
  PyLineProjector(const py::object& robot_model, const DoubleArray& lower_rad, const DoubleArray& upper_rad, bool roll_free,
                  std::optional<double> behind_wall_margin_m, const std::optional<IntArray>& sphere_frames,
                  const std::optional<DoubleArray>& sphere_centers, const std::optional<DoubleArray>& sphere_radii)
      : projector_(robotModelChain(robot_model),
                   settings(lower_rad, upper_rad, roll_free, behind_wall_margin_m, sphere_frames, sphere_centers, sphere_radii)) {}

  py::tuple project(const DoubleArray& Q0, const DoubleArray& yaw_rad, const DoubleArray& d_m, const DoubleArray& z_m,
                    const std::optional<DoubleArray>& s_target_m, int iterations, bool orientation_only, bool local) {
    const int dof = projector_.numJoints();
    if (Q0.ndim() != 2 || Q0.shape(1) != dof) {
      throw py::value_error("Q0 must have shape (N, " + std::to_string(dof) + "), got " + shapeText(Q0));
    }
    const py::ssize_t rows = Q0.shape(0);
    auto check = [rows](const DoubleArray& a, const char* name) {
      if (a.ndim() != 1 || a.shape(0) != rows) {
        throw py::value_error(std::string(name) + " must have shape (" + std::to_string(rows) + ",) (one per row of Q0), got " +
                              shapeText(a));
      }
    };
    check(yaw_rad, "yaw_rad");
    check(d_m, "d_m");
    check(z_m, "z_m");
    if (s_target_m) check(*s_target_m, "s_target_m");
    if (iterations < 0) throw py::value_error("iterations must be >= 0, got " + std::to_string(iterations));
    py::array_t<double> Q_out({rows, py::ssize_t{dof}});
    py::array_t<double> s_out(rows);
    py::array_t<bool> ok_out(rows);
    std::copy(Q0.data(), Q0.data() + rows * dof, Q_out.mutable_data());
    double* Q = Q_out.mutable_data();
    double* s = s_out.mutable_data();
    bool* ok = ok_out.mutable_data();
    const double* yaw = yaw_rad.data();
    const double* d = d_m.data();
    const double* z = z_m.data();
    const double* st = s_target_m ? s_target_m->data() : nullptr;
    const mapbuild::ProjectionOptions options{iterations, orientation_only, local};
    for (py::ssize_t k = 0; k < rows; ++k) {
      mapbuild::LineTarget target{yaw[k], d[k], z[k], st ? std::optional<double>(st[k]) : std::nullopt};
      const mapbuild::ProjectionOutcome outcome = projector_.project(Eigen::Map<Eigen::VectorXd>(Q + k * dof, dof), target, options);
      s[k] = outcome.s_m;
      ok[k] = outcome.feasible;
    }
    return py::make_tuple(Q_out, s_out, ok_out);
  }

 private:
  static LineProjectionSettings settings(const DoubleArray& lower_rad, const DoubleArray& upper_rad, bool roll_free,
                                         std::optional<double> behind_wall_margin_m, const std::optional<IntArray>& sphere_frames,
                                         const std::optional<DoubleArray>& sphere_centers,
                                         const std::optional<DoubleArray>& sphere_radii) {
    LineProjectionSettings out;
    out.lower_rad = vectorOf(lower_rad, "lower_rad");
    out.upper_rad = vectorOf(upper_rad, "upper_rad");
    out.roll_free = roll_free;
    out.behind_wall_margin_m = behind_wall_margin_m;
    const bool any = sphere_frames || sphere_centers || sphere_radii;
    if (any && !(sphere_frames && sphere_centers && sphere_radii)) {
      throw py::value_error("give sphere_frames, sphere_centers and sphere_radii together, or none");
    }
    if (any) {
      const py::ssize_t count = sphere_frames->ndim() == 1 ? sphere_frames->shape(0) : -1;
      if (count < 0 || sphere_centers->ndim() != 2 || sphere_centers->shape(0) != count || sphere_centers->shape(1) != 3 ||
          sphere_radii->ndim() != 1 || sphere_radii->shape(0) != count) {
        throw py::value_error("sphere_frames must have shape (S,), sphere_centers (S, 3) and sphere_radii (S,), got " +
                              shapeText(*sphere_frames) + ", " + shapeText(*sphere_centers) + ", " + shapeText(*sphere_radii));
      }
      auto frames = sphere_frames->unchecked<1>();
      auto centers = sphere_centers->unchecked<2>();
      auto radii = sphere_radii->unchecked<1>();
      for (py::ssize_t m = 0; m < count; ++m) {
        out.spheres.push_back({frames(m), Eigen::Vector3d(centers(m, 0), centers(m, 1), centers(m, 2)), radii(m)});
      }
    }
    return out;
  }

  LineProjector projector_;
};

}  // namespace

void bindMapBuild(py::module_& m) {
  py::class_<PyLineProjector>(m, "LineProjector",
                              "The map builder's batched Gauss-Newton projection onto map lines "
                              "(hwall::mapbuild::LineProjector, cpp/core/include/hwall/mapbuild/line_projection.hpp) "
                              "on a RobotModel's KDL chain. Angles in rad, lengths in m, base frame.")
      .def(py::init<const py::object&, const DoubleArray&, const DoubleArray&, bool, std::optional<double>,
                    const std::optional<IntArray>&, const std::optional<DoubleArray>&, const std::optional<DoubleArray>&>(),
           py::arg("robot_model"), py::arg("lower_rad"), py::arg("upper_rad"), py::arg("roll_free"),
           py::arg("behind_wall_margin_m") = py::none(), py::arg("sphere_frames") = py::none(),
           py::arg("sphere_centers") = py::none(), py::arg("sphere_radii") = py::none(),
           "robot_model: an hwall_py._core.RobotModel; lower_rad, upper_rad: the joint limits the projection "
           "holds; roll_free: no x_P . up row; behind_wall_margin_m (None: off) with the arm's spheres "
           "(frame indices (S,), centres in those frames (S, 3), radii (S,)). ValueError naming a bad input.")
      .def("project", &PyLineProjector::project, py::arg("Q0"), py::arg("yaw_rad"), py::arg("d_m"), py::arg("z_m"),
           py::arg("s_target_m") = py::none(), py::arg("iterations") = 10, py::arg("orientation_only") = false,
           py::arg("local") = false,
           "Moves each row of Q0 (N, dof) onto its line (yaw_rad, d_m, z_m, and s_target_m if given: (N,) each). "
           "Returns (Q (N, dof), s (N,), feasible (N,) bool).");
}

}  // namespace hwall::python
