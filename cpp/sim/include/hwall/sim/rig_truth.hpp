// Ground truth of the simulated user in the rig's frames, for /hwall/sim/truth (evaluation
// only): head and palm in the robot base (iiwa_link_0), the palm's contact wrench on the board
// about the panel origin in the panel frame.
#pragma once

#include <Eigen/Geometry>

#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/user.hpp"

namespace hwall::sim {

struct RigTruth {
  Eigen::Isometry3d X_BaseHead = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_BasePalm = Eigen::Isometry3d::Identity();
  Eigen::Vector3d f_Panel_N = Eigen::Vector3d::Zero();     // force of the palm on the board, panel axes
  Eigen::Vector3d tau_Panel_Nm = Eigen::Vector3d::Zero();  // its moment about the panel origin, panel axes
  bool in_contact = false;
};

// Expresses `user` (world frame) in the frames of `rig`'s current configuration.
RigTruth rigTruth(const RigWorld& rig, const UserTruth& user);

}  // namespace hwall::sim
