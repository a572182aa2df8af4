// The haptic controller: puts the board where the hand is about to touch, holds it stiff
// as a static wall or lets it yield as a revolving door, and keeps the arm safe. Joint
// torques out, at every tick of the robot's state stream (1 kHz). No ROS.
//
// Lifecycle (franka_ros-like): construct with the model, the map and the config (all
// allocation and validation here; throws std::invalid_argument naming the bad parameter),
// start(state) once the first robot state is in (the board holds where it is), then per tick
// setTarget(...) when a target message arrives and update(state) for the torque command;
// stop() before the stream ends. update() does not allocate, block, throw or log.
//
// Modes (HapticStatus.mode):
//   IDLE         no target: hold the current board pose, compliant.
//   APPROACH     a reachable target: the board moves (jerk-limited) to the predicted contact
//                point with the sample's orientation, follows it while it moves, and waits.
//   HOLD         static wall in contact (f_perp passed contact_threshold_N): stiff
//                impedance at the reference pose; back to APPROACH when f_perp stays below
//                release_threshold_N for release_time_s.
//   DOOR         door target: the board rests on the closed door (like APPROACH until the
//                first contact), then follows the door model driven by f_perp.
//   UNREACHABLE  the map says the target's contact point cannot be reached with its wall's
//                orientation: the board stays where it is.
//   SAFE_STOP    bad robot state (NaN, wrong size, a joint over its velocity limit or past
//                its position limit): joint-space hold at the last good posture with
//                damping; leaves only on reset_fault() with a good state.
// Faults that do not stop the arm (a rejected or stale target) keep the mode's hold and say
// why in status.fault.
//
// Control law: Cartesian impedance of the panel frame with gravity and Coriolis
// compensation, a nullspace posture, joint-limit repulsion and torque clamping:
//   tau = J^T (K (x_ref - x) + D (v_ref - v) + F_ff) + N^T tau_posture + C(q, qdot) qdot + g(q)
// K and D are the approach or the hold gains; F_ff carries the integral term that removes
// the gravity model's static error before contact (co-location) and is frozen in contact.
// Past force_limit_N of f_perp (ISO/TS 15066 hand limit) the reference backs off along the
// normal so that the board yields instead of pushing.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <memory>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/door.hpp"
#include "hwall/control/force_estimation.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"

