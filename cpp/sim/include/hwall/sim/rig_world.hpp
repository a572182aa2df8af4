// The rig in DART: the iiwa on its cart with tool and board, driven like the real robot in
// torque mode (joint torques in; q, q-dot and the joint torque sensors out at every step).
//
// Lifecycle: RigWorld(config) loads the URDF and builds the world (throws on a bad config);
// then, per physics step, optionally setJointTorqueCommand(...) and applyExternalForce(...),
// then step(), then read state(). reset(q) puts the arm back at rest.
//
// The world owns the dart::simulation::World. Other parts of the rig (the simulated user, the
// depth camera) add their own skeletons to world() and apply their forces before step();
// step() advances the whole world by one time step, after which DART clears every
// skeleton's commands and external forces (so forces are set anew before every step).
#pragma once

#include <Eigen/Core>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/simulation/World.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hwall/sim/command_link.hpp"
#include "hwall/sim/joint_elasticity.hpp"
#include "hwall/sim/robot_safety.hpp"
#include "hwall/sim/torque_sensor.hpp"

namespace hwall::sim {

// The room around the rig: a floor (top at z = 0) and four walls, static boxes that collide
// with the arm and the user and that the depth camera sees. World frame: the robot stands
// at the origin, the user area is along +x.
struct RoomConfig {
  bool enabled = true;
  double x_min_m = -2.0;  // inner face of the wall behind the robot
  double x_max_m = 5.0;   // inner face of the wall beyond the user area
  double y_half_m = 3.5;  // inner faces of the side walls at y = +-y_half_m
  double height_m = 3.0;
  double wall_thickness_m = 0.1;
};

struct RigWorldConfig {
  std::string urdf_path;  // required: description/hwall_rig.urdf or a regenerated rig
  double time_step_s = 1e-3;  // physics step (1 kHz, the real robot's FRI rate)
  Eigen::Vector3d gravity_World_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81);
  // Per arm joint (7 values, joint order iiwa_joint_1..7); empty means all zero.
  Eigen::VectorXd q0_rad;                     // initial configuration, at rest
  Eigen::VectorXd joint_damping_Nm_s_rad;     // viscous friction, tau = -d * q-dot
  Eigen::VectorXd joint_coulomb_friction_Nm;  // dry friction (stiction up to this torque)
  // Model error: the simulated links' masses (and inertia tensors, same factor; centres of
  // mass unchanged) are the URDF's times these factors. `link_mass_scale` names links
  // (e.g. {"iiwa_link_4", 1.1}); `random_link_mass_error` > 0 additionally multiplies the
  // mass of every link that has one by a factor drawn uniformly from [1 - e, 1 + e]
  // (from `seed`), e.g. 0.1 for +-10 %.
  std::map<std::string, double> link_mass_scale;
  double random_link_mass_error = 0.0;
  // The robot holds the last command it received for at most this long (sim time since it
  // was sent); then the command is stale: with `brakes` the brakes engage, without them the
  // arm gets zero joint torque, so a controller that stops sending lets the arm fall rather
  // than repeat its last torque.
  double command_timeout_s = 0.01;
  TorqueSensorConfig torque_sensor;
  std::uint64_t seed = 1;  // torque sensor noise and random mass error
  // Self-collision between non-adjacent links (and iiwa_link_7-tool_link, which touch at
  // the flange) and between the arm and the cart.
  bool self_collision = true;
  RoomConfig room;

  // The realism parts (docs/simulator.md). Each is off by default, which is the ideal rig
  // (launch_ros1/config/sim_ideal.yaml): rigid joints, an instant link, no rate limit, no
  // safety monitoring, no brakes. launch_ros1/config/sim.yaml switches them all on.
  ElasticJointsConfig elastic_joints;
  CommandLinkConfig command_link;
  // The drives' torque rate limit (N m/s per joint, > 0): the applied torque moves toward
  // the command by at most this times the step. None: no limit.
  Eigen::VectorXd torque_rate_limit_Nm_s;
  RobotSafetyConfig safety;
  // The holding brakes: engaged at start-up and reset, when the command is stale or rejected
  // and at the end of a safety stop; released by the next valid command that arrives.
  bool brakes = false;
};

