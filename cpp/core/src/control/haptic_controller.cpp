// HapticController: lifecycle, targets, and update() as the sequence of its stages
// (controller_stages.hpp).
#include "hwall/control/haptic_controller.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "hwall/control/controller_stages.hpp"
#include "hwall/control/state_time.hpp"
#include "hwall/control/target_validation.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/model/robot_dynamics.hpp"

namespace hwall::control {

const char* toString(Mode mode) noexcept {
  switch (mode) {
    case Mode::kIdle: return "IDLE";
    case Mode::kApproach: return "APPROACH";
    case Mode::kHold: return "HOLD";
    case Mode::kDoor: return "DOOR";
    case Mode::kUnreachable: return "UNREACHABLE";
    case Mode::kSafeStop: return "SAFE_STOP";
  }
  return "UNKNOWN";
}

const char* toString(Fault fault) noexcept {
  switch (fault) {
    case Fault::kNone: return "";
    case Fault::kStateNotFinite:
      return "robot state has a NaN or inf (q, qdot or measured torque): safe stop; check the driver, then reset the fault";
    case Fault::kStateWrongSize:
      return "robot state does not have one value per joint: safe stop; check the joint names/order of the driver";
    case Fault::kJointVelocityLimit:
      return "a joint exceeded its velocity limit margin: safe stop; reset the fault once the arm is at rest";
    case Fault::kJointPositionLimit:
      return "a joint is past its position limit: safe stop; move it back inside its range, then reset the fault";
    case Fault::kStateTimeGoesBack:
      return "robot state clock went back (several states agree, e.g. a restarted simulator): safe stop; reset the "
             "fault to take the new clock";
    case Fault::kTargetNotFinite: return "target rejected: a NaN or inf in its fields; the board holds";
    case Fault::kTargetBadKind: return "target rejected: unknown kind (use NONE, STATIC_WALL or DOOR); the board holds";
    case Fault::kTargetOutOfRange:
      return "target rejected: contact point too far from the base or sample index not in the map; the board holds";
    case Fault::kTargetBadDoor:
      return "target rejected: door parameters invalid (width, stiffness, damping, hinge distance); the board holds";
    case Fault::kTargetStale: return "target stale: no target message within target_timeout_s; the board holds";
    case Fault::kTorqueClamped: return "a joint torque command reached its limit";
    case Fault::kStateTimeRejected:
      return "robot state skipped: its time is not within max_state_gap_s after the last one (a repeat, one from the "
             "past or the far future); the last command held";
    case Fault::kStateTimeJump:
      return "robot state clock jumped ahead by more than max_state_gap_s (several states agree): safe stop; check the "
             "driver's clock (/use_sim_time?), then reset the fault to take the new clock";
    case Fault::kTargetBadYaw:
      return "target rejected: wall_yaw_rad beyond +-2 pi or farther than the map's redirection bound from every yaw "
             "sample (status.target_problem); the board holds";
    case Fault::kTargetSampleMismatch:
      return "target rejected: its sample_index contradicts wall_yaw_rad (status.target_problem names both); send -1 "
             "or the nearest sample; the board holds";
    case Fault::kTargetOutsideMap:
      return "target rejected: contact point outside the reachability map's grid; the board holds";
    case Fault::kGoalStalled:
      return "board stalled short of its goal (status.goal_error_m, since status.stalled_since_s): blocked, or the arm "
             "cannot get there; clear the way or send the wall elsewhere";
    case Fault::kBoardCollision:
      return "the board met something that is not a hand on its face (status.collision_force_N): it stopped there and "
             "yields to it; it goes on once the force has gone for collision_resume_s";
  }
  return "unknown fault";
}

struct HapticController::Impl {
  Impl(const model::RobotModel& robot, std::shared_ptr<const map::ReachabilityLookup> lookup_map,
       const ControllerConfig& c)
      : model(robot),
        map(std::move(lookup_map)),
        config(c),
        solver(model, c.observer.g_Base_m_s2),
        observer(model, c.observer),
        static_estimator(model, c.observer.g_Base_m_s2, c.static_estimator),
        m(stages::makeControllerModel(model, *map, config)),
        d(config) {
    d.resize(model.numJoints());
  }

  // Reachability of a board pose on the map (the door checks its swing with it too).
  map::LookupResult lookup(double yaw_rad, const Eigen::Vector3d& p_BasePanel) const {
    const double margin = config.map_margin_m >= 0.0 ? config.map_margin_m : map->defaultMarginM();
    return map->lookup(yaw_rad, p_BasePanel, margin);
  }

