// The markerless camera calibration (hwall/tracking/camera_calibration.hpp) and its model
// (robot_surface.hpp) on synthetic clouds: the rig's collision shapes and the floor rendered
// by the simulated Kinect (tracking_scene.hpp) from a true camera pose, the calibration
// started from that pose with a known error.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "hwall/sim/depth_camera.hpp"
#include "hwall/testing/tracking_scene.hpp"
#include "hwall/tracking/camera_calibration.hpp"
#include "hwall/tracking/robot_surface.hpp"

namespace {

namespace tr = hwall::tracking;
namespace ht = hwall::testing;
namespace hs = hwall::sim;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

const tr::RobotShapes& rig() {
  static const tr::RobotShapes shapes = tr::RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  return shapes;
}

// Arm poses within the joint limits, the board in front of the robot: home and three others.
std::vector<Eigen::VectorXd> poses() {
  std::vector<Eigen::VectorXd> out;
  const double deg[4][7] = {{0, 30, 0, -90, 0, -30, 0},
                            {35, 40, 0, -75, 0, -35, 0},
                            {-35, 20, 20, -100, 0, -40, 30},
                            {10, 55, -20, -60, 30, -20, -30}};
  for (const auto& row : deg) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) q[j] = row[j] * kDeg;
    out.push_back(q);
  }
  return out;
}

Eigen::Isometry3d offset(const Eigen::Vector3d& t_m, const Eigen::Vector3d& axis, double angle_deg) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = t_m;
  X.linear() = Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
  return X;
}

// Views of the floor and (with_robot) the robot from the camera at
// X_WorldCamera, at the given joint states.
std::vector<tr::CalibrationView> render(const std::vector<Eigen::VectorXd>& qs, const Eigen::Isometry3d& X_WorldCamera,
                                        bool noise, bool with_robot = true) {
  hs::DepthCameraParams params;
  params.noise = noise;
  params.seed = 7;
  hs::DepthCamera camera(params, X_WorldCamera);
  std::vector<tr::CalibrationView> views;
  for (const Eigen::VectorXd& q : qs) {
    std::vector<hs::RayPrimitive> scene;
    ht::addFloor(scene);
    if (with_robot) ht::addRobot(rig(), q, scene);
    hs::DepthCloud cloud;
    camera.render(scene, cloud);
    views.push_back({cloud.points, q, {}});
  }
  return views;
}

Eigen::Isometry3d trueBaseCamera() { return ht::X_WorldBase().inverse() * hs::defaultKinectPose(); }

TEST(RobotSurface, PointsLieOnTheShapesWithOutwardNormalsAndSkipTheBoard) {
  const Eigen::VectorXd q = poses()[0];
  const tr::SurfacePoints s = tr::sampleRobotSurface(rig(), q, 0.01, {"board_link"});
  ASSERT_GT(s.size(), 5000u);
  std::vector<tr::PosedShape> outer, inner;
  rig().pose(q, 0.0005, outer);
  rig().pose(q, -0.0005, inner);
  const auto& shapes = rig().shapes();
  for (std::size_t k = 0; k < s.size(); k += 7) {
    EXPECT_NEAR(s.n_Base[k].norm(), 1.0f, 1e-5f);
    bool on_one = false;
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      if (shapes[i].link == "board_link") continue;  // excluded: every point is on another shape
      // On this shape's surface (inside it padded by +0.5 mm, outside it shrunk by 0.5 mm)
      // with the normal pointing out (a step along it leaves the shape).
      if (outer[i].contains(s.p_Base_m[k]) && !inner[i].contains(s.p_Base_m[k]) &&
          !outer[i].contains(s.p_Base_m[k] + 0.002f * s.n_Base[k]))
        on_one = true;
    }
    EXPECT_TRUE(on_one) << "point " << k << " is on no shape's surface with an outward normal";
  }
  const tr::SurfacePoints with_board = tr::sampleRobotSurface(rig(), q, 0.01, {});
  EXPECT_GT(with_board.size(), s.size() + 1000u) << "the board's faces (0.4 x 0.3 m) are sampled when not excluded";
  EXPECT_THROW(tr::sampleRobotSurface(rig(), q, 0.0, {}), std::invalid_argument);
}

