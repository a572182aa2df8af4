// Series-elastic joints: per joint a motor (reflected through the gear) with inertia B, and a
// spring K and damper D between the motor position theta and the link position q, in which
// the joint torque sensor sits (it reads tau_s = K (theta - q) + D (theta_dot - q_dot)).
// The motor gets the commanded torque, the link the spring torque (RigWorld gives DART the
// spring as the joint's own implicit spring, resting at theta). The robot's own joint torque
// controller (KUKA's, under FRI torque mode) feeds the torque sensor back with a gain K_T,
//   u = (1 + K_T) tau_d - K_T tau_s,
// which makes the motor look K_T + 1 times lighter (Albu-Schaeffer, Ott, Hirzinger 2007):
//   B / (1 + K_T) theta_ddot + tau_s + tau_friction = tau_d.
// The friction here is the joint's residual friction under that torque control (the rig's
// joint_damping / joint_coulomb_friction, the same numbers the rigid rig applies on the link).
// Sources and numbers: docs/simulator.md, "Series-elastic joints".
#pragma once

#include <Eigen/Core>

#include <string>

namespace hwall::sim {

struct ElasticJointsConfig {
  bool enabled = false;                  // false: rigid joints (motor = link)
  Eigen::VectorXd stiffness_Nm_rad;      // K per joint (7), > 0; required when enabled
  Eigen::VectorXd damping_Nm_s_rad;      // D per joint (7), >= 0; none: zeros
  Eigen::VectorXd motor_inertia_kg_m2;   // B per joint (7), reflected through the gear, > 0
  double torque_feedback_gain = 0.0;     // K_T of the robot's joint torque controller, >= 0
  // What the robot reports as joint position and velocity: "motor" (the motor encoder over
  // the gear ratio, theta: what the iiwa measures) or "link" (q).
  std::string reported_position = "motor";
};

// One joint's motor over one step dt, implicit in the spring, the damper and the viscous
// friction (so that a stiff spring is stable at the 1 ms step), with Coulomb friction as a
// stick-slip impulse: the new motor velocity, given the link's state after the step.
struct MotorStep {
  double theta_rad, thetadot_rad_s;  // motor before the step
  double q_rad, qdot_rad_s;          // link after the step
  double tau_drive_Nm;               // tau_d, the commanded torque (after limits)
  double inertia_kg_m2;              // the apparent inertia B / (1 + K_T)
  double stiffness_Nm_rad, damping_Nm_s_rad;
  double viscous_Nm_s_rad, coulomb_Nm;
  double dt_s;
};
double motorVelocityAfterStep(const MotorStep& m);

// The natural frequency (Hz) of a joint's motor on its spring with the link held still:
// sqrt(K / B_apparent) / (2 pi). The stiffest mode the step must resolve (docs/simulator.md).
double lockedLinkMotorFrequency_Hz(double stiffness_Nm_rad, double apparent_inertia_kg_m2);

}  // namespace hwall::sim
