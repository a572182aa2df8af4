// hwall::model::RobotModel on the rig's URDF: geometry of the flange and panel, the wall
// orientation of the panel, limits from the URDF, the Jacobian, and the factory's errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <fstream>
#include <random>
#include <string>

#include "hwall/model/robot_model.hpp"

// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::model::RobotData;
using hwall::model::RobotModel;
using hwall::model::RobotModelError;
using hwall::model::RobotModelErrorKind;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kFlangeHeight_m = 1.266;
constexpr double kToolLength_m = 0.1275;
constexpr double kBoardThickness_m = 0.005;

Eigen::VectorXd homeWithYaw(double yaw_rad) {
  // The authors' home pose (0, 30, 0, -90, 0, -30, 0) deg turned by A1: the flange then has
  // the paper's wall orientation R_BaseFlange = Rz(yaw) * Ry(pi/2).
  Eigen::VectorXd q(7);
  q << yaw_rad, 30 * kDeg, 0, -90 * kDeg, 0, -30 * kDeg, 0;
  return q;
}

// Expects a message to contain `part`, printing the whole message when it does not.
void expectMentions(const std::string& message, const std::string& part) {
  EXPECT_NE(message.find(part), std::string::npos) << "message does not mention '" << part << "': " << message;
}

RobotModelError catchModelError(const std::string& path, const std::string& base, const std::string& tip) {
  try {
    RobotModel::fromUrdfFile(path, base, tip);
  } catch (const RobotModelError& e) {
    return e;
  }
  ADD_FAILURE() << "no RobotModelError for " << path << " " << base << " -> " << tip;
  return RobotModelError(RobotModelErrorKind::kBadUrdf, "");
}

std::string writeTempFile(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream out(path);
  out << text;
  return path;
}

TEST(RobotModel, ChainAndJointNamesOfTheRig) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  ASSERT_EQ(model.numJoints(), 7);
  for (int j = 0; j < 7; ++j) EXPECT_EQ(model.jointNames()[j], "iiwa_joint_" + std::to_string(j + 1));
  EXPECT_EQ(model.baseFrame(), "iiwa_link_0");
  EXPECT_EQ(model.tipFrame(), "panel");
  EXPECT_EQ(model.frameIndex("iiwa_link_0"), 0);
  EXPECT_EQ(model.frameNames()[model.frameIndex("iiwa_link_ee")], "iiwa_link_ee");
}

TEST(RobotModel, LimitsComeFromTheUrdf) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  const double upper_deg[7] = {170, 120, 170, 120, 170, 120, 175};
  const double velocity_deg_s[7] = {98, 98, 100, 130, 140, 180, 180};
  const double effort_Nm[7] = {176, 176, 110, 110, 110, 40, 40};
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(model.limits().upper_rad[j], upper_deg[j] * kDeg, 1e-12) << "A" << j + 1;
    EXPECT_NEAR(model.limits().lower_rad[j], -upper_deg[j] * kDeg, 1e-12) << "A" << j + 1;
    EXPECT_NEAR(model.limits().velocity_rad_s[j], velocity_deg_s[j] * kDeg, 1e-12) << "A" << j + 1;
    EXPECT_DOUBLE_EQ(model.limits().effort_Nm[j], effort_Nm[j]) << "A" << j + 1;
  }
}

TEST(RobotModel, FlangeAndPanelHeightsAtZero) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  RobotData data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(7);

  const Eigen::Isometry3d X_BaseFlange = frameForwardKinematics(model, data, q, "iiwa_link_ee");
  EXPECT_NEAR(X_BaseFlange.translation().x(), 0.0, 1e-9);
  EXPECT_NEAR(X_BaseFlange.translation().y(), 0.0, 1e-9);
  EXPECT_NEAR(X_BaseFlange.translation().z(), kFlangeHeight_m, 1e-9);
  EXPECT_TRUE(X_BaseFlange.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));

  const Eigen::Isometry3d X_BasePanel = forwardKinematics(model, data, q);
  EXPECT_NEAR(X_BasePanel.translation().x(), 0.0, 1e-9);
  EXPECT_NEAR(X_BasePanel.translation().y(), 0.0, 1e-9);
  EXPECT_NEAR(X_BasePanel.translation().z(), kFlangeHeight_m + kToolLength_m + kBoardThickness_m, 1e-9);

  // Panel axes in the flange frame: x = flange y, y = -flange x, z = flange z.
  const Eigen::Matrix3d R_FlangePanel = X_BaseFlange.linear().transpose() * X_BasePanel.linear();
  EXPECT_TRUE(R_FlangePanel.col(0).isApprox(Eigen::Vector3d::UnitY(), 1e-12)) << R_FlangePanel;
  EXPECT_TRUE(R_FlangePanel.col(1).isApprox(-Eigen::Vector3d::UnitX(), 1e-12)) << R_FlangePanel;
  EXPECT_TRUE(R_FlangePanel.col(2).isApprox(Eigen::Vector3d::UnitZ(), 1e-12)) << R_FlangePanel;

  EXPECT_TRUE(frameForwardKinematics(model, data, q, 0).isApprox(Eigen::Isometry3d::Identity(), 0.0));
}

