#include "hwall/tracking/camera_calibration.hpp"

#include <pcl/common/centroid.h>
#include <pcl/common/eigen.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hwall/tracking/robot_surface.hpp"

namespace hwall::tracking {

const char* toString(CalibrationResult result) {
  switch (result) {
    case CalibrationResult::kOk: return "ok";
    case CalibrationResult::kTooFewViews: return "too_few_views";
    case CalibrationResult::kBadInput: return "bad_input";
    case CalibrationResult::kNoRobotPoints: return "no_robot_points";
    case CalibrationResult::kNotConverged: return "not_converged";
    case CalibrationResult::kPoorFit: return "poor_fit";
  }
  return "unknown";
}

double translationError_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double rotationError_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / 3.14159265358979323846;
}

namespace {

using XYZ = pcl::PointCloud<pcl::PointXYZ>;

std::string fmt(const char* format, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer, format, a, b, c, d);
  return buffer;
}

// A view's cloud, downsampled, with normals (camera frame, oriented toward the camera).
struct CloudWithNormals {
  std::vector<Eigen::Vector3f> p, n;
};

// The box (base frame) around the robot's surfaces of all views, widened by `margin_m`: the
// cloud's points outside it under the guess cannot pair with the robot in any stage.
Eigen::AlignedBox3f robotBox(const std::vector<SurfacePoints>& surfaces, double margin_m) {
  Eigen::AlignedBox3f box;
  for (const SurfacePoints& s : surfaces)
    for (const Eigen::Vector3f& p : s.p_Base_m) box.extend(p);
  const Eigen::Vector3f m = Eigen::Vector3f::Constant(static_cast<float>(margin_m));
  return Eigen::AlignedBox3f(box.min() - m, box.max() + m);
}

// The valid points (camera frame) inside `box_Base` under X_BaseCamera, downsampled, with
// normals. `valid_count` gets the number of finite points before the box.
CloudWithNormals prepareCloud(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& X_BaseCamera,
                              const Eigen::AlignedBox3f& box_Base, const CalibrationParams& params,
                              std::size_t& valid_count) {
  XYZ::Ptr valid(new XYZ);
  valid->reserve(points.size() / 4);
  const Eigen::Isometry3f X = X_BaseCamera.cast<float>();
  valid_count = 0;
  for (const Eigen::Vector3f& p : points) {
    if (!p.allFinite()) continue;
    ++valid_count;
    if (box_Base.contains(X * p)) valid->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  CloudWithNormals out;
  if (valid->empty()) return out;
  XYZ::Ptr down(new XYZ);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(valid);
  const float leaf = static_cast<float>(params.cloud_voxel_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*down);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(down);
  std::vector<int> index;
  std::vector<float> sq;
  const double r = params.normal_radius_m;
  for (const pcl::PointXYZ& q : down->points) {
    if (tree.radiusSearch(q, r, index, sq) < 6) continue;
    Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    pcl::computeMeanAndCovarianceMatrix(*down, index, covariance, centroid);
    float eigenvalue = 0.0f;
    Eigen::Vector3f normal;
    pcl::eigen33(covariance, eigenvalue, normal);
    const Eigen::Vector3f p(q.x, q.y, q.z);
    if (!normal.allFinite()) continue;
    if (normal.dot(-p) < 0.0f) normal = -normal;  // toward the camera (the origin)
    out.p.push_back(p);
    out.n.push_back(normal.normalized());
  }
  return out;
}

struct ViewModel {
  SurfacePoints all;     // the robot's surfaces at the view's joints
  SurfacePoints seen;    // those facing the camera (current estimate)
  XYZ::Ptr cloud{new XYZ};
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  std::vector<int> candidates;  // cloud points near the robot at the stage's start
  int pairs = 0;
};

void setModel(ViewModel& m, const Eigen::Vector3f& eye) {
  m.seen = facing(m.all, eye);
  m.cloud->clear();
  for (const Eigen::Vector3f& p : m.seen.p_Base_m) m.cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  if (!m.cloud->empty()) m.tree.setInputCloud(m.cloud);
}

// Pairs of one view within `gate`: cloud point (base frame, by X) -> nearest model point,
// normals within the angle. Appends to src/tgt; returns the sum of squared point-to-plane residuals.
double pair(const CloudWithNormals& c, const std::vector<int>& which, ViewModel& m, const Eigen::Isometry3d& X,
            double gate, float min_cos, pcl::PointCloud<pcl::PointNormal>* src, pcl::PointCloud<pcl::PointNormal>* tgt,
            std::vector<int>* near) {
  m.pairs = 0;
  if (m.cloud->empty()) return 0.0;
  const Eigen::Isometry3f Xf = X.cast<float>();
  std::vector<int> index(1);
  std::vector<float> sq(1);
  const float gate_sq = static_cast<float>(gate * gate);
  double sum = 0.0;
  auto one = [&](int i) {
    const Eigen::Vector3f p = Xf * c.p[static_cast<std::size_t>(i)];
    if (m.tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, index, sq) < 1 || sq[0] > gate_sq) return;
    if (near) {
      near->push_back(i);
      return;
    }
    const Eigen::Vector3f n = Xf.linear() * c.n[static_cast<std::size_t>(i)];
    const std::size_t k = static_cast<std::size_t>(index[0]);
    const Eigen::Vector3f& mp = m.seen.p_Base_m[k];
    const Eigen::Vector3f& mn = m.seen.n_Base[k];
    if (n.dot(mn) < min_cos) return;
    const double r = (p - mp).dot(mn);
    sum += r * r;
    ++m.pairs;
    if (src) {
      pcl::PointNormal a, b;
      a.x = p.x(); a.y = p.y(); a.z = p.z();
      a.normal_x = n.x(); a.normal_y = n.y(); a.normal_z = n.z();
      b.x = mp.x(); b.y = mp.y(); b.z = mp.z();
      b.normal_x = mn.x(); b.normal_y = mn.y(); b.normal_z = mn.z();
      src->push_back(a);
      tgt->push_back(b);
    }
  };
  if (which.empty() && near) {
    for (int i = 0; i < static_cast<int>(c.p.size()); ++i) one(i);
  } else {
    for (int i : which) one(i);
  }
  return sum;
}

