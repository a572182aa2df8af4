// Markerless camera-to-robot calibration: the depth camera's pose in the robot base frame
// (X_BaseCamera, the optical frame), found by registering the robot's own surfaces (the
// URDF's collision shapes posed by forward kinematics at each view's joint state:
// robot_surface.hpp) to the depth clouds of a few arm poses. One rigid transform for all
// views (the camera does not move, the arm does): a point-to-plane ICP whose correspondences
// are found per view (PCL kd-tree over that view's model) and whose step is PCL's linear
// least-squares point-to-plane estimate over all views' pairs at once. The correspondence
// gate shrinks stage by stage (far from the guess first, then only the surface's noise).
// Bad input is refused with a result and a diagnostic naming the problem and the fix, never
// a pose. No ROS. docs/tracking.md, "Camera calibration".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "hwall/tracking/robot_shapes.hpp"

namespace hwall::tracking {

// One arm pose: the cloud's points in the camera's optical frame (NaN = no return, any
// order: an organised cloud's points as they come) and the joint state nearest its stamp:
// the measured positions and, for elastic joints, the measured joint torques (the arm's
// links sag under gravity by tau_J / K from where a motor-side position puts them).
struct CalibrationView {
  std::vector<Eigen::Vector3f> p_Camera_m;
  Eigen::VectorXd q_rad;
  Eigen::VectorXd tau_J_Nm;  // empty: not given (rigid joints, or positions measured on the link side)
};

struct CalibrationParams {
  int min_views = 3;                     // fewer arm poses are refused
  // The joints' stiffness (the controller's joint_stiffness_Nm_per_rad, controller.yaml): the
  // links are posed at q - tau_J / K, the controller's link-side estimate. Empty: q as given.
  Eigen::VectorXd joint_stiffness_Nm_per_rad;
  double surface_spacing_m = 0.008;      // model points on the shapes' surfaces
  std::vector<std::string> exclude_links{"board_link"};  // not seen by the camera (the board is transparent)
  double cloud_voxel_m = 0.01;           // the cloud is voxel-downsampled first
  double normal_radius_m = 0.03;         // the cloud's normals: PCA of the neighbours within this
  double max_normal_angle_deg = 45.0;    // a pair whose normals differ more is not one surface (the floor by the cart)
  std::vector<double> gates_m{0.15, 0.10, 0.06, 0.04, 0.03};  // correspondence distance per stage (the first: the guess's error)
  int max_iterations_per_stage = 40;
  double converged_translation_m = 1e-5;  // a stage ends when a step moves less than both
  double converged_rotation_rad = 1e-5;
  int min_points_per_view = 300;         // robot points (pairs in the last stage) each view must give
  double max_rms_m = 0.012;              // point-to-plane RMS of the last stage's pairs beyond which the fit is refused
  double max_correction_m = 0.3;         // a result farther than this from the guess is refused ...
  double max_correction_deg = 15.0;      // ... or turned more than this
};

enum class CalibrationResult {
  kOk,
  kTooFewViews,     // fewer than min_views arm poses
  kBadInput,        // a view without valid points, a joint state (or torque) of the wrong size or not finite, a non-finite guess, bad params
  kNoRobotPoints,   // a view's cloud has too few points on the robot's surfaces (not in view, or the guess too far off)
  kNotConverged,    // the last stage did not settle within max_iterations_per_stage
  kPoorFit,         // the residual or the correction is implausible: a wrong match
};
const char* toString(CalibrationResult result);

struct CalibrationOutput {
  CalibrationResult result = CalibrationResult::kBadInput;
  std::string diagnostic;                                        // why not (empty when kOk)
  Eigen::Isometry3d X_BaseCamera = Eigen::Isometry3d::Identity();  // kOk only
  int iterations = 0;                                            // all stages
  double rms_m = 0.0;                                            // point-to-plane, last stage's pairs
  std::vector<int> points_per_view;                              // pairs per view, last stage
  double correction_m = 0.0, correction_deg = 0.0;               // result against the guess
};

// X_BaseCamera_guess: the camera's pose as measured (tape and level, the launch file's
// camera_pose); within about gates_m[0] at the robot of the true one.
CalibrationOutput calibrateCamera(const RobotShapes& shapes, const std::vector<CalibrationView>& views,
                                  const Eigen::Isometry3d& X_BaseCamera_guess, const CalibrationParams& params = {});

// Translation (m) and rotation angle (deg) between two poses: the calibration's error figures.
double translationError_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double rotationError_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace hwall::tracking
