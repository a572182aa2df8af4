// Series-elastic joints: per joint a motor (reflected through the gear) with inertia B, and a
// spring K and damper D between the motor position theta and the link position q, in which
// the joint torque sensor sits (it reads tau_s = K (theta - q) + D (theta_dot - q_dot)).
// The motor gets the commanded torque, the link the spring torque, and within a step both get
// the SAME spring torque (action and reaction): RigWorld takes the spring at the step's start,
//   tau_s = K (theta_n - q_n) + D (thetadot_n - qdot_n+1),
// gives it to the link (DART: K (theta_n - q_n) + D thetadot_n as the joint force, the damper's
// -D qdot as DART's implicit joint damping) and then to the motor (motorVelocityAfterStep).
// With D = 0 that is symplectic Euler on the motor-spring-link system: no numerical damping
// (its energy stays within O(omega dt) of the start, forever), stable while the fastest
// motor-link mode has omega dt < 2 (fastestElasticMode_rad_s). The former scheme, implicit in
// the spring on each side separately (the motor felt K (theta_n+1 - q_n+1), the link K (theta_n
// - q_n+1)), damped the motor by K dt against the ground: 10 N m s/rad at A1, about 40 % of
// the motor mode's amplitude lost per period with no damper at all (docs/simulator.md).
// The robot's own joint torque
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

// The spring and damper's torque of a joint, K (theta - q) + D (thetadot - qdot): what the
// torque sensor reads (before its noise model) and what the link and the motor share.
double springTorque_Nm(double stiffness_Nm_rad, double damping_Nm_s_rad, double theta_rad, double thetadot_rad_s,
                       double q_rad, double qdot_rad_s);

// One joint's motor over one step dt: B (v' - v) / dt = tau_d - tau_s - d v' - f_c, with the
// step's spring torque tau_s (the very torque the link got), implicit in the motor's viscous
// friction d and with the Coulomb friction f_c as a stick-slip impulse: the new motor velocity.
struct MotorStep {
  double thetadot_rad_s;   // motor velocity before the step
  double tau_spring_Nm;    // the step's spring torque (springTorque_Nm, as the link got it)
  double tau_drive_Nm;     // tau_d, the commanded torque (after limits)
  double inertia_kg_m2;    // the apparent inertia B / (1 + K_T)
  double viscous_Nm_s_rad, coulomb_Nm;
  double dt_s;
};
double motorVelocityAfterStep(const MotorStep& m);

// The natural frequency (Hz) of a joint's motor on its spring with the link held still:
// sqrt(K / B_apparent) / (2 pi).
double lockedLinkMotorFrequency_Hz(double stiffness_Nm_rad, double apparent_inertia_kg_m2);

// The fastest undamped mode (rad/s) of the linearised motor-spring-link system at one pose:
// the largest omega of [K -K; -K K] x = omega^2 diag(M_link, B_apparent) x, M_link the links'
// joint-space mass matrix (n x n, symmetric positive definite), K and B_apparent per joint
// (n, > 0). The shared explicit spring step is stable for omega dt < 2 (docs/simulator.md).
double fastestElasticMode_rad_s(const Eigen::MatrixXd& M_link_kg_m2, const Eigen::VectorXd& stiffness_Nm_rad,
                                const Eigen::VectorXd& apparent_inertia_kg_m2);

}  // namespace hwall::sim