  void rejectTarget(Fault why) noexcept {
    d.fault = why;
    if (d.mode == Mode::kSafeStop) return;
    if (!d.in_contact) {
      stages::holdHere(d);
      d.mode = Mode::kIdle;
    }
    d.target_active = false;
  }

  // The door of a door target, its swing cut where the map says the board cannot follow
  // (checked every door_swing_check_step_rad with each angle's own yaw); empty when the
  // door's parameters are invalid.
  std::optional<DoorModel> makeDoor(const HapticTarget& t, double sample_yaw) const {
    DoorParams p;
    p.p_BaseHinge_m = t.p_BaseHinge_m;
    p.p_BaseContact_m = t.p_BaseContact_m;
    p.closed_yaw_rad = sample_yaw;
    p.width_m = t.door_width_m;
    p.stiffness_N_per_m = t.door_stiffness_N_per_m;
    p.damping_Ns_per_m = t.door_damping_Ns_per_m;
    p.virtual_mass_kg = config.door_virtual_mass_kg;
    p.max_angle_rad = config.door_max_angle_rad;
    p.max_closing_speed_mps = config.door_max_closing_speed_mps;
    p.impact_damping_Ns_per_m = config.door_impact_damping_Ns_per_m;
    p.impact_damping_time_s = config.door_impact_damping_time_s;
    if (!validateDoorParams(p).empty() || t.door_stiffness_N_per_m <= 0.0) return std::nullopt;
    DoorModel probe(p);
    // 1e-12: the last step lands on door_max_angle_rad despite the sum's rounding.
    const double step_rad = config.door_swing_check_step_rad;
    double door_max_angle = 0.0;
    for (double a = step_rad; a <= config.door_max_angle_rad + 1e-12; a += step_rad) {
      const Eigen::Isometry3d X = probe.X_BasePanelAt(a);
      if (!lookup(probe.yawAt(a), X.translation()).reachable) break;
      door_max_angle = a;
    }
    p.max_angle_rad = std::max(door_max_angle, config.door_min_swing_rad);
    return DoorModel(p);
  }

  // Any thread: reads only model, map and config.
  PreparedTarget prepareTarget(const HapticTarget& t) const {
    PreparedTarget out;
    out.target = t;
    if (t.kind == TargetKind::kNone) return out;
    // ---- Validation: every rule a target must keep (target_validation.hpp), with the
    // sample and the map's answer; a rejected target leaves here with out.rejected set. ----
    const TargetVerdict verdict = validateTarget(config, *map, t);
    if (verdict.fault != Fault::kNone) {
      out.rejected = verdict.fault;
      out.problem = verdict.message;
      return out;
    }
    // ---- end of validation ----
    const bool is_door = t.kind == TargetKind::kDoor;
    out.sample_index = verdict.sample_index;
    out.sample_yaw_rad = verdict.sample_yaw_rad;
    out.redirection_rad = geometry::wrapToPi(out.sample_yaw_rad - t.wall_yaw_rad);
    if (is_door) {
      out.door = makeDoor(t, out.sample_yaw_rad);
      if (!out.door) {
        out.rejected = Fault::kTargetBadDoor;
        std::snprintf(out.problem.data(), out.problem.size(), "%s",
                      "the door of this target and the controller's door_* configuration is invalid "
                      "(validateDoorParams; the target's own geometry passed validateTarget)");
        return out;
      }
    }
    out.reachable = verdict.lookup.reachable;
    return out;
  }

