// Points on the surfaces of the rig's URDF collision shapes (RobotShapes: boxes, cylinders,
// spheres of every link), posed in the base frame at a joint state, each with its outward
// normal: the model the camera calibration (camera_calibration.hpp) registers the depth
// cloud to. Points inside another included shape (the spheres at the arm's joints inside the
// neighbouring cylinders) are not surface and are left out. No ROS.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "hwall/tracking/robot_shapes.hpp"

namespace hwall::tracking {

struct SurfacePoints {
  std::vector<Eigen::Vector3f> p_Base_m;
  std::vector<Eigen::Vector3f> n_Base;  // outward unit normals
  std::size_t size() const { return p_Base_m.size(); }
};

// Samples every shape of `shapes` whose link is not in `exclude_links` on a grid of about
// `spacing_m` (box faces: cell centres; cylinders: side and caps; spheres: a Fibonacci
// lattice), at the joint state q_rad. Throws std::invalid_argument for spacing_m <= 0 and
// (from RobotShapes) for a q of the wrong size or not finite.
SurfacePoints sampleRobotSurface(const RobotShapes& shapes, const Eigen::VectorXd& q_rad, double spacing_m,
                                 const std::vector<std::string>& exclude_links);

// The points of `surface` whose normal faces the point p_BaseEye_m (a camera's centre): the
// side a camera there can see (self-occlusion between links is not modelled).
SurfacePoints facing(const SurfacePoints& surface, const Eigen::Vector3f& p_BaseEye_m);

}  // namespace hwall::tracking