// Every problem of the config, one line each, naming the field and its valid range; empty
// when valid (the URDF itself is only checked by the constructor, which loads it). The
// ranges are the field list's (visitRigWorldFields, rig_world_fields.hpp); by hand only what
// it does not say: urdf_path given, gravity finite, the room's geometry.
std::vector<std::string> validateRigWorldConfig(const RigWorldConfig& config);

enum class CommandResult {
  kAccepted,      // stored (possibly clamped to the effort limits: see CommandStatus)
  kWrongSize,     // not one value per arm joint: rejected, the arm gets zero torque
  kNotFinite,     // a NaN or infinite value: rejected, the arm gets zero torque
};
const char* toString(CommandResult result);

enum class BrakeReason : std::uint8_t {
  kNone,             // released: the drives hold the arm
  kStartUp,          // since start-up or reset(), before the first valid command
  kCommandStale,     // no command newer than command_timeout_s (the link lost or stopped)
  kCommandRejected,  // the last command was malformed (wrong size, NaN)
  kSafetyStop        // a safety stop (RigState::safety_violation)
};
const char* toString(BrakeReason reason);

struct RigState {
  double time_s = 0.0;              // sim time after the step
  Eigen::VectorXd q_rad;            // joint positions after the step
  Eigen::VectorXd qdot_rad_s;       // joint velocities after the step
  // What each joint torque sensor reads (noise, bias, quantisation applied) and the true
  // torque it measures: the torque joint i transmits from link i-1 to link i about its axis
  // during the step (the motor torque minus friction and damping, plus the joint-limit
  // reaction), in the sign of the command. Elastic joints: the spring and damper of the state
  // reported with it, K (theta - q) + D (thetadot - qdot) (the torque the motor and the link
  // share in the next step; joint_elasticity.hpp).
  Eigen::VectorXd tau_measured_Nm;
  Eigen::VectorXd tau_transmitted_Nm;
  Eigen::VectorXd tau_applied_Nm;   // motor torque applied during the step (after clamping)
  bool command_stale = true;        // no fresh command: zero torque was applied
  bool command_clamped = false;     // some joint's command exceeded its effort limit
  bool command_rate_limited = false;  // some joint's torque was held back by the rate limit
  // The link side (q, q-dot: the links' true joint positions) and the motor side (theta over
  // the gear ratio). Rigid joints: both equal q. q_rad / qdot_rad_s above are what the robot
  // reports: elastic_joints.reported_position's side.
  Eigen::VectorXd q_link_rad, qdot_link_rad_s;
  Eigen::VectorXd theta_motor_rad, thetadot_motor_rad_s;
  // The command link: the age (sim time since it was sent) of the command the step applied
  // (-1: none yet), whether it was held (no newer one had arrived), and counts since start.
  double command_age_s = -1.0;
  bool command_held = false;
  std::uint64_t commands_sent = 0, commands_delivered = 0, commands_lost = 0, commands_superseded = 0;
  std::uint64_t held_steps = 0;  // steps that applied a command older than the previous step's
  // The brakes: engaged during this step (the motors do not move), and why.
  bool brakes_engaged = false;
  BrakeReason brake_reason = BrakeReason::kNone;
  // The safety monitoring: a stop is in force from the violation until releaseSafetyStop();
  // stopping: the STOP 1 braking ramp is running (the brakes follow).
  bool safety_stop = false;
  bool safety_stopping = false;
  SafetyCheck safety_violation;  // what triggered the stop in force (reason kNone: none)
};

class RigWorld {
 public:
  // Loads config.urdf_path and builds the world. Throws std::invalid_argument listing every
  // config problem, std::runtime_error if the URDF cannot be loaded.
  explicit RigWorld(const RigWorldConfig& config);

  int numJoints() const { return static_cast<int>(arm_dofs_.size()); }
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  const Eigen::VectorXd& effortLimits_Nm() const { return effort_limit_Nm_; }
  double timeStep_s() const { return config_.time_step_s; }
  double time_s() const { return world_->getTime(); }
  const RigWorldConfig& config() const { return config_; }