TEST(RobotModel, PanelAxesAtTheWallOrientation) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  RobotData data(model);
  for (double yaw_deg = -45; yaw_deg <= 45; yaw_deg += 15) {
    const double g = yaw_deg * kDeg;
    const Eigen::VectorXd q = homeWithYaw(g);
    const Eigen::Matrix3d R_BaseFlange = frameForwardKinematics(model, data, q, "iiwa_link_ee").linear();
    const Eigen::Matrix3d R_expected =
        (Eigen::AngleAxisd(g, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    ASSERT_LT((R_BaseFlange - R_expected).cwiseAbs().maxCoeff(), 1e-12) << "yaw " << yaw_deg;
    EXPECT_NEAR(R_BaseFlange(2, 0), -1.0, 1e-12) << "flange x should point down";

    const Eigen::Matrix3d R_BasePanel = forwardKinematics(model, data, q).linear();
    EXPECT_LT((R_BasePanel.col(2) - Eigen::Vector3d(std::cos(g), std::sin(g), 0)).norm(), 1e-9) << yaw_deg;
    EXPECT_LT((R_BasePanel.col(0) - Eigen::Vector3d(-std::sin(g), std::cos(g), 0)).norm(), 1e-9) << yaw_deg;
    EXPECT_LT((R_BasePanel.col(1) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-9) << yaw_deg;
  }
}

TEST(RobotModel, JacobianMatchesFiniteDifferencesOfForwardKinematics) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  RobotData data(model);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) {
      q[j] = model.limits().lower_rad[j] + unit(rng) * (model.limits().upper_rad[j] - model.limits().lower_rad[j]);
    }
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = tipJacobian(model, data, q);
    for (int j = 0; j < 7; ++j) {
      Eigen::VectorXd q_plus = q, q_minus = q;
      q_plus[j] += h;
      q_minus[j] -= h;
      const Eigen::Isometry3d X_plus = forwardKinematics(model, data, q_plus);
      const Eigen::Isometry3d X_minus = forwardKinematics(model, data, q_minus);
      const Eigen::Vector3d v = (X_plus.translation() - X_minus.translation()) / (2 * h);
      const Eigen::AngleAxisd dR(X_plus.linear() * X_minus.linear().transpose());
      const Eigen::Vector3d w = dR.axis() * dR.angle() / (2 * h);
      EXPECT_LT((J.col(j).head<3>() - v).norm(), 1e-6) << "trial " << trial << " joint " << j;
      EXPECT_LT((J.col(j).tail<3>() - w).norm(), 1e-6) << "trial " << trial << " joint " << j;
    }
  }
}

TEST(RobotModel, ForwardKinematicsAndJacobianDoNotAllocate) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  RobotData data(model);
  const int flange = model.frameIndex("iiwa_link_ee");
  Eigen::VectorXd q = homeWithYaw(0.2);
  double checksum = 0.0;
  g_allocations = 0;
  g_count_allocations = true;
  for (int tick = 0; tick < 1000; ++tick) {
    q[2] = 1e-3 * tick;
    checksum += forwardKinematics(model, data, q).translation().x();
    checksum += frameForwardKinematics(model, data, q, flange).translation().z();
    checksum += tipJacobian(model, data, q)(0, 1);
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(std::isfinite(checksum));

  // The counter itself works: building a model allocates.
  g_count_allocations = true;
  const RobotModel another = RobotModel::fromUrdfFile(kRigUrdf);
  g_count_allocations = false;
  EXPECT_GT(g_allocations, 0);
}

