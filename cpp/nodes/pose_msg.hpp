// Eigen pose -> geometry_msgs/Pose and Eigen vector -> any x/y/z message (Point, Vector3),
// shared by the nodes. Writes into the caller's message, so
// a realtime publisher's preallocated message is filled without a copy.
#pragma once

#include <Eigen/Geometry>
#include <geometry_msgs/Pose.h>

namespace hwall::nodes {

template <class XyzMsg>
inline void toXyzMsg(const Eigen::Vector3d& v, XyzMsg& m) {
  m.x = v.x();
  m.y = v.y();
  m.z = v.z();
}

inline void toPoseMsg(const Eigen::Isometry3d& X, geometry_msgs::Pose& pose) {
  toXyzMsg(X.translation(), pose.position);
  const Eigen::Quaterniond q(X.linear());
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  pose.orientation.w = q.w();
}

}  // namespace hwall::nodes