TEST(RobotSurface, FacingKeepsTheSideTowardTheEye) {
  const tr::SurfacePoints s = tr::sampleRobotSurface(rig(), poses()[0], 0.01, {"board_link"});
  const Eigen::Vector3f eye = trueBaseCamera().translation().cast<float>();
  const tr::SurfacePoints f = tr::facing(s, eye);
  EXPECT_GT(f.size(), s.size() / 4);
  EXPECT_LT(f.size(), 3 * s.size() / 4);
  for (std::size_t k = 0; k < f.size(); ++k) EXPECT_GT(f.n_Base[k].dot(eye - f.p_Base_m[k]), 0.0f);
}

TEST(CameraCalibration, RecoversAKnownOffsetFromNoisyClouds) {
  const Eigen::Isometry3d X_true = trueBaseCamera();
  const std::vector<tr::CalibrationView> views = render(poses(), hs::defaultKinectPose(), /*noise=*/true);
  // The guess: 40 mm and 2.5 deg off, as a tape and a level leave it.
  const Eigen::Isometry3d X_guess = X_true * offset({0.03, -0.02, 0.018}, {0.3, 1.0, -0.4}, 2.5);
  ASSERT_GT(tr::translationError_m(X_guess, X_true), 0.035);
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, X_guess);
  ASSERT_EQ(out.result, tr::CalibrationResult::kOk) << out.diagnostic;
  EXPECT_LT(tr::translationError_m(out.X_BaseCamera, X_true), 0.005);
  EXPECT_LT(tr::rotationError_deg(out.X_BaseCamera, X_true), 0.5);
  EXPECT_GT(out.iterations, 1);
  for (int n : out.points_per_view) EXPECT_GE(n, 300);
}

TEST(CameraCalibration, ExactCloudsGiveTheTruePoseToAMillimetre) {
  const Eigen::Isometry3d X_true = trueBaseCamera();
  const std::vector<tr::CalibrationView> views = render(poses(), hs::defaultKinectPose(), /*noise=*/false);
  const Eigen::Isometry3d X_guess = X_true * offset({-0.04, 0.03, 0.0}, {1.0, 0.2, 0.5}, 3.0);
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, X_guess);
  ASSERT_EQ(out.result, tr::CalibrationResult::kOk) << out.diagnostic;
  EXPECT_LT(tr::translationError_m(out.X_BaseCamera, X_true), 0.001);
  EXPECT_LT(tr::rotationError_deg(out.X_BaseCamera, X_true), 0.1);
  EXPECT_LT(out.rms_m, 0.002);
}

TEST(CameraCalibration, PosesElasticJointsAtTheLinkSideEstimate) {
  // The camera sees the links where q - tau_J / K puts them; the views carry the motor-side
  // q and tau_J. Posed at q as given, the arm would be off by the deflection.
  const Eigen::Isometry3d X_true = trueBaseCamera();
  Eigen::VectorXd K(7), tau(7);
  K << 10000, 10000, 6000, 6000, 4000, 2000, 2000;
  tau << 0.0, -60.0, 0.0, 25.0, 0.0, 6.0, 0.0;  // a sagging arm's gravity torques, of the rig's order
  std::vector<Eigen::VectorXd> links;
  for (const Eigen::VectorXd& q : poses()) links.push_back(q - tau.cwiseQuotient(K));
  std::vector<tr::CalibrationView> views = render(links, hs::defaultKinectPose(), /*noise=*/false);
  for (std::size_t v = 0; v < views.size(); ++v) {
    views[v].q_rad = poses()[v];
    views[v].tau_J_Nm = tau;
  }
  const Eigen::Isometry3d X_guess = X_true * offset({0.02, 0.02, -0.02}, {0.0, 1.0, 0.3}, 2.0);
  tr::CalibrationParams params;
  params.joint_stiffness_Nm_per_rad = K;
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, X_guess, params);
  ASSERT_EQ(out.result, tr::CalibrationResult::kOk) << out.diagnostic;
  EXPECT_LT(tr::translationError_m(out.X_BaseCamera, X_true), 0.001);
  EXPECT_LT(tr::rotationError_deg(out.X_BaseCamera, X_true), 0.1);
  // Without the stiffness the links are posed at the motor side: a worse fit.
  const tr::CalibrationOutput rigid = tr::calibrateCamera(rig(), views, X_guess);
  ASSERT_EQ(rigid.result, tr::CalibrationResult::kOk) << rigid.diagnostic;
  EXPECT_GT(tr::translationError_m(rigid.X_BaseCamera, X_true), 2.0 * tr::translationError_m(out.X_BaseCamera, X_true));
  // A stiffness without the torques is bad input.
  views[1].tau_J_Nm.resize(0);
  EXPECT_EQ(tr::calibrateCamera(rig(), views, X_guess, params).result, tr::CalibrationResult::kBadInput);
}