TEST(RobotModel, OtherBaseAndTipFrames) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf, "world", "iiwa_link_ee");
  RobotData data(model);
  const Eigen::Isometry3d X_WorldFlange = forwardKinematics(model, data, Eigen::VectorXd::Zero(7));
  EXPECT_NEAR(X_WorldFlange.translation().z(), 0.84 + kFlangeHeight_m, 1e-9);
  EXPECT_EQ(model.frameNames().front(), "world");
}

TEST(RobotModelErrors, MissingFileNamesThePath) {
  const std::string path = testing::TempDir() + "no_such_rig.urdf";
  const RobotModelError e = catchModelError(path, "iiwa_link_0", "panel");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kFileNotFound);
  expectMentions(e.what(), path);
  expectMentions(e.what(), "does not exist");
}

TEST(RobotModelErrors, BadXmlSaysItCannotParse) {
  const std::string path = writeTempFile("broken_rig.urdf", "<robot name='r'><link name='a'></robot");
  const RobotModelError e = catchModelError(path, "iiwa_link_0", "panel");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kBadUrdf);
  expectMentions(e.what(), "could not parse URDF");
  expectMentions(e.what(), path);
}

TEST(RobotModelErrors, XmlThatIsNoUrdfSaysSo) {
  const std::string path = writeTempFile("world_only.urdf", "<?xml version='1.0'?><world name='w'/>");
  const RobotModelError e = catchModelError(path, "iiwa_link_0", "panel");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kBadUrdf);
  expectMentions(e.what(), "'robot' element");  // urdfdom's own reason, passed on

  const std::string no_limits = writeTempFile(
      "no_limits.urdf",
      "<robot name='r'><link name='a'/><link name='b'/>"
      "<joint name='elbow' type='revolute'><parent link='a'/><child link='b'/></joint></robot>");
  const RobotModelError e_limits = catchModelError(no_limits, "a", "b");
  EXPECT_EQ(e_limits.kind(), RobotModelErrorKind::kBadUrdf);
  expectMentions(e_limits.what(), "elbow");
}

TEST(RobotModelErrors, MissingFrameNamesItAndListsTheLinks) {
  const RobotModelError e = catchModelError(kRigUrdf, "iiwa_link_0", "paddle");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kMissingFrame);
  expectMentions(e.what(), "'paddle'");
  expectMentions(e.what(), "panel");
  expectMentions(e.what(), "iiwa_link_ee");

  const RobotModelError e_base = catchModelError(kRigUrdf, "iiwa_base", "panel");
  EXPECT_EQ(e_base.kind(), RobotModelErrorKind::kMissingFrame);
  expectMentions(e_base.what(), "'iiwa_base'");
}

TEST(RobotModelErrors, FewerThanSixJoints) {
  const RobotModelError e = catchModelError(kRigUrdf, "iiwa_link_0", "iiwa_link_5");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kTooFewJoints);
  expectMentions(e.what(), "5 moving joints");
  expectMentions(e.what(), "at least 6");
}

TEST(RobotModelErrors, TipNotBelowBase) {
  const RobotModelError e = catchModelError(kRigUrdf, "panel", "iiwa_link_0");
  EXPECT_EQ(e.kind(), RobotModelErrorKind::kFrameNotBelowBase);
  expectMentions(e.what(), "'iiwa_link_0'");
  expectMentions(e.what(), "'panel'");
}

TEST(RobotModelErrors, WrongConfigurationSizeAndForeignData) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  RobotData data(model);
  try {
    forwardKinematics(model, data, Eigen::VectorXd::Zero(6));
    FAIL() << "a 6-vector was accepted for 7 joints";
  } catch (const std::invalid_argument& e) {
    expectMentions(e.what(), "6 entries");
    expectMentions(e.what(), "7 joints");
  }
  EXPECT_THROW(tipJacobian(model, data, Eigen::VectorXd::Zero(8)), std::invalid_argument);

  const RobotModel other = RobotModel::fromUrdfFile(kRigUrdf);
  try {
    forwardKinematics(other, data, Eigen::VectorXd::Zero(7));
    FAIL() << "RobotData of one model was accepted for another";
  } catch (const std::invalid_argument& e) {
    expectMentions(e.what(), "another RobotModel");
  }

  try {
    model.frameIndex("cart");
    FAIL() << "a frame off the chain was accepted";
  } catch (const std::invalid_argument& e) {
    expectMentions(e.what(), "'cart'");
    expectMentions(e.what(), "iiwa_link_7");
  }
  EXPECT_THROW(frameForwardKinematics(model, data, Eigen::VectorXd::Zero(7), 99), std::invalid_argument);
}

}  // namespace