CalibrationOutput refuse(CalibrationResult result, std::string why) {
  CalibrationOutput out;
  out.result = result;
  out.diagnostic = std::move(why);
  return out;
}

}  // namespace

CalibrationOutput calibrateCamera(const RobotShapes& shapes, const std::vector<CalibrationView>& views,
                                  const Eigen::Isometry3d& X_BaseCamera_guess, const CalibrationParams& params) {
  if (static_cast<int>(views.size()) < params.min_views)
    return refuse(CalibrationResult::kTooFewViews,
                  fmt("%.0f arm poses given, at least %.0f are needed (move the arm to more poses; min_views)",
                      static_cast<double>(views.size()), params.min_views));
  if (!X_BaseCamera_guess.matrix().allFinite())
    return refuse(CalibrationResult::kBadInput, "the camera pose guess is not finite (give the measured camera_pose)");
  if (params.gates_m.empty() || !(params.cloud_voxel_m > 0.0) || !(params.normal_radius_m > 0.0) ||
      !(params.surface_spacing_m > 0.0) || params.max_iterations_per_stage < 1)
    return refuse(CalibrationResult::kBadInput,
                  "bad calibration parameters: gates_m must not be empty, the voxel, normal radius and surface "
                  "spacing must be > 0 and max_iterations_per_stage >= 1");
  std::vector<CloudWithNormals> clouds(views.size());
  std::vector<ViewModel> models(views.size());
  std::vector<SurfacePoints> surfaces(views.size());
  const Eigen::VectorXd& K = params.joint_stiffness_Nm_per_rad;
  for (std::size_t v = 0; v < views.size(); ++v) {
    Eigen::VectorXd q = views[v].q_rad;
    if (K.size() > 0) {
      const Eigen::VectorXd& tau = views[v].tau_J_Nm;
      if (K.size() != q.size() || tau.size() != q.size() || !tau.allFinite() || !(K.array() > 0.0).all())
        return refuse(CalibrationResult::kBadInput,
                      "view " + std::to_string(v) + ": with a joint stiffness (" + std::to_string(K.size()) +
                          " values, each > 0) every view needs as many measured joint torques (got " +
                          std::to_string(tau.size()) + ", finite) as joint positions (" + std::to_string(q.size()) +
                          "): the joint state's effort field");
      q -= tau.cwiseQuotient(K);
    }
    try {
      surfaces[v] = sampleRobotSurface(shapes, q, params.surface_spacing_m, params.exclude_links);
    } catch (const std::invalid_argument& error) {
      return refuse(CalibrationResult::kBadInput, "view " + std::to_string(v) + ": " + error.what() +
                                                      " (give the joint state nearest the cloud's stamp)");
    }
  }
  // Beyond the first gate (twice: its candidates) of the robot nothing can pair; the floor and
  // the room go before the normals are estimated.
  const Eigen::AlignedBox3f box = robotBox(surfaces, 2.0 * params.gates_m.front() + params.normal_radius_m);
  for (std::size_t v = 0; v < views.size(); ++v) {
    models[v].all = std::move(surfaces[v]);
    std::size_t valid = 0;
    clouds[v] = prepareCloud(views[v].p_Camera_m, X_BaseCamera_guess, box, params, valid);
    if (valid == 0)
      return refuse(CalibrationResult::kBadInput, "view " + std::to_string(v) +
                                                      ": the cloud has no valid points (all NaN: is the camera "
                                                      "streaming, and nothing covering it?)");
  }
  const float min_cos = static_cast<float>(std::cos(params.max_normal_angle_deg * 3.14159265358979323846 / 180.0));
  Eigen::Isometry3d X = X_BaseCamera_guess;
  CalibrationOutput out;
  bool last_converged = false;
  for (std::size_t stage = 0; stage < params.gates_m.size(); ++stage) {
    const double gate = params.gates_m[stage];
    for (std::size_t v = 0; v < views.size(); ++v) {
      setModel(models[v], X.translation().cast<float>());
      models[v].candidates.clear();
      pair(clouds[v], {}, models[v], X, 2.0 * gate, min_cos, nullptr, nullptr, &models[v].candidates);
    }
    last_converged = false;
    for (int it = 0; it < params.max_iterations_per_stage; ++it) {
      pcl::PointCloud<pcl::PointNormal> src, tgt;
      for (std::size_t v = 0; v < views.size(); ++v)
        pair(clouds[v], models[v].candidates, models[v], X, gate, min_cos, &src, &tgt, nullptr);
      if (src.size() < 6) break;  // reported below, per view
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      pcl::registration::TransformationEstimationPointToPlaneLLS<pcl::PointNormal, pcl::PointNormal, double> lls;
      lls.estimateRigidTransformation(src, tgt, T);
      if (!T.allFinite()) break;
      Eigen::Isometry3d step(T);
      X = step * X;
      ++out.iterations;
      const double moved = step.translation().norm();
      const double turned = Eigen::AngleAxisd(step.linear()).angle();
      if (moved < params.converged_translation_m && turned < params.converged_rotation_rad) {
        last_converged = true;
        break;
      }
    }
  }
  // The last stage's pairs at the result: the figures and the checks.
  double sum = 0.0;
  int total = 0;
  out.points_per_view.assign(views.size(), 0);
  for (std::size_t v = 0; v < views.size(); ++v) {
    setModel(models[v], X.translation().cast<float>());
    sum += pair(clouds[v], models[v].candidates, models[v], X, params.gates_m.back(), min_cos, nullptr, nullptr, nullptr);
    out.points_per_view[v] = models[v].pairs;
    total += models[v].pairs;
  }
  out.rms_m = total > 0 ? std::sqrt(sum / total) : 0.0;
  out.correction_m = translationError_m(X, X_BaseCamera_guess);
  out.correction_deg = rotationError_deg(X, X_BaseCamera_guess);
  for (std::size_t v = 0; v < views.size(); ++v)
    if (out.points_per_view[v] < params.min_points_per_view) {
      out.result = CalibrationResult::kNoRobotPoints;
      out.diagnostic = fmt("view %.0f: only %.0f cloud points lie on the robot's surfaces (within %.3f m), %.0f needed: "
                           "is the arm in the camera's view, nobody in front of it, and the camera_pose guess within "
                           "about the first gate of the truth?",
                           static_cast<double>(v), out.points_per_view[v], params.gates_m.back(),
                           params.min_points_per_view);
      return out;
    }
  if (!last_converged) {
    out.result = CalibrationResult::kNotConverged;
    out.diagnostic = fmt("the registration did not settle in %.0f iterations of its last stage (steps still above "
                         "%.0e m / %.0e rad): the clouds do not fit the robot's shapes one way (a moving camera? "
                         "joint states from another time?)",
                         params.max_iterations_per_stage, params.converged_translation_m, params.converged_rotation_rad);
    return out;
  }
  if (out.rms_m > params.max_rms_m) {
    out.result = CalibrationResult::kPoorFit;
    out.diagnostic = fmt("the cloud lies %.1f mm (RMS) from the robot's surfaces after the fit, more than %.1f mm: a "
                         "wrong match (a URDF that is not this robot? something touching the arm?)",
                         1e3 * out.rms_m, 1e3 * params.max_rms_m);
    return out;
  }
  if (out.correction_m > params.max_correction_m || out.correction_deg > params.max_correction_deg) {
    out.result = CalibrationResult::kPoorFit;
    out.diagnostic = fmt("the fit moved the camera %.3f m and %.1f deg from the guess (at most %.3f m and %.1f deg "
                         "are accepted): measure camera_pose again, the match is probably wrong",
                         out.correction_m, out.correction_deg, params.max_correction_m, params.max_correction_deg);
    return out;
  }
  out.result = CalibrationResult::kOk;
  out.X_BaseCamera = X;
  return out;
}

}  // namespace hwall::tracking