namespace hwall::control {

enum class Mode : std::uint8_t { kIdle = 0, kApproach = 1, kHold = 2, kDoor = 3, kUnreachable = 4, kSafeStop = 5 };
const char* toString(Mode mode) noexcept;

// Why the controller is not doing what was asked; kNone when healthy.
enum class Fault : std::uint8_t {
  kNone = 0,
  kStateNotFinite,      // q, qdot or tau has a NaN/inf: SAFE_STOP
  kStateWrongSize,      // not one value per joint: SAFE_STOP
  kJointVelocityLimit,  // |qdot_i| above velocity_limit_fraction of its limit: SAFE_STOP
  kJointPositionLimit,  // q_i past its limit: SAFE_STOP
  kStateTimeGoesBack,   // the state's time did not advance: SAFE_STOP
  kTargetNotFinite,     // a target with NaN/inf: rejected, the board holds
  kTargetBadKind,       // unknown kind: rejected
  kTargetOutOfRange,    // contact point farther than max_target_distance_m from the base,
                        // or a sample index the map does not have: rejected
  kTargetBadDoor,       // door parameters invalid (see validateDoorParams): rejected
  kTargetStale,         // no target message for target_timeout_s: the board holds
  kTorqueClamped,       // a joint torque hit its limit this tick (informational)
};
const char* toString(Fault fault) noexcept;

enum class TargetKind : std::uint8_t { kNone = 0, kStaticWall = 1, kDoor = 2 };

// What the VR side wants (HapticTarget.msg), base frame.
struct HapticTarget {
  TargetKind kind = TargetKind::kNone;
  std::uint32_t target_id = 0;
  double wall_yaw_rad = 0.0;     // yaw of the wall's user-facing normal
  std::int32_t sample_index = -1;  // -1: the controller snaps the yaw
  Eigen::Vector3d p_BaseContact_m = Eigen::Vector3d::Zero();
  // Door only:
  Eigen::Vector3d p_BaseHinge_m = Eigen::Vector3d::Zero();
  double door_width_m = 0.0;
  double door_stiffness_N_per_m = 0.0;
  double door_damping_Ns_per_m = 0.0;
};

// One tick of the robot's state (sensor_msgs/JointState of /iiwa/joint_states).
struct RobotState {
  double t_s = 0.0;
  Eigen::VectorXd q_rad;
  Eigen::VectorXd qdot_rad_s;
  Eigen::VectorXd tau_measured_Nm;
};

struct ControllerStatus {
  Mode mode = Mode::kIdle;
  Fault fault = Fault::kNone;
  std::uint32_t target_id = 0;
  bool reachable = false;
  std::int32_t sample_index = -1;
  double redirection_rad = 0.0;
  bool in_contact = false;
  WrenchEstimate wrench;          // the main (momentum observer) estimate
  WrenchEstimate wrench_static;   // the baseline estimator, for comparison
  double door_angle_rad = 0.0;
  double door_displacement_m = 0.0;
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();      // measured (FK)
  Eigen::Isometry3d X_BasePanelRef = Eigen::Isometry3d::Identity();   // the reference
  Eigen::Matrix<double, 6, 1> V_BasePanel = Eigen::Matrix<double, 6, 1>::Zero();  // measured twist
  bool board_arrived = false;     // the reference is at its goal, the board within 2 mm and 0.01 rad of it, slower than 1 cm/s
                                  // (it stays true until 3 mm, 0.015 rad or 2.5 cm/s)
  double contact_time_s = -1.0;   // state time of the last contact onset
};

struct ControllerConfig {
  double tick_s = 1e-3;
  // Cartesian impedance, panel frame origin, base-frame axes. Translational N/m, rotational
  // N m/rad; damping as ratio of critical for an effective mass / inertia.
  // Approach: stiff enough that the board has settled at the contact point before the hand
  // comes (3000 N/m and 100 N m/rad left it still converging in 24 of 60 benchmark touches;
  // the yaw was the slow part).
  double approach_stiffness_N_per_m = 6000.0;
  double approach_rot_stiffness_Nm_per_rad = 300.0;
  double hold_stiffness_N_per_m = 20000.0;
  double hold_rot_stiffness_Nm_per_rad = 300.0;
  double damping_ratio = 0.8;
  double effective_mass_kg = 4.0;
  double effective_inertia_kg_m2 = 0.15;
  double integral_gain_per_s = 4.0;      // of the free-motion co-location integral
  double integral_limit_N = 30.0;
  double integral_limit_Nm = 3.0;
  double posture_stiffness_Nm_per_rad = 10.0;  // nullspace
  double posture_damping_Nm_s_per_rad = 2.0;
  Eigen::VectorXd posture_q_rad;         // empty: the posture at start()
  // Joint damping. In contact and in HOLD and DOOR (a door from its target on: the hand's
  // first tap meets the closed light door) it acts on every joint and damps the hand's
  // impact; in IDLE and APPROACH only its nullspace part acts (through the posture's
  // projector): it damps the elbow's self-motion (at 2 N m s/rad that took A4 to 90 % of its
  // speed limit on the rig with 5 % mass error) without dragging the board off its path
  // (on every joint it held the board's orientation up to 7 deg behind the reference, and
  // the board then settled with a time constant of about 1 s).
  double joint_damping_Nm_s_per_rad = 5.0;
  // Joint speed brake: a joint faster than joint_speed_brake_fraction of its velocity limit
  // gets joint_speed_brake_Nm_s_per_rad per rad/s above it against its motion (in free motion
  // no joint damping holds a fast joint back any more). Between the path's
  // reference_joint_speed_fraction, which it must not fight, and the safe stop's
  // velocity_limit_fraction.
  double joint_speed_brake_fraction = 0.7;
  double joint_speed_brake_Nm_s_per_rad = 20.0;
  // Joint limits: repulsion within joint_limit_zone_rad of a position limit; SAFE_STOP past
  // it, or past velocity_limit_fraction of a velocity limit; torque commands clamped to
  // torque_limit_fraction of the URDF's effort limits.
  double joint_limit_zone_rad = 0.15;
  double joint_limit_stiffness_Nm_per_rad = 300.0;
  double joint_limit_damping_Nm_s_per_rad = 50.0;  // in the zone, while moving toward the limit
  double velocity_limit_fraction = 0.9;
  // The board's path runs slower wherever it would ask a joint for more than this fraction
  // of its velocity limit (the Cartesian limits in `motion` do not bound joint speeds).
  double reference_joint_speed_fraction = 0.6;
  double torque_limit_fraction = 0.95;
  // Contact.
  double contact_threshold_N = 3.0;
  // While the reference moves faster than contact_moving_speed_mps (the observer then carries
  // the dynamic model's error). Not from 2 cm/s: a board met while it still slows to a halt
  // (at 4..5 cm/s) was detected only 180 ms after the true force passed 3 N.
  double contact_threshold_moving_N = 8.0;
  double contact_moving_speed_mps = 0.05;
  double release_threshold_N = 1.5;
  double release_time_s = 0.25;
  double force_limit_N = 140.0;          // ISO/TS 15066 quasi-static limit, hand/palm
  double yield_rate_per_s = 50.0;        // how fast the reference backs off past the limit
  // Targets.
  double target_timeout_s = 0.5;
  double max_target_distance_m = 1.6;
  double door_virtual_mass_kg = 0.2;         // m ddx is felt beside k dx: 1 kg gave 0.5 N at a hand's 0.5 m/s^2
  double door_contact_threshold_N = 2.0;     // f_perp that starts a door's swing
  double door_max_angle_rad = 1.2;
  double door_max_closing_speed_mps = 0.15;  // the door closer: the spring never shuts it faster
  // Extra door damping when the leaf leaves its frame, decaying over door_impact_damping_time_s
  // (DoorParams::impact_damping_Ns_per_m: a tap does not send the light leaf swinging back into
  // the hand).
  double door_impact_damping_Ns_per_m = 40.0;
  double door_impact_damping_time_s = 0.05;
  double map_margin_m = -1.0;            // < 0: the map's own lookup margin
  MomentumObserverConfig observer;
  // Round the robot on arcs (BoardPath::kCylindrical): a straight chord between two far
  // apart touch points cuts the inner edge of the workspace, where the elbow meets its limit.
  BoardMotionLimits motion{BoardPath::kCylindrical};
};

// Every problem of the config, one line each (names the parameter); empty when valid.
std::string validateControllerConfig(const ControllerConfig& config, int num_joints);

class HapticController {
 public:
  HapticController(const hwall::model::RobotModel& model,
                   std::shared_ptr<const hwall::map::ReachabilityLookup> map,
                   const ControllerConfig& config);
  ~HapticController();
  HapticController(const HapticController&) = delete;
  HapticController& operator=(const HapticController&) = delete;

  // The board holds where it is (IDLE). Throws std::invalid_argument on a bad first state
  // (the node must not start the torque stream without a good state).
  void start(const RobotState& state);
  // A target message (at state time t_s). Bad targets are rejected: the board holds and
  // status().fault says why. A kind NONE target releases the board (IDLE).
  void setTarget(const HapticTarget& target, double t_s);
  // One tick: the joint torque command (N m) for the next period.
  const Eigen::VectorXd& update(const RobotState& state);
  // Leave SAFE_STOP (the operator's reset) if the last state was good; returns whether it did.
  bool resetFault();
  void stop();

  const ControllerStatus& status() const;
  const ControllerConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hwall::control