  // Control thread: no allocation, no map lookups.
  void applyTarget(const PreparedTarget& prepared, double t_s) noexcept {
    const HapticTarget& t = prepared.target;
    if (d.mode == Mode::kSafeStop) {
      d.last_target_s = t_s;  // keep the watchdog quiet; the target is not acted on
      return;
    }
    if (t.kind == TargetKind::kNone) {
      d.target_active = false;
      d.last_target_s = t_s;
      if (!stages::isSafeStopFault(d.fault)) d.fault = Fault::kNone;
      if (!d.in_contact) {
        stages::holdHere(d);
        d.mode = Mode::kIdle;
      }
      d.status.target_id = t.target_id;
      return;
    }
    if (prepared.rejected != Fault::kNone) {
      d.status.target_problem = prepared.problem;
      return rejectTarget(prepared.rejected);
    }
    const bool is_door = t.kind == TargetKind::kDoor;
    d.last_target_s = t_s;
    if (!stages::isSafeStopFault(d.fault)) d.fault = Fault::kNone;
    const bool new_target = !d.target_active || t.target_id != d.status.target_id || t.kind != d.target.kind;
    d.target = t;
    d.target_sample_yaw_rad = prepared.sample_yaw_rad;
    d.target_active = true;
    d.status.target_id = t.target_id;
    d.status.sample_index = prepared.sample_index;
    d.status.redirection_rad = prepared.redirection_rad;
    d.status.reachable = prepared.reachable;
    d.status.target_problem[0] = '\0';

    if (d.in_contact) return;  // the hand is on the board: it does not move away under it
    // The board stopped where it met something (collision_reaction.hpp): it stays there for the
    // same target; another target ends the collision and the board goes there.
    if (d.collision.active) {
      if (!new_target) return;
      stages::endCollision(d);
    }
    if (!prepared.reachable) {
      if (d.mode != Mode::kUnreachable) stages::holdHere(d);
      d.mode = Mode::kUnreachable;
      d.following = false;
      return;
    }
    // Until the hand first touches it, the closed door follows the predicted contact point.
    if (is_door && (new_target || !d.door || !d.door_engaged)) d.door = prepared.door;
    if (!is_door) d.door.reset();
    d.mode = is_door ? Mode::kDoor : Mode::kApproach;
    d.following = true;
    if (new_target) d.door_engaged = false;
    // Stopped for the hand (hand_braking.hpp): the stage re-aims the board when it lets go.
    if (!d.hand_brake.holding()) d.trajectory.setGoal(t.p_BaseContact_m, prepared.sample_yaw_rad);
  }

  // One tick: the stages of controller_stages.hpp in order.
  const Eigen::VectorXd& update(const RobotState& reported) noexcept {
    // The state's time first (state_time.hpp): an outlier is skipped, a confirmed clock jump
    // moves the time base and safe-stops (a NaN time is checkState's).
    Fault time_fault = Fault::kNone;
    if (std::isfinite(reported.t_s)) {
      const StateTimeVerdict time = checkStateTime(config, reported.t_s, d.started, d.last_t_s, d.state_time);
      if (time == StateTimeVerdict::kRejected) return skipState();
      time_fault = stateTimeFault(time);
    }
    Fault state_fault = stages::checkState(m, reported, d.started, d.last_t_s);
    if (state_fault == Fault::kNone) state_fault = time_fault;
    d.last_state_good = state_fault == Fault::kNone;
    if (state_fault != Fault::kNone) return unusableState(reported, state_fault);
    const bool gap = stages::stepPeriod(config, reported.t_s - d.last_t_s, d);
    d.last_t_s = reported.t_s;
    // From here on the link side (elastic joints) or the state as reported.
    stages::linkState(config, reported, d.dt_s, gap, d);
    const RobotState& s = d.link;
    d.q_good = s.q_rad;

    // KDL fails only on sizes (checked) or a changed chain: stop safely if it ever does.
    if (!stages::computeKinematics(m, solver, s, d.kin)) return unusableState(s, Fault::kStateNotFinite);
    if (gap) {
      // The momentum integral has no measurement for the gap: the observer restarts at this
      // state (as at start) and has no estimate this tick.
      observer.reset(d.kin.rigid, s.qdot_rad_s);
      d.status.wrench.valid = false;
      d.status.wrench_static = static_estimator.update(d.kin.J, d.kin.square, d.kin.X_BasePanel, d.kin.g_Nm,
                                                       s.tau_measured_Nm);
      d.f_perp_N = 0.0;
    } else {
      d.f_perp_N = stages::estimateWrench(observer, static_estimator, d.kin, s, d.dt_s, d.status);
    }
    d.gravity_good = d.kin.g_Nm;
    const Eigen::Isometry3d& X = d.kin.X_BasePanel;
    const stages::Vector6d& V = d.kin.V_BasePanel;
    if (d.mode == Mode::kSafeStop) {
      stages::safeStopTorque(m, d, s, true);
      stages::clampTorque(m.tau_limit_Nm, d.tau);
      stages::fillStatus(config, X, V, d);
      stages::commandTorque(m, d);
      return d.command;
    }

    stages::watchTarget(config, s.t_s, d);
    stages::detectContact(m, s.t_s, d.f_perp_N, d.status.wrench.valid ? d.status.wrench.onset_normal_force_N : 0.0, d);
    stages::reactToCollision(config, s.t_s, d);
    stages::monitorSeparation(config, s.t_s, d);
    stages::brakeForHand(config, s.t_s, d);
    stages::limitPathLead(config, d);
    stages::stepReference(m, d.f_perp_N, d);
    stages::applyForceLimit(config, d.dt_s, d.in_contact, d.f_perp_N, d.yield_m, d.ref.X_BasePanel);
    const bool stiff = d.in_contact || d.mode == Mode::kHold || (d.mode == Mode::kDoor && d.door_engaged);
    d.stiff_blend = stages::stepGainBlend(config, d.dt_s, stiff, d.stiff_blend);
    const Eigen::Isometry3d X_law = stages::lawPose(config, stages::blendedGains(config, d.stiff_blend).K, d.kin, s, d);
    const stages::Vector6d F = stages::impedanceWrench(config, d.stiff_blend, X_law, V, d);
    // An impedance-rendered door (door_free_axis set) is not dragged by the joint damping
    // (its nullspace part stays, as in APPROACH).
    // A collision damps every joint too: the board is to stop where it is.
    const bool damp_all =
        (stiff || d.mode == Mode::kDoor || d.collision.active) && d.door_free_axis.squaredNorm() == 0.0;
    stages::jointTorques(m, s, F, damp_all, d);
    stages::addDoorFrictionCompensation(config, d);
    stages::addJointLimitTorques(config, model.limits(), s, d.tau);
    const bool clamped = stages::clampTorque(m.tau_limit_Nm, d.tau);
    if (clamped && d.fault == Fault::kNone) d.fault = Fault::kTorqueClamped;
    if (!clamped && d.fault == Fault::kTorqueClamped) d.fault = Fault::kNone;
    stages::watchGoal(config, s.t_s, d);
    stages::fillStatus(config, X, V, d);
    stages::commandTorque(m, d);
    return d.command;
  }

