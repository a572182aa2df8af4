// Eigen pose -> geometry_msgs/Pose, shared by the nodes. Writes into the caller's message, so
// a realtime publisher's preallocated message is filled without a copy.
#pragma once

#include <Eigen/Geometry>
#include <geometry_msgs/Pose.h>

namespace hwall::nodes {

inline void toPoseMsg(const Eigen::Isometry3d& X, geometry_msgs::Pose& pose) {
  pose.position.x = X.translation().x();
  pose.position.y = X.translation().y();
  pose.position.z = X.translation().z();
  const Eigen::Quaterniond q(X.linear());
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  pose.orientation.w = q.w();
}

}  // namespace hwall::nodes
