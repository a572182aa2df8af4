// The stages of HapticController::update(), one function each, over plain structs
// (Pinocchio style: a model that does not change after construction, the config, and a data
// struct that holds the controller's state and workspaces). update() is their sequence:
//
//   checkState            the robot state usable?  (no: enterSafeStop + safeStopTorque)
//   stepPeriod            the measured period -> this tick's step dt_s; the deadline monitor
//   computeKinematics     FK, Jacobian, M, C qdot, g (once each), twist, damped pseudo-inverse
//   estimateWrench        momentum observer and static estimator -> f_perp
//   (SAFE_STOP: safeStopTorque)
//   watchTarget           a target that stopped coming is not followed any more
//   detectContact         contact onset and release, and the mode changes they cause
//   reactToCollision      a force in any other direction stops the board (collision_reaction.hpp)
//   monitorSeparation     the hand's speed and separation limit (separation_monitor.hpp)
//   brakeForHand          a hand that comes first or is lost near the board stops it (hand_braking.hpp)
//   limitPathLead         the path pauses while the board cannot follow (goal_monitor.hpp)
//   stepReference         the board's reference: the path (slowed for the joints and the hand) or the door
//   applyForceLimit       past force_limit_N the reference backs off along the normal
//   impedanceWrench       gains, pose error, co-location integral -> Cartesian wrench
//   jointTorques          J^T F, nullspace posture, joint damping, gravity and Coriolis
//   addJointLimitTorques  joint speed brake and joint-limit springs/dampers
//   clampTorque           torque_limit_fraction of the effort limits
//   watchGoal             the stalled goal (goal_monitor.hpp)
//   fillStatus            status, board_arrived
//
// Each stage reads and writes only what its signature names; none allocates or throws (the
// caller sizes ControllerData once, see ControllerData::resize). Stages that integrate take
// the tick's step dt_s (stepPeriod), not the nominal tick_s.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <optional>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/collision_reaction.hpp"
#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/control/door.hpp"
#include "hwall/control/force_estimation.hpp"
#include "hwall/control/goal_monitor.hpp"
#include "hwall/control/hand_braking.hpp"
#include "hwall/control/separation_monitor.hpp"
#include "hwall/control/state_time.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"

namespace hwall::control::stages {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// What does not change after construction.
struct ControllerModel {
  const model::RobotModel& robot;
  const map::ReachabilityLookup& map;
  const ControllerConfig& config;
  Eigen::VectorXd tau_limit_Nm;  // torque_limit_fraction of the effort limits
};
ControllerModel makeControllerModel(const model::RobotModel& robot, const map::ReachabilityLookup& map,
                                    const ControllerConfig& config);

// The robot at this tick, from the state alone: each rigid-body term computed once
// (model::TickDynamicsSolver) and shared by the law, the SAFE_STOP hold and both estimators.
struct Kinematics {
  model::TickDynamics rigid;     // X_BaseTip (the panel), J, M, C qdot, g at the state
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();  // = rigid.X_BaseTip
  Matrix6Xd J;                   // panel Jacobian, base frame, panel origin (= rigid.J)
  Vector6d V_BasePanel = Vector6d::Zero();
  Eigen::VectorXd g_Nm;          // gravity torques (= rigid.gravity_Nm)
  Eigen::MatrixXd jt_pinv;       // the damped J^+ = J^T (J J^T + lambda^2 I)^-1, n x 6
  JacobianSquare square;         // J J^T and its eigen-decomposition
};

// The reference of this tick (base frame).
struct Reference {
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();
  Vector6d V = Vector6d::Zero();
  Vector6d A = Vector6d::Zero();
};

// Cartesian impedance gains (diagonal, translation then rotation).
struct ImpedanceGains {
  Matrix6d K = Matrix6d::Zero();
  Matrix6d D = Matrix6d::Zero();
};

// The controller's state and workspaces.
struct ControllerData {
  explicit ControllerData(const ControllerConfig& config) : trajectory(config.motion) { dt_s = config.tick_s; }
  void resize(int num_joints);  // every vector and matrix, once

