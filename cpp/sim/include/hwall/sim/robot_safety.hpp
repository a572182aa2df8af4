// The safety monitoring a KUKA Sunrise cell configures, as the simulated robot applies it:
// joint torque monitoring (each joint's measured torque within its limit) and Cartesian
// velocity monitoring (the speed of the monitored points of the arm and tool within a
// limit). A violation stops the arm as the configured stop category says (0: the brakes
// engage at once; 1: the drives brake the arm to rest, then the brakes engage), and the stop
// stays until an explicit release (RigWorld::releaseSafetyStop) and a new valid command.
// Sources and numbers: docs/simulator.md, "KUKA safety monitoring".
#pragma once

#include <Eigen/Core>

#include <cstdint>

namespace hwall::sim {

struct RobotSafetyConfig {
  bool enabled = false;
  Eigen::VectorXd joint_torque_limit_Nm;   // per joint (7), > 0; none: no torque monitoring
  double cartesian_speed_limit_mps = 0.0;  // 0: no Cartesian velocity monitoring
  std::uint64_t stop_category = 1;         // 0 or 1 (KUKA STOP 0 / STOP 1)
  // STOP 1: the drives' braking (joint damping on top of gravity compensation) and when it
  // ends (every joint slower than this, or after the time limit): then the brakes engage.
  double stop1_damping_Nm_s_rad = 50.0;
  double stop1_rest_speed_rad_s = 0.02;
  double stop1_max_duration_s = 0.5;
};

enum class SafetyStopReason : std::uint8_t {
  kNone,
  kJointTorque,    // a joint's measured torque beyond its monitoring limit
  kCartesianSpeed  // a monitored point faster than the Cartesian speed limit
};
const char* toString(SafetyStopReason reason);

struct SafetyCheck {
  SafetyStopReason reason = SafetyStopReason::kNone;
  int joint = -1;         // the joint (kJointTorque) or monitored point (kCartesianSpeed)
  double value = 0.0;     // the torque (N m) or speed (m/s) that violated the limit
};

// The first violation of the monitoring by the measured torques and the monitored points'
// speeds (m/s), or reason kNone.
SafetyCheck checkSafety(const RobotSafetyConfig& config, const Eigen::VectorXd& tau_measured_Nm,
                        const Eigen::VectorXd& point_speeds_mps);

}  // namespace hwall::sim