TEST(CameraCalibration, RefusesTooFewViews) {
  const std::vector<Eigen::VectorXd> qs = poses();
  const std::vector<tr::CalibrationView> views =
      render({qs[0], qs[1]}, hs::defaultKinectPose(), /*noise=*/false);
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, trueBaseCamera());
  EXPECT_EQ(out.result, tr::CalibrationResult::kTooFewViews);
  EXPECT_NE(out.diagnostic.find("at least 3"), std::string::npos) << out.diagnostic;
}

TEST(CameraCalibration, RefusesCloudsWithoutTheRobot) {
  // The floor only (the camera looking elsewhere, or the arm out of view): nothing to match.
  const std::vector<tr::CalibrationView> views = render(poses(), hs::defaultKinectPose(), true, /*with_robot=*/false);
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, trueBaseCamera());
  EXPECT_EQ(out.result, tr::CalibrationResult::kNoRobotPoints) << out.diagnostic;
  EXPECT_NE(out.diagnostic.find("view 0"), std::string::npos) << out.diagnostic;
  EXPECT_TRUE(out.X_BaseCamera.isApprox(Eigen::Isometry3d::Identity())) << "no pose on a refusal";
}

TEST(CameraCalibration, RefusesAGuessFarFromTheTruth) {
  // Half a metre off: the robot's points are beyond every gate.
  const std::vector<tr::CalibrationView> views = render(poses(), hs::defaultKinectPose(), true);
  const Eigen::Isometry3d X_guess = trueBaseCamera() * offset({0.5, 0.0, 0.3}, {0, 1, 0}, 10.0);
  const tr::CalibrationOutput out = tr::calibrateCamera(rig(), views, X_guess);
  EXPECT_NE(out.result, tr::CalibrationResult::kOk);
  EXPECT_FALSE(out.diagnostic.empty());
}

TEST(CameraCalibration, RefusesBadInput) {
  std::vector<tr::CalibrationView> views = render(poses(), hs::defaultKinectPose(), false);
  std::vector<tr::CalibrationView> short_q = views;
  short_q[1].q_rad = Eigen::VectorXd::Zero(6);
  tr::CalibrationOutput out = tr::calibrateCamera(rig(), short_q, trueBaseCamera());
  EXPECT_EQ(out.result, tr::CalibrationResult::kBadInput);
  EXPECT_NE(out.diagnostic.find("view 1"), std::string::npos) << out.diagnostic;

  std::vector<tr::CalibrationView> nan_cloud = views;
  for (Eigen::Vector3f& p : nan_cloud[2].p_Camera_m) p.setConstant(std::numeric_limits<float>::quiet_NaN());
  out = tr::calibrateCamera(rig(), nan_cloud, trueBaseCamera());
  EXPECT_EQ(out.result, tr::CalibrationResult::kBadInput);
  EXPECT_NE(out.diagnostic.find("view 2"), std::string::npos) << out.diagnostic;

  Eigen::Isometry3d bad = trueBaseCamera();
  bad.translation().x() = std::numeric_limits<double>::infinity();
  out = tr::calibrateCamera(rig(), views, bad);
  EXPECT_EQ(out.result, tr::CalibrationResult::kBadInput);
}

}  // namespace