  // Sends a torque command (N m per joint, joint order of jointNames()) at the current sim
  // time. With the instant link it is the robot's command from the next step on; with
  // config.command_link it arrives after the link's delay (or is lost), and each step applies
  // the newest command that has arrived. The robot holds it until it becomes stale
  // (config.command_timeout_s after it was sent). Values beyond the URDF effort limits are
  // clamped at application. A rejected command (the result says why; checked at once, and
  // again on arrival) also replaces the robot's command, so the arm gets zero torque (or
  // the brakes) rather than the previous command until a valid command arrives.
  CommandResult setJointTorqueCommand(const Eigen::Ref<const Eigen::VectorXd>& tau_Nm);

  // Adds a force (world frame, N) at a point given in `body_name`'s frame for the next step
  // only. Throws std::invalid_argument for an unknown body.
  void applyExternalForce(const std::string& body_name, const Eigen::Vector3d& f_World_N,
                          const Eigen::Vector3d& p_Body_m = Eigen::Vector3d::Zero());

  // One physics step of the whole world; returns the state after it.
  const RigState& step();
  const RigState& state() const { return state_; }

  // Elastic joints: the fastest undamped motor-spring-link mode at the current pose (rad/s,
  // fastestElasticMode_rad_s with the links' mass matrix); 0 with rigid joints. The step is
  // stable for this times time_step_s < 2; the constructor refuses a rig past half of that at q0.
  double fastestElasticMode_rad_s() const;

  // Back to q (at rest), time and command unchanged. Throws if q is not one finite value per
  // joint or outside the joint limits. With brakes, they engage (kStartUp) until the next
  // valid command arrives; a safety stop in force is cleared (a restart of the robot).
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad);

  // Acknowledges a safety stop (the operator's release on the real cell): the monitoring
  // runs again; the brakes stay engaged until the next valid command arrives. False (and
  // nothing done) when no stop is in force or the STOP 1 ramp has not ended yet.
  bool releaseSafetyStop();

  // For the simulated user, camera, tests: the DART objects themselves.
  dart::simulation::WorldPtr& world() { return world_; }
  const dart::simulation::WorldPtr& world() const { return world_; }
  const dart::dynamics::SkeletonPtr& skeleton() const { return skeleton_; }
  // The static room (floor and walls); null when config.room.enabled is false.
  const dart::dynamics::SkeletonPtr& room() const { return room_; }
  // DoF indices of the arm joints in the skeleton, in jointNames() order.
  const std::vector<std::size_t>& armDofIndices() const { return arm_dofs_; }

 private:
  void computeTransmittedTorques();
  void receiveCommands();
  void engageBrakes(BrakeReason reason);
  void releaseBrakes();
  void applyMotorTorques();
  void updateMotorsAfterStep();
  void monitorSafety();
  double tick_s() const { return config_.time_step_s; }

  RigWorldConfig config_;
  dart::simulation::WorldPtr world_;
  dart::dynamics::SkeletonPtr skeleton_;
  dart::dynamics::SkeletonPtr room_;
  std::vector<std::string> joint_names_;
  std::vector<std::size_t> arm_dofs_;
  Eigen::VectorXd effort_limit_Nm_;
  Eigen::VectorXd command_Nm_;
  double command_time_s_ = 0.0;
  bool has_command_ = false;
  bool command_valid_ = false;         // the last command was accepted (not rejected)
  std::uint64_t command_count_ = 0;    // commands received by the robot (valid or not)
  std::uint64_t brake_command_count_ = 0;  // command_count_ when the brakes last engaged
  double last_applied_command_time_s_ = -1.0;
  CommandLink link_;
  bool elastic_ = false;
  bool report_motor_ = true;
  Eigen::VectorXd K_, D_, B_apparent_, viscous_, coulomb_;
  Eigen::VectorXd theta_, thetadot_;   // motor side (elastic joints)
  Eigen::VectorXd q_step_start_;       // elastic joints: the links' positions when the step began
  Eigen::VectorXd q_brake_;            // rigid joints: where the brakes hold
  Eigen::VectorXd tau_previous_Nm_;    // the last applied motor torque (rate limit)
  Eigen::VectorXd tau_drive_Nm_;       // the motor torque of the current step
  double stop_started_s_ = 0.0;
  std::vector<const dart::dynamics::BodyNode*> monitored_;  // Cartesian velocity monitoring
  Eigen::VectorXd point_speeds_mps_;
  TorqueSensorModel sensor_;
  RigState state_;
};

}  // namespace hwall::sim
