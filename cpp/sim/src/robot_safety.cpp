#include "hwall/sim/robot_safety.hpp"

#include <cmath>

namespace hwall::sim {

const char* toString(SafetyStopReason reason) {
  switch (reason) {
    case SafetyStopReason::kNone: return "none";
    case SafetyStopReason::kJointTorque: return "joint torque monitoring: a joint torque beyond its limit";
    case SafetyStopReason::kCartesianSpeed: return "Cartesian velocity monitoring: a monitored point too fast";
  }
  return "unknown";
}

SafetyCheck checkSafety(const RobotSafetyConfig& config, const Eigen::VectorXd& tau_measured_Nm,
                        const Eigen::VectorXd& point_speeds_mps) {
  SafetyCheck check;
  if (!config.enabled) return check;
  if (config.joint_torque_limit_Nm.size() == tau_measured_Nm.size()) {
    for (Eigen::Index j = 0; j < tau_measured_Nm.size(); ++j) {
      if (std::abs(tau_measured_Nm[j]) > config.joint_torque_limit_Nm[j]) {
        check.reason = SafetyStopReason::kJointTorque;
        check.joint = static_cast<int>(j);
        check.value = tau_measured_Nm[j];
        return check;
      }
    }
  }
  if (config.cartesian_speed_limit_mps > 0.0) {
    for (Eigen::Index p = 0; p < point_speeds_mps.size(); ++p) {
      if (point_speeds_mps[p] > config.cartesian_speed_limit_mps) {
        check.reason = SafetyStopReason::kCartesianSpeed;
        check.joint = static_cast<int>(p);
        check.value = point_speeds_mps[p];
        return check;
      }
    }
  }
  return check;
}

}  // namespace hwall::sim