  // Mode logic.
  Mode mode = Mode::kIdle;
  Fault fault = Fault::kNone;
  bool started = false;
  bool last_state_good = false;
  bool in_contact = false;
  bool target_active = false;
  bool following = false;
  bool door_engaged = false;
  double below_release_s = 0.0;
  double board_speed_filtered_mps = 0.0;  // the onset channel's gate (detectContact)
  double release_force_N = 0.0;  // f_perp low-passed (release_filter_s) in contact: a push restarts the release
  double yield_m = 0.0;
  double time_scale = 1.0;  // reference time per real time (joint speed limit)
  double last_t_s = 0.0;
  double last_target_s = 0.0;
  double dt_s = 0.0;          // this tick's step: the measured period, at most max_period_s
  HapticTarget target;
  double target_sample_yaw_rad = 0.0;  // the accepted target's orientation sample
  UserHand hand;  // the last measurement of the user's hand (setUserHand)
  // Issue 11's monitors: the state clock's outliers (state_time.hpp), the hand's speed and
  // separation limit and the reference's time scale it asks for (separation_monitor.hpp),
  // the stalled goal (goal_monitor.hpp).
  StateTimeOutliers state_time;
  SeparationLimit separation;
  double separation_scale = 1.0;
  HandBraking hand_brake;  // hand-aware braking (hand_braking.hpp)
  double lead_scale = 1.0;  // the path's pause while the board cannot follow (goal_monitor.hpp)
  GoalMonitor goal;
  CollisionState collision;  // the collision reaction (collision_reaction.hpp)
  ControllerStatus status;
  BoardTrajectory trajectory;
  std::optional<DoorModel> door;
  // Posture and holds.
  Eigen::VectorXd q_good, gravity_good, q_hold, posture;
  Vector6d integral_F = Vector6d::Zero();
  // The impedance-rendered door's wrench on the board this tick (door_impedance; else 0).
  Vector6d door_F = Vector6d::Zero();
  // The leaf's normal when the door is impedance-rendered this tick (zero otherwise): the
  // board's stiffness and damping along it are taken out (impedanceWrench).
  Eigen::Vector3d door_free_axis = Eigen::Vector3d::Zero();
  // The impedance-rendered door's force loop (door_force_*): this tick's correction of the
  // law's force along the leaf's normal (N; 0 while the loop is off).
  double door_force_correction_N = 0.0;
  double door_force_error_N = 0.0;  // f_perp - f_law through the loop's low-pass
  // Its leaf's motion in joint speeds (J^+ V_leaf) and the joint speeds relative to it, which
  // the joint-space damping acts on (the swing itself is not damped but by the door law's b).
  Eigen::VectorXd qdot_leaf_rad_s, qdot_relative_rad_s;
  // This tick.
  Kinematics kin;
  Reference ref;
  ImpedanceGains gains;
  double f_perp_N = 0.0;
  double stiff_blend = 0.0;  // 0: approach gains, 1: hold gains (gain_transition_s ramps it)
  Eigen::VectorXd tau, tau_task, tau_null, qdot_ref;
  // What update() returns: d.tau as the robot is to get it (commandTorque).
  Eigen::VectorXd command;
  Eigen::MatrixXd null_projector;
  // Link-side state (elastic joints, ControllerConfig::joint_stiffness_Nm_per_rad): the
  // state every stage after checkState works on, the last torque reading and the filtered
  // deflection rate K^-1 d(tau_J)/dt.
  RobotState link;
  Eigen::VectorXd tau_J_previous, deflection_rate_rad_s;
  // The link-side state observer (link_velocity_observer_rad_s): its position and velocity,
  // and workspaces (M^-1 of the last tick by LDLT, sized once).
  Eigen::VectorXd link_q_hat_rad, link_v_hat_rad_s, link_work;
  Eigen::LDLT<Eigen::MatrixXd> link_mass_ldlt;
  Eigen::VectorXd qdot_damped_rad_s;  // the velocity the joint-space damping acts on
  bool link_started = false;
  // The joint-space damping J^T D J (+ joint damping) and its delay bound's row scales.
  Eigen::MatrixXd D_joint, JtD;
  Eigen::VectorXd law_offset_rad;  // the law's position minus the link-side estimate
  Eigen::VectorXd damping_scale;
};

// kNone for a usable state (one value per joint, finite, time advancing once started,
// inside the position limits and below velocity_limit_fraction of the velocity limits).
Fault checkState(const ControllerModel& m, const RobotState& s, bool started, double last_t_s);
bool isSafeStopFault(Fault fault);

// The measured period (s.t_s - last_t_s, > 0 after checkState) into status.timing (late
// periods, gaps) and d.dt_s: the period, at most config.max_period_s. Returns whether the
// period was a gap (above max_period_s): the caller restarts the momentum observer.
bool stepPeriod(const ControllerConfig& c, double period_s, ControllerData& d);
// update()'s work time as measured by the caller into status.timing.
void noteUpdateWork(const ControllerConfig& c, double work_s, TickTiming& timing);

// Enters SAFE_STOP holding the last good posture (a state past a limit may be a glitch or
// the arm drifting out; either way the posture before it is where the arm should stay).
void enterSafeStop(ControllerData& d, Fault why);
// SAFE_STOP's joint hold at q_hold, critically damped at safe_stop_bandwidth_rad_s through
// the mass matrix, plus gravity and Coriolis (d.kin, computed at this state); with an
// unusable state only the last good gravity torque (it cannot be computed). Writes d.tau.
void safeStopTorque(const ControllerModel& m, ControllerData& d, const RobotState& s, bool state_usable);

// The state the law works on into d.link: with joint_stiffness_Nm_per_rad the link side of
// the elastic joints, q = theta - K^-1 tau_J and qdot from the link-side state observer
// (link_velocity_observer_rad_s > 0: driven by tau_J through last tick's M, C qdot and g in
// d.kin, corrected by q; restarted at qdot = thetadot) or thetadot - K^-1 d(tau_J)/dt (the
// derivative low-passed with link_rate_filter_s; 0 at a restart, after a gap), else the state
// as reported. dt_s: the tick's step.
void linkState(const ControllerConfig& c, const RobotState& s, double dt_s, bool restart, ControllerData& d);

// The panel pose the impedance law acts on (elastic joints): the link-side pose moved by J
// dq, dq_i = (1 - b_i) K_i^-1 (tau_J,i - g_i) with b_i bounded by link_torque_feedback_max
// (ControllerConfig). Without joint stiffness: X itself.
Eigen::Isometry3d lawPose(const ControllerConfig& c, const Matrix6d& K_Cart, const Kinematics& k, const RobotState& s,
                          ControllerData& d);

// The bound of each joint's damping through the loop delay: d_ii <= damping_phase_lag_rad *
// M_ii / loop_delay_s, by scaling row and column i of D (keeps D symmetric positive
// semi-definite). Writes the scales into scale (1: within the bound); loop_delay_s = 0: none.
void boundDelayedDamping(const ControllerConfig& c, const Eigen::MatrixXd& M, Eigen::MatrixXd& D,
                         Eigen::VectorXd& scale);

// FK, Jacobian, M, C qdot and g (once each), the twist and the damped pseudo-inverse
// (pinv_damping_squared) from J J^T's eigen-decomposition. false when KDL cannot evaluate
// the state (a programming error once checkState passed; the caller stops safely).
bool computeKinematics(const ControllerModel& m, model::TickDynamicsSolver& solver, const RobotState& s,
                       Kinematics& k);

// The main and the baseline estimates into status, from this tick's terms over the step
// dt_s; returns f_perp (0 while the observer's estimate is not valid).
double estimateWrench(MomentumObserver& observer, StaticWrenchEstimator& static_estimator, const Kinematics& k,
                      const RobotState& s, double dt_s, ControllerStatus& status);

// Freezes the reference where it is now (the safest "do not move"): at rest.
void holdHere(ControllerData& d);

// A target that stops coming (target_timeout_s) is not followed any more: stale fault, and
// out of contact the board holds (APPROACH and UNREACHABLE become IDLE).
void watchTarget(const ControllerConfig& c, double t_s, ControllerData& d);

// The f_perp that starts a contact: contact_threshold_moving_N while the reference moves
// faster than contact_moving_speed_mps, else door_contact_threshold_N for a door, else
// contact_threshold_N.
double contactThreshold(const ControllerConfig& c, Mode mode, double reference_speed_mps);
// Contact onset (APPROACH -> HOLD, a door engaged) and release after release_time_s below
// release_threshold_N (HOLD -> APPROACH or IDLE). f_perp_N: the observer's estimate (onset
// above contactThreshold, and release); f_onset_N: its onset channel's
// (WrenchEstimate::onset_normal_force_N): above contact_onset_threshold_N with f_perp_N above
// contact_onset_confirm_N, in APPROACH with the reference at rest, also an onset.
void detectContact(const ControllerModel& m, double t_s, double f_perp_N, double f_onset_N, ControllerData& d);

// The rate the path may run at for the joints: 1, or slower where the reference would ask a
// joint for more than reference_joint_speed_fraction of its limit. qdot_ref: the reference's
// joint speeds at full rate.
double referenceTimeScale(const ControllerConfig& c, const Eigen::VectorXd& velocity_limit_rad_s,
                          const Eigen::VectorXd& qdot_ref_rad_s);
// The path's time scale this tick from the last one and the one the limits allow now (joints,
// the hand, a lagging board): down at once; up only by re-planning the trajectory from the
// slowed reference's state (BoardTrajectory::retime, which the scale then restarts at 1 on),
// so the reference's speed never steps up; a rise below reference_rise_ratio times the scale
// waits (unless it is to full speed).
double stepTimeScale(const ControllerConfig& c, double previous_scale, double allowed_scale, BoardTrajectory& trajectory);
// The impedance door's force loop, one tick (ControllerConfig::door_force_*): the correction
// (N) to take off the law's force f_law along the leaf's normal, door_force_gain times
// f_perp - f_law low-passed (door_force_filter_s), bounded by door_force_limit_N times
// authority (clamped to [0, 1]); a push under release_threshold_N counts as no error (a hand
// letting go). Updates d.door_force_error_N and d.door_force_correction_N. An invalid estimate
// (d.status.wrench) or a non-finite input keeps the last correction.
double doorForceCorrection(const ControllerConfig& c, double f_perp_N, double f_law_N, double authority,
                           ControllerData& d);
// The impedance door's motor friction compensation (ControllerConfig::door_friction_*),
// added to d.tau while the door is impedance-rendered (d.door_free_axis set): per joint
// f_c sat(qdot / v_s) on d.qdot_damped_rad_s, weighted by the push d.f_perp_N from 0 at
// release_threshold_N to 1 at door_contact_threshold_N. f_c of another size than tau: none.
void addDoorFrictionCompensation(const ControllerConfig& c, ControllerData& d);
// The reference of this tick into d.ref: the door's leaf (engaged door) or the path.
void stepReference(const ControllerModel& m, double f_perp_N, ControllerData& d);

// Past force_limit_N (in contact) the reference backs off along its normal at
// yield_rate_per_s, and comes back once the push is below it. Updates yield_m and X_ref.
void applyForceLimit(const ControllerConfig& c, double dt_s, bool in_contact, double f_perp_N, double& yield_m,
                     Eigen::Isometry3d& X_BasePanelRef);

// Approach or hold gains, damping 2 zeta sqrt(k m_eff).
ImpedanceGains impedanceGains(const ControllerConfig& c, bool stiff);
// The gains between approach (blend 0) and hold (1), stiffness interpolated linearly, damping
// 2 zeta sqrt(k m_eff) of it.
ImpedanceGains blendedGains(const ControllerConfig& c, double blend);
// blend one tick (dt_s) toward stiff (1) or not (0) at 1 / gain_transition_s.
double stepGainBlend(const ControllerConfig& c, double dt_s, bool stiff, double blend);
// Position and rotation-vector error of X against X_ref.
Vector6d poseError(const Eigen::Isometry3d& X_ref, const Eigen::Isometry3d& X);
// Co-location integral: while free and within integral_zone_m of the reference, integral_F
// grows by integral_gain_per_s K e per second (over dt_s), bounded by integral_limit_N / _Nm.
void integrateColocation(const ControllerConfig& c, double dt_s, bool in_contact, const Matrix6d& K,
                         const Vector6d& e, Vector6d& integral_F);
// K e + D V_ref + integral_F (the damping's -D V part acts in joint space: jointTorques) + effective mass/inertia times A_ref. Sets d.gains and
// d.integral_F on the way; stiff_blend: blendedGains'.
Vector6d impedanceWrench(const ControllerConfig& c, double stiff_blend, const Eigen::Isometry3d& X, const Vector6d& V,
                         ControllerData& d);

// tau = J^T F - D_q qdot + N^T tau_posture + g + C qdot, D_q = J^T D J plus joint damping on
// every joint (damp_all; else its nullspace part only acts), bounded for the loop delay
// (boundDelayedDamping; g and C qdot: d.kin's; D_q acts on d.qdot_damped_rad_s, set by
// linkState). Writes d.tau.
void jointTorques(const ControllerModel& m, const RobotState& s, const Vector6d& F, bool damp_all, ControllerData& d);

// The joint speed brake and the joint-limit springs and dampers, added to tau.
void addJointLimitTorques(const ControllerConfig& c, const model::JointLimits& limits, const RobotState& s,
                          Eigen::VectorXd& tau);

// Clamps tau to +-tau_limit; returns whether any joint was clamped.
bool clampTorque(const Eigen::VectorXd& tau_limit, Eigen::VectorXd& tau);

// The command update() returns, from the law's d.tau (clamped, gravity included) and the
// gravity torque in it, d.gravity_good (this state's; the last good one's for an unusable
// state): dry_run: only the gravity torque (clamped), robot_compensates_gravity: without it.
//   dry_run 0, robot_compensates_gravity 0:  tau            (the simulator)
//   dry_run 0, robot_compensates_gravity 1:  tau - g        (KUKA FRI torque mode)
//   dry_run 1, robot_compensates_gravity 0:  g
//   dry_run 1, robot_compensates_gravity 1:  0
// Writes d.command; no allocation.
void commandTorque(const ControllerModel& m, ControllerData& d);

// board_arrived with its hysteresis (was: the last tick's).
bool boardArrived(const ControllerConfig& c, bool was, bool reference_at_goal, Mode mode,
                  const Eigen::Isometry3d& X_ref, const Eigen::Isometry3d& X, const Vector6d& V);
// Mode, fault, poses, door and board_arrived into d.status.
void fillStatus(const ControllerConfig& c, const Eigen::Isometry3d& X_BasePanel, const Vector6d& V, ControllerData& d);

}  // namespace hwall::control::stages
