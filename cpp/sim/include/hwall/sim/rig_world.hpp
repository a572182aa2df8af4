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
  // A command older than this (in sim time) is stale: the arm then gets zero joint torque
  // (like the real robot's drives when the torque stream stops, minus the brakes), so a
  // controller that stops sending lets the arm fall rather than repeat its last torque.
  double command_timeout_s = 0.01;
  TorqueSensorConfig torque_sensor;
  std::uint64_t seed = 1;  // torque sensor noise and random mass error
  // Self-collision between non-adjacent links (and iiwa_link_7-tool_link, which touch at
  // the flange) and between the arm and the cart.
  bool self_collision = true;
  RoomConfig room;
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

struct RigState {
  double time_s = 0.0;              // sim time after the step
  Eigen::VectorXd q_rad;            // joint positions after the step
  Eigen::VectorXd qdot_rad_s;       // joint velocities after the step
  // What each joint torque sensor reads (noise, bias, quantisation applied) and the true
  // torque it measures: the torque joint i transmits from link i-1 to link i about its axis
  // during the step (the motor torque minus friction and damping, plus the joint-limit
  // reaction), in the sign of the command.
  Eigen::VectorXd tau_measured_Nm;
  Eigen::VectorXd tau_transmitted_Nm;
  Eigen::VectorXd tau_applied_Nm;   // motor torque applied during the step (after clamping)
  bool command_stale = true;        // no fresh command: zero torque was applied
  bool command_clamped = false;     // some joint's command exceeded its effort limit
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

  // Stores a torque command (N m per joint, joint order of jointNames()) for the steps that
  // follow, until it becomes stale (config.command_timeout_s after the sim time of this
  // call). Values beyond the URDF effort limits are clamped at application. A rejected
  // command also replaces the stored one, so the arm gets zero torque (not the previous
  // command) until a valid command arrives.
  CommandResult setJointTorqueCommand(const Eigen::Ref<const Eigen::VectorXd>& tau_Nm);

  // Adds a force (world frame, N) at a point given in `body_name`'s frame for the next step
  // only. Throws std::invalid_argument for an unknown body.
  void applyExternalForce(const std::string& body_name, const Eigen::Vector3d& f_World_N,
                          const Eigen::Vector3d& p_Body_m = Eigen::Vector3d::Zero());

  // One physics step of the whole world; returns the state after it.
  const RigState& step();
  const RigState& state() const { return state_; }

  // Back to q (at rest), time and command unchanged. Throws if q is not one finite value per
  // joint or outside the joint limits.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad);

  // For the simulated user, camera, tests: the DART objects themselves.
  dart::simulation::WorldPtr& world() { return world_; }
  const dart::dynamics::SkeletonPtr& skeleton() const { return skeleton_; }
  // The static room (floor and walls); null when config.room.enabled is false.
  const dart::dynamics::SkeletonPtr& room() const { return room_; }
  // DoF indices of the arm joints in the skeleton, in jointNames() order.
  const std::vector<std::size_t>& armDofIndices() const { return arm_dofs_; }

 private:
  void computeTransmittedTorques();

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
  TorqueSensorModel sensor_;
  RigState state_;
};

}  // namespace hwall::sim
