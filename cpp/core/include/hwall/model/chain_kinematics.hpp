// Forward kinematics of a KDL chain with every frame on the way and the moving joints' axes:
// what Jacobians of points on any link (the map builder's panel and collision spheres) are
// made of. The same products as KDL's ChainFkSolverPos_recursive (X = X * segment.pose(q)),
// one pass, into buffers sized once (no allocation per call).
#pragma once

#include <Eigen/Core>
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>

#include <vector>

namespace hwall::model {

// Buffers for one chain (ChainKinematics(chain) sizes them).
struct ChainKinematics {
  ChainKinematics() = default;
  explicit ChainKinematics(const KDL::Chain& chain);

  // X_BaseFrame[k]: frame k of the chain in its base frame (0 = base: identity; k = the
  // k-th segment's link; the last = the tip), as RobotModel::frameNames() numbers them.
  std::vector<KDL::Frame> X_BaseFrame;
  // Per moving joint j (chain order), base frame: its unit axis and a point on it (the
  // joint origin), and whether it translates along the axis (prismatic) or turns about it.
  Eigen::Matrix3Xd axis_Base;
  Eigen::Matrix3Xd point_Base_m;
  std::vector<bool> prismatic;
  // Per moving joint j: the index in X_BaseFrame of the first frame it moves (its segment's
  // link); joint j moves frame k exactly when jointFrame[j] <= k.
  std::vector<int> joint_frame;
};

// Fills `out` (made by ChainKinematics(chain)) for the joint values q (chain.getNrOfJoints()
// of them); with_axes false skips the axes and points. Returns false (and leaves `out`
// unspecified) if a joint value is NaN or infinite.
bool computeChainKinematics(const KDL::Chain& chain, const double* q, bool with_axes, ChainKinematics& out);

}  // namespace hwall::model