  // A state off the time base (state_time.hpp): as if it never came. The last command holds
  // (as the robot holds it for a lost command); the fault says so.
  const Eigen::VectorXd& skipState() noexcept {
    if (!stages::isSafeStopFault(d.fault)) d.fault = Fault::kStateTimeRejected;
    d.status.fault = d.fault;
    return d.command;
  }

  // A state the controller cannot act on: SAFE_STOP. A state over a limit is still usable
  // for the joint hold; one of the wrong size or with a NaN is not.
  const Eigen::VectorXd& unusableState(const RobotState& reported, Fault why) noexcept {
    // A clock jump's state is good but for its time (the time base has moved to it).
    bool usable = why == Fault::kJointVelocityLimit || why == Fault::kJointPositionLimit ||
                  why == Fault::kStateTimeJump || why == Fault::kStateTimeGoesBack;
    // A usable state is held on its link side, like q_hold (q_good).
    if (usable) stages::linkState(config, reported, d.dt_s, false, d);
    const RobotState& s = usable ? d.link : reported;
    // The hold needs this state's M, g and C qdot.
    usable = usable && stages::computeKinematics(m, solver, s, d.kin);
    stages::enterSafeStop(d, why);
    stages::safeStopTorque(m, d, s, usable);
    if (usable) d.last_t_s = s.t_s;
    stages::clampTorque(m.tau_limit_Nm, d.tau);
    stages::commandTorque(m, d);
    d.status.mode = d.mode;
    d.status.fault = d.fault;
    return d.command;
  }

  // Reference at rest at the measured board pose (false: the pose cannot be computed).
  bool resetReferenceTo(const Eigen::VectorXd& q_rad) noexcept {
    Eigen::Isometry3d X;
    if (!solver.pose(q_rad, X)) return false;
    const Eigen::Vector3d n_Base = X.linear().col(2);
    return d.trajectory.reset(X.translation(), std::atan2(n_Base.y(), n_Base.x())) != TrajectoryResult::kInvalidInput;
  }

  void start(const RobotState& reported) {
    const int n = model.numJoints();
    const RobotState& s = reported;
    if (s.q_rad.size() != n || s.qdot_rad_s.size() != n || s.tau_measured_Nm.size() != n)
      throw std::invalid_argument("HapticController::start: the state must have " + std::to_string(n) +
                                  " values in q, qdot and tau (got " + std::to_string(s.q_rad.size()) + ", " +
                                  std::to_string(s.qdot_rad_s.size()) + ", " +
                                  std::to_string(s.tau_measured_Nm.size()) + ")");
    d.started = false;
    const Fault f = stages::checkState(m, s, d.started, d.last_t_s);
    if (f != Fault::kNone) throw std::invalid_argument(std::string("HapticController::start: ") + toString(f));
    startOnLinkSide(reported);
  }

