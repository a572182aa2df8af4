// hwall::sim::loadRigSkeleton: the DART skeleton of the rig is welded to the world, enforces
// its joint limits, carries the URDF's masses, and has the same forward kinematics as the
// KDL model (1000 random configurations within the joint limits).
#include <gtest/gtest.h>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Joint.hpp>
#include <dart/dynamics/WeldJoint.hpp>

#include <fstream>
#include <random>
#include <string>

#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_skeleton.hpp"

namespace {

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";

TEST(RigSkeleton, WeldedToTheWorldWithSevenDofsAndLimitsEnforced) {
  const dart::dynamics::SkeletonPtr skeleton = hwall::sim::loadRigSkeleton(kRigUrdf);
  ASSERT_NE(skeleton, nullptr);
  EXPECT_EQ(skeleton->getNumDofs(), 7u);
  EXPECT_EQ(skeleton->getRootJoint()->getType(), dart::dynamics::WeldJoint::getStaticType());
  EXPECT_EQ(skeleton->getRootBodyNode()->getName(), "cart");

  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(kRigUrdf);
  for (int j = 0; j < model.numJoints(); ++j) {
    const dart::dynamics::Joint* joint = skeleton->getJoint(model.jointNames()[j]);
    ASSERT_NE(joint, nullptr) << model.jointNames()[j];
    EXPECT_TRUE(joint->areLimitsEnforced()) << joint->getName();
    EXPECT_DOUBLE_EQ(joint->getPositionLowerLimit(0), model.limits().lower_rad[j]) << joint->getName();
    EXPECT_DOUBLE_EQ(joint->getPositionUpperLimit(0), model.limits().upper_rad[j]) << joint->getName();
  }
}

TEST(RigSkeleton, MassesFromTheUrdfAndMasslessFrames) {
  const dart::dynamics::SkeletonPtr skeleton = hwall::sim::loadRigSkeleton(kRigUrdf);
  EXPECT_DOUBLE_EQ(skeleton->getBodyNode("tool_link")->getMass(), 0.2);
  EXPECT_NEAR(skeleton->getBodyNode("board_link")->getMass(), 1190.0 * 0.40 * 0.30 * 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(skeleton->getBodyNode("iiwa_link_7")->getMass(), 0.40);
  // Frames without <inertial> must not get DART's default 1 kg.
  EXPECT_LT(skeleton->getBodyNode("panel")->getMass(), 1e-9);
  EXPECT_LT(skeleton->getBodyNode("iiwa_link_ee")->getMass(), 1e-9);
}

TEST(RigSkeleton, SameForwardKinematicsAsKdl) {
  const dart::dynamics::SkeletonPtr skeleton = hwall::sim::loadRigSkeleton(kRigUrdf);
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(kRigUrdf);
  hwall::model::RobotData data(model);
  const dart::dynamics::BodyNode* base = skeleton->getBodyNode("iiwa_link_0");
  const dart::dynamics::BodyNode* panel = skeleton->getBodyNode("panel");
  ASSERT_NE(base, nullptr);
  ASSERT_NE(panel, nullptr);
  std::vector<dart::dynamics::Joint*> joints;
  for (const std::string& name : model.jointNames()) joints.push_back(skeleton->getJoint(name));

  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double worst_position_m = 0.0, worst_rotation = 0.0;
  Eigen::VectorXd q(model.numJoints());
  for (int trial = 0; trial < 1000; ++trial) {
    for (int j = 0; j < model.numJoints(); ++j) {
      q[j] = model.limits().lower_rad[j] + unit(rng) * (model.limits().upper_rad[j] - model.limits().lower_rad[j]);
      joints[j]->setPosition(0, q[j]);
    }
    const Eigen::Isometry3d X_BasePanel_kdl = hwall::model::forwardKinematics(model, data, q);
    const Eigen::Isometry3d X_BasePanel_dart = panel->getTransform(base);
    worst_position_m =
        std::max(worst_position_m, (X_BasePanel_kdl.translation() - X_BasePanel_dart.translation()).norm());
    worst_rotation =
        std::max(worst_rotation, (X_BasePanel_kdl.linear() - X_BasePanel_dart.linear()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_position_m, 1e-9);
  EXPECT_LT(worst_rotation, 1e-9);
}

TEST(RigSkeleton, MissingFileNamesThePath) {
  const std::string path = testing::TempDir() + "no_such_rig.urdf";
  try {
    hwall::sim::loadRigSkeleton(path);
    FAIL() << "a missing file was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(RigSkeleton, UnloadableFileSaysDartCouldNotLoadIt) {
  const std::string path = testing::TempDir() + "broken_rig_for_dart.urdf";
  {
    std::ofstream out(path);
    out << "<robot name='r'><link name='a'></robot";
  }
  try {
    hwall::sim::loadRigSkeleton(path);
    FAIL() << "broken XML was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("could not load"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
