// A simulated Kinect-v1-like depth camera over a DART world.
//
// Rays are cast analytically against the world's primitive visual shapes (box, sphere,
// cylinder, capsule, ellipsoid, plane), each culled to the image rectangle its bounding box
// projects to, so that a 640 x 480 frame costs a few milliseconds on one core (DART's
// collision raycast per pixel is far slower). Meshes and other shapes are skipped and counted.
//
// Sensor model (reference/iiwa7_r800.md):
// - range [min_range_m, max_range_m]: outside it, no return (NaN);
// - axial noise sigma_z(z) = a + b (z - c)^2 (about 2 mm at 1 m, 6 mm at 2 m, 14 mm at 3 m);
// - lateral noise: each pixel's ray is jittered by N(0, lateral_sigma_px) pixels (clamped at
//   3 sigma) and the depth it measures is reported at the nominal pixel, so edges fray;
// - dropouts: no return at pixels next to a depth discontinuity (the true depth of a
//   4-neighbour differs by more than edge_jump_rel * z, or the neighbour sees nothing) and
//   where the ray meets the surface at more than grazing_max_deg from its normal;
// - invisible bodies: by body-node or skeleton name (default the rig's transparent board,
//   "board_link"), or hidden visual aspects.
// Noise is seedable and reproducible: standard normals come from a table (>= 3 per pixel)
// drawn once from the seed; each frame reads it from a random offset, the index XOR-scrambled
// within blocks of 4096 entries, so that one frame's samples are distinct (independent) table
// entries, frames differ (consecutive frames' noise is uncorrelated pixel by pixel), and the
// reads stay cache-local (drawing 0.9 M normals per frame would cost more than the ray casting).
//
// Output: an organised cloud in camera_depth_optical_frame (z forward, x right, y down), the
// frame whose pose in the world is X_WorldCamera.
#pragma once

#include <dart/simulation/World.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace hwall::sim {

struct DepthCameraParams {
  int width = 640;
  int height = 480;
  double hfov_deg = 58.5;
  double vfov_deg = 45.6;
  double min_range_m = 0.8;
  double max_range_m = 4.0;
  double sigma_a_m = 0.0012;  // sigma_z = a + b (z - c)^2
  double sigma_b_per_m = 0.0019;
  double sigma_c_m = 0.4;
  double lateral_sigma_px = 0.8;
  double edge_jump_rel = 0.03;    // a discontinuity: neighbour's true depth differs by > this * z
  double grazing_max_deg = 80.0;  // incidence angle beyond which the pattern is lost
  bool noise = true;              // false: exact depths (dropouts and range still apply)
  std::uint64_t seed = 1;
  std::set<std::string> invisible_names{"board_link"};  // body-node or skeleton names
};

// Organised point cloud, row-major: point (u, v) is points[v * width + u]; NaN = no return.
struct DepthCloud {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector3f> points;
  int num_valid = 0;
  const Eigen::Vector3f& at(int u, int v) const { return points[static_cast<std::size_t>(v) * width + u]; }
};

// A primitive in the ray caster's terms (half sizes), pose of its centre in the world.
struct RayPrimitive {
  enum class Type { Box, Sphere, Cylinder, Capsule, Ellipsoid, Plane };
  Type type = Type::Box;
  Eigen::Isometry3d X_WorldShape = Eigen::Isometry3d::Identity();
  // Box: half extents; Sphere: (r, r, r); Cylinder and Capsule: (r, r, half height of the
  // straight part); Ellipsoid: semi-axes; Plane: (normal in the shape frame) with offset below.
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  double plane_offset = 0.0;  // Plane: points x with normal . x = offset (shape frame)
  int id = 0;                 // caller's label (e.g. index in a list of names)
};

// Visible primitives of a world: every ShapeNode with a VisualAspect that is not hidden and
// whose body node or skeleton is not in `invisible_names`, plus the world's SimpleFrames with a
// visual shape. `skipped` (if given) counts visible shapes of other types (meshes...).
std::vector<RayPrimitive> collectRayPrimitives(const dart::simulation::World& world,
                                               const std::set<std::string>& invisible_names,
                                               int* skipped = nullptr);

// Camera pose (camera_depth_optical_frame in the world) at `eye` looking at `target`, image
// x axis horizontal (world z up).
Eigen::Isometry3d cameraLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target);

// Where a Kinect would stand on the rig: on a tripod behind and beside the robot, 1.9 m up,
// looking through the transparent board at the user area (paper: "the transparency of the
// panel makes the user's hand always visible to the RGBD camera").
Eigen::Isometry3d defaultKinectPose();

// Rotation of camera_depth_optical_frame in camera_link (x forward, y left, z up): the ROS
// convention, rpy (-pi/2, 0, -pi/2). For G's tf tree.
Eigen::Matrix3d R_CameraLinkOptical();

class DepthCamera {
 public:
  explicit DepthCamera(DepthCameraParams params = {}, Eigen::Isometry3d X_WorldCamera = defaultKinectPose());

  void setPose(const Eigen::Isometry3d& X_WorldCamera) { X_WorldCamera_ = X_WorldCamera; }
  const Eigen::Isometry3d& pose() const { return X_WorldCamera_; }
  const DepthCameraParams& params() const { return params_; }
  // Restarts the noise sequence (same seed, same frames).
  void reseed(std::uint64_t seed);

  // Focal lengths and principal point (pixels), from the field of view.
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  double sigmaZ(double z_m) const {
    return params_.sigma_a_m + params_.sigma_b_per_m * (z_m - params_.sigma_c_m) * (z_m - params_.sigma_c_m);
  }

  // Renders one frame of the world into `out` (reuses its memory).
  void render(const dart::simulation::World& world, DepthCloud& out);
  // Renders a given list of primitives (world frame).
  void render(const std::vector<RayPrimitive>& primitives, DepthCloud& out);
  // Noise-free depth (NaN where nothing is hit) and the id of the primitive hit (-1: none)
  // of the last render, before range, dropouts and noise: for tests and ground truth.
  const std::vector<float>& trueDepth() const { return z_true_; }
  const std::vector<int>& hitId() const { return hit_id_; }
  int skippedShapes() const { return skipped_; }

 private:
  DepthCameraParams params_;
  Eigen::Isometry3d X_WorldCamera_;
  double fx_, fy_, cx_, cy_;
  std::vector<float> normals_;  // table of standard normals
  std::uint64_t rng_state_ = 0;
  std::vector<float> z_true_;
  std::vector<float> cos_incidence_;  // squared
  std::vector<int> hit_id_;
  std::vector<float> jitter_u_, jitter_v_;
  int skipped_ = 0;
};

}  // namespace hwall::sim
