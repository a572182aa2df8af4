#include "hwall/sim/rig_truth.hpp"

#include <dart/dynamics/BodyNode.hpp>

namespace hwall::sim {

RigTruth rigTruth(const RigWorld& rig, const UserTruth& user) {
  const Eigen::Isometry3d X_WorldBase = rig.skeleton()->getBodyNode("iiwa_link_0")->getWorldTransform();
  const Eigen::Isometry3d X_WorldPanel = rig.skeleton()->getBodyNode("panel")->getWorldTransform();
  const Eigen::Isometry3d X_BaseWorld = X_WorldBase.inverse();
  RigTruth truth;
  truth.X_BaseHead = X_BaseWorld * user.X_WorldHead;
  truth.X_BasePalm = X_BaseWorld * user.X_WorldPalm;
  truth.in_contact = user.in_contact;
  if (user.in_contact) {
    // Move the moment from the centre of pressure to the panel origin, then rotate.
    const Eigen::Vector3d r_World = user.p_World_contact - X_WorldPanel.translation();
    const Eigen::Vector3d tau_World_atPanel = user.tau_World_onBoard + r_World.cross(user.f_World_onBoard);
    const Eigen::Matrix3d R_PanelWorld = X_WorldPanel.linear().transpose();
    truth.f_Panel_N = R_PanelWorld * user.f_World_onBoard;
    truth.tau_Panel_Nm = R_PanelWorld * tau_World_atPanel;
  }
  return truth;
}

}  // namespace hwall::sim