  void startOnLinkSide(const RobotState& reported) {
    const int n = model.numJoints();
    d.link_started = false;
    stages::linkState(config, reported, config.tick_s, true, d);
    const RobotState& s = d.link;
    if (!stages::computeKinematics(m, solver, s, d.kin) || !resetReferenceTo(s.q_rad))
      throw std::invalid_argument("HapticController::start: KDL cannot evaluate the robot model at this state");
    d.posture = config.posture_q_rad.size() == n ? config.posture_q_rad : s.q_rad;
    observer.reset(d.kin.rigid, s.qdot_rad_s);
    d.ref.X_BasePanel = d.trajectory.pose();
    d.gravity_good = d.kin.g_Nm;
    d.q_good = s.q_rad;
    d.q_hold = s.q_rad;
    d.integral_F.setZero();
    d.stiff_blend = 0.0;
    d.mode = Mode::kIdle;
    d.fault = Fault::kNone;
    d.in_contact = false;
    d.target_active = false;
    d.following = false;
    d.door.reset();
    d.door_engaged = false;
    d.yield_m = 0.0;
    d.dt_s = config.tick_s;
    d.last_t_s = s.t_s;
    d.last_target_s = s.t_s;
    d.last_state_good = true;
    d.state_time = StateTimeOutliers{};
    d.goal = GoalMonitor{};
    d.collision = CollisionState{};
    d.separation_scale = 1.0;
    d.hand_brake = HandBraking{};
    d.lead_scale = 1.0;
    d.status = ControllerStatus{};
    stages::fillStatus(config, d.kin.X_BasePanel, stages::Vector6d::Zero(), d);
    d.started = true;
  }

  bool resetFault() noexcept {
    if (d.mode != Mode::kSafeStop || !d.last_state_good) return false;
    // The last state must have been good: q_good and last_t_s come from it.
    if (!resetReferenceTo(d.q_good)) return false;
    d.integral_F.setZero();
    d.mode = Mode::kIdle;
    d.fault = Fault::kNone;
    stages::endCollision(d);
    d.hand_brake = HandBraking{};
    d.target_active = false;
    d.following = false;
    d.door.reset();
    d.door_engaged = false;
    return true;
  }

  model::RobotModel model;
  std::shared_ptr<const map::ReachabilityLookup> map;
  ControllerConfig config;
  model::TickDynamicsSolver solver;
  MomentumObserver observer;
  StaticWrenchEstimator static_estimator;
  stages::ControllerModel m;
  stages::ControllerData d;
};

HapticController::HapticController(const model::RobotModel& model,
                                   std::shared_ptr<const map::ReachabilityLookup> map,
                                   const ControllerConfig& config) {
  if (!map) throw std::invalid_argument("HapticController: no reachability map given (load one with readMapFile)");
  const std::string problems = validateControllerConfig(config, model.numJoints());
  if (!problems.empty()) throw std::invalid_argument("HapticController: bad config:\n" + problems);
  if (map->map().robot.base_frame != model.baseFrame())
    throw std::invalid_argument("HapticController: the map is in frame '" + map->map().robot.base_frame +
                                "' but the robot model's base is '" + model.baseFrame() +
                                "'; build the map for this robot description");
  impl_ = std::make_unique<Impl>(model, std::move(map), config);
}

HapticController::~HapticController() = default;

void HapticController::start(const RobotState& state) { impl_->start(state); }
PreparedTarget HapticController::prepareTarget(const HapticTarget& target) const { return impl_->prepareTarget(target); }
void HapticController::applyTarget(const PreparedTarget& prepared, double t_s) noexcept {
  impl_->applyTarget(prepared, t_s);
}
void HapticController::setTarget(const HapticTarget& target, double t_s) {
  impl_->applyTarget(impl_->prepareTarget(target), t_s);
}
const Eigen::VectorXd& HapticController::update(const RobotState& state) noexcept {
  if (!impl_->d.started) {
    // Not started: nothing is known of the arm; the only safe output is no torque change.
    impl_->d.tau.setZero();
    impl_->d.command.setZero();
    return impl_->d.command;
  }
  return impl_->update(state);
}
void HapticController::noteUpdateWork(double work_s) noexcept {
  stages::noteUpdateWork(impl_->config, work_s, impl_->d.status.timing);
}
void HapticController::setUserHand(const UserHand& hand) noexcept { impl_->d.hand = hand; }
bool HapticController::resetFault() noexcept { return impl_->resetFault(); }
void HapticController::stop() noexcept { impl_->d.started = false; }
const ControllerStatus& HapticController::status() const noexcept { return impl_->d.status; }
const ControllerConfig& HapticController::config() const noexcept { return impl_->config; }

}  // namespace hwall::control
