// The haptic controller: puts the board where the hand is about to touch, holds it stiff
// as a static wall or lets it yield as a revolving door, and keeps the arm safe. Joint
// torques out, at every tick of the robot's state stream (1 kHz). No ROS.
//
// The configuration (ControllerConfig, with its one field list) is in controller_config.hpp;
// update()'s stages, one function each, are in controller_stages.hpp.
//
// Lifecycle (franka_ros-like): construct with the model, the map and the config (all
// allocation and validation here; throws std::invalid_argument naming the bad parameter),
// start(state) once the first robot state is in (the board holds where it is), then per tick
// update(state) for the torque command, and when a target message arrives
// applyTarget(prepareTarget(target), t) (setTarget does both); stop() before the stream ends.
//
// Real-time contract (tests/cpp/test_haptic_controller.cpp checks each part):
// - update(), applyTarget(), setUserHand(), noteUpdateWork() and resetFault() are noexcept
//   and allocate nothing: they are the control thread's.
// - prepareTarget() is const and may allocate (validation, up to 35 map lookups for a
//   door's swing, the door's geometry): it reads only the model, the map and the config, so
//   any thread may call it while the control thread runs update(). Its result is a plain
//   copyable struct with no heap members: hand it over by value (a lock-free single-slot or
//   ring buffer), then applyTarget() on the control thread.
// - update() integrates the measured period: state.t_s minus the last usable state's t_s.
//   A period <= 0 is the fault kStateTimeGoesBack (SAFE_STOP); up to config.max_period_s it
//   is integrated as measured; above, the tick is a bounded step of max_period_s and the
//   momentum observer restarts at the state (ControllerConfig's tick timing block).
// - status().timing is the deadline monitor: the periods measured, those later than
//   config.late_period_s, and update()'s work as the caller measured it with its own clock
//   (the core has none) and reported with noteUpdateWork(), with the misses of
//   config.update_work_budget_s.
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
// update() returns tau as the robot is to get it: without g(q) for a robot that compensates
// gravity itself (robot_compensates_gravity, KUKA's FRI torque mode), and in a dry run
// (dry_run) only g(q), or zero on such a robot, while every stage above still runs
// (stages::commandTorque).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/controller_config.hpp"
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
  kStateTimeGoesBack,   // the state clock went back (confirmed, state_time.hpp): SAFE_STOP, resetFault takes it
  kTargetNotFinite,     // a target with NaN/inf: rejected, the board holds
  kTargetBadKind,       // unknown kind: rejected
  kTargetOutOfRange,    // contact point farther than max_target_distance_m from the base,
                        // or a sample index the map does not have: rejected
  kTargetBadDoor,       // door parameters invalid (see validateDoorParams): rejected
  kTargetStale,         // no target message for target_timeout_s: the board holds
  kTorqueClamped,       // a joint torque hit its limit this tick (informational)
  // Issue 11 (state_time.hpp, target_validation.hpp, goal_monitor.hpp):
  kStateTimeRejected,   // a state not in (last, last + max_state_gap_s]: skipped, the last command holds
  kStateTimeJump,       // the state clock jumped ahead (confirmed): SAFE_STOP, resetFault takes the new clock
  kTargetBadYaw,        // wall_yaw_rad beyond +-2 pi or farther than the map's redirection bound from every sample
  kTargetSampleMismatch,  // the VR side's sample_index is not within the redirection bound of wall_yaw_rad
  kTargetOutsideMap,    // contact point outside the map's grid: the map knows nothing there
  kGoalStalled,         // the board stopped short of its goal (status.goal_error_m): informational
  kBoardCollision,      // a force on the board that is no push on its face: it stopped, compliant (collision_reaction.hpp)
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

// The user's tracked hand (UserState.msg of /hwall/user), base frame. The controller's speed
// and separation monitoring keeps the board slow near it, and its hand-aware braking stops the
// board for a hand that comes first or is lost near it (hand_braking.hpp). In the simulated rig
// it comes from the depth-camera tracker (tracking:=camera) or the simulator's truth
// (tracking:=truth); on the real rig from the tracker. tracked = false (confidence 0, or no
// message for a while) means "unknown".
struct UserHand {
  double t_s = 0.0;  // time of the measurement (state time base)
  bool tracked = false;
  Eigen::Vector3d p_BaseHand_m = Eigen::Vector3d::Zero();     // palm centre
  Eigen::Vector3d v_BaseHand_mps = Eigen::Vector3d::Zero();   // palm velocity
};

