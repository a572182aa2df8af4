// hwall::model::kdlTreeFromUrdf must build the same KDL tree as ROS's kdl_parser (which
// hwall_core does not link, see urdf_to_kdl.hpp): same segments, joints, inertias and poses.
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "hwall/model/urdf_to_kdl.hpp"

namespace {

std::string readRigUrdf() {
  std::ifstream file(std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf");
  EXPECT_TRUE(file.good()) << "description/hwall_rig.urdf is missing";
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

void expectFramesNear(const KDL::Frame& a, const KDL::Frame& b, double tol) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.p(i), b.p(i), tol);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(a.M(i, j), b.M(i, j), tol);
  }
}

TEST(UrdfToKdl, SameTreeAsKdlParser) {
  const std::string xml = readRigUrdf();
  const KDL::Tree ours = hwall::model::kdlTreeFromUrdf(xml);
  KDL::Tree reference;
  ASSERT_TRUE(kdl_parser::treeFromString(xml, reference));

  ASSERT_EQ(ours.getNrOfSegments(), reference.getNrOfSegments());
  ASSERT_EQ(ours.getNrOfJoints(), reference.getNrOfJoints());
  for (const auto& [name, element] : reference.getSegments()) {
    const auto found = ours.getSegments().find(name);
    ASSERT_NE(found, ours.getSegments().end()) << "segment " << name << " missing";
    const KDL::Segment& a = GetTreeElementSegment(found->second);
    const KDL::Segment& b = GetTreeElementSegment(element);
    EXPECT_EQ(a.getJoint().getType(), b.getJoint().getType()) << name;
    EXPECT_EQ(a.getJoint().getName(), b.getJoint().getName()) << name;
    EXPECT_NEAR(a.getInertia().getMass(), b.getInertia().getMass(), 1e-12) << name;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(a.getInertia().getCOG()(i), b.getInertia().getCOG()(i), 1e-12) << name;
    }
    for (int i = 0; i < 9; ++i) {
      EXPECT_NEAR(a.getInertia().getRotationalInertia().data[i],
                  b.getInertia().getRotationalInertia().data[i], 1e-12)
          << name;
    }
    expectFramesNear(a.pose(0.3), b.pose(0.3), 1e-12);
  }
}

TEST(UrdfToKdl, SameForwardKinematicsOnRandomConfigurations) {
  const std::string xml = readRigUrdf();
  const KDL::Tree ours = hwall::model::kdlTreeFromUrdf(xml);
  KDL::Tree reference;
  ASSERT_TRUE(kdl_parser::treeFromString(xml, reference));
  KDL::Chain chain_ours, chain_reference;
  ASSERT_TRUE(ours.getChain("world", "panel", chain_ours));
  ASSERT_TRUE(reference.getChain("world", "panel", chain_reference));
  ASSERT_EQ(chain_ours.getNrOfJoints(), 7u);

  KDL::ChainFkSolverPos_recursive fk_ours(chain_ours), fk_reference(chain_reference);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  KDL::JntArray q(7);
  for (int trial = 0; trial < 200; ++trial) {
    for (unsigned i = 0; i < 7; ++i) q(i) = angle(rng);
    KDL::Frame X_WorldPanel_ours, X_WorldPanel_reference;
    ASSERT_GE(fk_ours.JntToCart(q, X_WorldPanel_ours), 0);
    ASSERT_GE(fk_reference.JntToCart(q, X_WorldPanel_reference), 0);
    expectFramesNear(X_WorldPanel_ours, X_WorldPanel_reference, 1e-12);
  }
}

TEST(UrdfToKdl, RefusesUnparsableXml) {
  try {
    hwall::model::kdlTreeFromUrdf("<robot name='x'><link name='a'></robot");
    FAIL() << "bad XML was accepted";
  } catch (const hwall::model::UrdfError& error) {
    EXPECT_NE(std::string(error.what()).find("could not be parsed"), std::string::npos);
  }
}

TEST(UrdfToKdl, RefusesFloatingJoint) {
  const std::string xml =
      "<robot name='r'><link name='a'/><link name='b'/>"
      "<joint name='free' type='floating'><parent link='a'/><child link='b'/></joint></robot>";
  try {
    hwall::model::kdlTreeFromUrdf(xml);
    FAIL() << "a floating joint was accepted";
  } catch (const hwall::model::UrdfError& error) {
    EXPECT_NE(std::string(error.what()).find("free"), std::string::npos) << error.what();
  }
}

}  // namespace
