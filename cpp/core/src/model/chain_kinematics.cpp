#include "hwall/model/chain_kinematics.hpp"

#include <cmath>

namespace hwall::model {

namespace {

bool isTranslational(const KDL::Joint& joint) {
  const KDL::Joint::JointType type = joint.getType();
  return type == KDL::Joint::TransAxis || type == KDL::Joint::TransX || type == KDL::Joint::TransY ||
         type == KDL::Joint::TransZ;
}

}  // namespace

ChainKinematics::ChainKinematics(const KDL::Chain& chain)
    : X_BaseFrame(chain.getNrOfSegments() + 1),
      axis_Base(3, chain.getNrOfJoints()),
      point_Base_m(3, chain.getNrOfJoints()) {
  for (unsigned int s = 0; s < chain.getNrOfSegments(); ++s) {
    const KDL::Joint& joint = chain.getSegment(s).getJoint();
    if (joint.getType() == KDL::Joint::Fixed) continue;
    prismatic.push_back(isTranslational(joint));
    joint_frame.push_back(static_cast<int>(s) + 1);
  }
}

bool computeChainKinematics(const KDL::Chain& chain, const double* q, bool with_axes, ChainKinematics& out) {
  const unsigned int segments = chain.getNrOfSegments();
  KDL::Frame X;  // identity: the base frame
  out.X_BaseFrame[0] = X;
  int j = 0;
  for (unsigned int s = 0; s < segments; ++s) {
    const KDL::Segment& segment = chain.getSegment(s);
    const KDL::Joint& joint = segment.getJoint();
    double q_j = 0.0;
    if (joint.getType() != KDL::Joint::Fixed) {
      q_j = q[j];
      if (!std::isfinite(q_j)) return false;
      if (with_axes) {
        const KDL::Vector axis = X.M * joint.JointAxis();
        const KDL::Vector point = X * joint.JointOrigin();
        for (int i = 0; i < 3; ++i) {
          out.axis_Base(i, j) = axis(i);
          out.point_Base_m(i, j) = point(i);
        }
      }
      ++j;
    }
    X = X * segment.pose(q_j);
    out.X_BaseFrame[s + 1] = X;
  }
  return true;
}

}  // namespace hwall::model