// One tick of the robot's state (sensor_msgs/JointState of /iiwa/joint_states).
struct RobotState {
  double t_s = 0.0;
  Eigen::VectorXd q_rad;
  Eigen::VectorXd qdot_rad_s;
  Eigen::VectorXd tau_measured_Nm;
};

// The deadline monitor (ControllerStatus.timing). Periods come from the states' stamps;
// update()'s work from the caller (noteUpdateWork). Counters since start().
struct TickTiming {
  double period_s = 0.0;              // the last update's measured period (0 before the first)
  double period_max_s = 0.0;
  std::uint32_t late_periods = 0;     // measured periods above config.late_period_s
  std::uint32_t gaps = 0;             // ... above config.max_period_s (bounded step, observer restart)
  double update_work_s = 0.0;         // the last noteUpdateWork()
  double update_work_max_s = 0.0;
  std::uint32_t deadline_misses = 0;  // update works above config.update_work_budget_s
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
  bool board_arrived = false;     // the reference is at its goal, the board near it and slow (ControllerConfig's
                                  // arrived_* bounds, with hysteresis)
  double contact_time_s = -1.0;   // state time of the last contact onset
  TickTiming timing;
  // Speed and separation monitoring (separation_monitor.hpp): the hand's distance to the
  // board (less the hand's radius and the tracker's margin; +inf while the hand is unknown)
  // and the board's speed limit toward it now (+inf: none).
  double separation_m = std::numeric_limits<double>::infinity();
  double approach_speed_limit_mps = std::numeric_limits<double>::infinity();
  // Hand-aware braking (hand_braking.hpp): the board stopped because the tracked hand will reach
  // the wall before it (it waits until the hand no longer comes), or because the hand was lost
  // while the board was slowed for it (it holds until the hand is back or hand_lost_hold_s).
  bool hand_first_brake = false;
  bool hand_lost_hold = false;
  // Stalled goal (goal_monitor.hpp): the board's distance to its goal, and whether it has
  // stopped short of it (Fault::kGoalStalled while the fault slot is free) since stalled_since_s.
  double goal_error_m = 0.0;
  bool goal_stalled = false;
  double stalled_since_s = -1.0;
  // Collision reaction (collision_reaction.hpp): the board stopped where a force that is no
  // push on its face met it and is held there, compliant; the force's size at the onset.
  bool collision = false;
  double collision_force_N = 0.0;
  // The last rejected target's problem in words (validateTarget), naming the field and its value.
  std::array<char, 192> target_problem{};
};

// A target checked and looked up off the control thread (prepareTarget), ready for
// applyTarget. Plain copyable, no heap members (Eigen fixed-size and scalars only).
struct PreparedTarget {
  HapticTarget target;                // as received
  Fault rejected = Fault::kNone;      // kNone: accepted; else why it is rejected
  std::int32_t sample_index = -1;     // the orientation sample (the VR side's or the snapped one)
  double sample_yaw_rad = 0.0;
  double redirection_rad = 0.0;       // wrap(sample_yaw - wall_yaw)
  bool reachable = false;             // the map's answer at the contact point
  std::optional<DoorModel> door;      // door targets: the door, its swing cut by the map
  std::array<char, 192> problem{};    // rejected: the problem in words (validateTarget), naming the field
};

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
  // A target message, checked and looked up (any thread; may allocate; reads only the
  // model, the map and the config). Bad targets come back with `rejected` set.
  PreparedTarget prepareTarget(const HapticTarget& target) const;
  // The prepared target takes effect (control thread, at state time t_s; no allocation, no
  // map lookups). A rejected one: the board holds and status().fault says why. A kind NONE
  // target releases the board (IDLE).
  void applyTarget(const PreparedTarget& prepared, double t_s) noexcept;
  // applyTarget(prepareTarget(target), t_s): for tests and the closed loop (allocates).
  void setTarget(const HapticTarget& target, double t_s);
  // The latest measurement of the user's hand (any time between ticks, same thread as update).
  void setUserHand(const UserHand& hand) noexcept;
  // One tick: the joint torque command (N m) for the next period, over the measured period.
  const Eigen::VectorXd& update(const RobotState& state) noexcept;
  // update()'s work time as the caller measured it (its own clock, seconds), after update():
  // into status().timing (the deadline monitor).
  void noteUpdateWork(double work_s) noexcept;
  // Leave SAFE_STOP (the operator's reset) if the last state was good; returns whether it did.
  bool resetFault() noexcept;
  void stop() noexcept;

  const ControllerStatus& status() const noexcept;
  const ControllerConfig& config() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hwall::control
