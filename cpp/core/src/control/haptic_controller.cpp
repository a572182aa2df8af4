#include "hwall/control/haptic_controller.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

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
      return "robot state time did not advance: safe stop; check the driver's clock (/use_sim_time?)";
    case Fault::kTargetNotFinite: return "target rejected: a NaN or inf in its fields; the board holds";
    case Fault::kTargetBadKind: return "target rejected: unknown kind (use NONE, STATIC_WALL or DOOR); the board holds";
    case Fault::kTargetOutOfRange:
      return "target rejected: contact point too far from the base or sample index not in the map; the board holds";
    case Fault::kTargetBadDoor:
      return "target rejected: door parameters invalid (width, stiffness, damping, hinge distance); the board holds";
    case Fault::kTargetStale: return "target stale: no target message within target_timeout_s; the board holds";
    case Fault::kTorqueClamped: return "a joint torque command reached its limit";
  }
  return "unknown fault";
}

namespace {

void checkPositive(std::ostringstream& out, const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) out << name << " must be finite and > 0 (got " << value << ")\n";
}
void checkNonNegative(std::ostringstream& out, const char* name, double value) {
  if (!(std::isfinite(value) && value >= 0.0)) out << name << " must be finite and >= 0 (got " << value << ")\n";
}

bool allFinite(const Eigen::VectorXd& v) { return v.allFinite(); }

bool isSafeStopFault(Fault fault) {
  return fault == Fault::kStateNotFinite || fault == Fault::kStateWrongSize ||
         fault == Fault::kJointVelocityLimit || fault == Fault::kJointPositionLimit ||
         fault == Fault::kStateTimeGoesBack;
}

}  // namespace

std::string validateControllerConfig(const ControllerConfig& c, int num_joints) {
  std::ostringstream out;
  checkPositive(out, "tick_s", c.tick_s);
  checkPositive(out, "approach_stiffness_N_per_m", c.approach_stiffness_N_per_m);
  checkPositive(out, "approach_rot_stiffness_Nm_per_rad", c.approach_rot_stiffness_Nm_per_rad);
  checkPositive(out, "hold_stiffness_N_per_m", c.hold_stiffness_N_per_m);
  checkPositive(out, "hold_rot_stiffness_Nm_per_rad", c.hold_rot_stiffness_Nm_per_rad);
  checkPositive(out, "damping_ratio", c.damping_ratio);
  checkPositive(out, "effective_mass_kg", c.effective_mass_kg);
  checkPositive(out, "effective_inertia_kg_m2", c.effective_inertia_kg_m2);
  checkNonNegative(out, "integral_gain_per_s", c.integral_gain_per_s);
  checkNonNegative(out, "integral_limit_N", c.integral_limit_N);
  checkNonNegative(out, "integral_limit_Nm", c.integral_limit_Nm);
  checkNonNegative(out, "posture_stiffness_Nm_per_rad", c.posture_stiffness_Nm_per_rad);
  checkNonNegative(out, "posture_damping_Nm_s_per_rad", c.posture_damping_Nm_s_per_rad);
  if (c.posture_q_rad.size() != 0 && c.posture_q_rad.size() != num_joints)
    out << "posture_q_rad must be empty or have " << num_joints << " values (got " << c.posture_q_rad.size() << ")\n";
  if (c.posture_q_rad.size() != 0 && !c.posture_q_rad.allFinite()) out << "posture_q_rad must be finite\n";
  checkNonNegative(out, "joint_damping_Nm_s_per_rad", c.joint_damping_Nm_s_per_rad);
  checkNonNegative(out, "joint_speed_brake_Nm_s_per_rad", c.joint_speed_brake_Nm_s_per_rad);
  if (!(c.joint_speed_brake_fraction >= c.reference_joint_speed_fraction &&
        c.joint_speed_brake_fraction < c.velocity_limit_fraction))
    out << "joint_speed_brake_fraction must be in [reference_joint_speed_fraction, velocity_limit_fraction): the brake "
           "must not fight the path and must act before the safe stop (got "
        << c.joint_speed_brake_fraction << ")\n";
  checkPositive(out, "joint_limit_zone_rad", c.joint_limit_zone_rad);
  if (!(c.reference_joint_speed_fraction > 0.0 && c.reference_joint_speed_fraction < c.velocity_limit_fraction))
    out << "reference_joint_speed_fraction must be in (0, velocity_limit_fraction) (got "
        << c.reference_joint_speed_fraction << "): the reference must leave headroom below the safe stop\n";
  checkNonNegative(out, "joint_limit_stiffness_Nm_per_rad", c.joint_limit_stiffness_Nm_per_rad);
  checkNonNegative(out, "joint_limit_damping_Nm_s_per_rad", c.joint_limit_damping_Nm_s_per_rad);
  if (!(c.velocity_limit_fraction > 0.0 && c.velocity_limit_fraction <= 1.0))
    out << "velocity_limit_fraction must be in (0, 1] (got " << c.velocity_limit_fraction << ")\n";
  if (!(c.torque_limit_fraction > 0.0 && c.torque_limit_fraction <= 1.0))
    out << "torque_limit_fraction must be in (0, 1] (got " << c.torque_limit_fraction << ")\n";
  checkPositive(out, "contact_threshold_N", c.contact_threshold_N);
  checkNonNegative(out, "contact_moving_speed_mps", c.contact_moving_speed_mps);
  if (!(std::isfinite(c.contact_threshold_moving_N) && c.contact_threshold_moving_N >= c.contact_threshold_N))
    out << "contact_threshold_moving_N must be finite and >= contact_threshold_N (got " << c.contact_threshold_moving_N
        << ")\n";
  checkPositive(out, "release_threshold_N", c.release_threshold_N);
  if (c.release_threshold_N >= c.contact_threshold_N)
    out << "release_threshold_N must be below contact_threshold_N (hysteresis; got " << c.release_threshold_N
        << " >= " << c.contact_threshold_N << ")\n";
  checkPositive(out, "release_time_s", c.release_time_s);
  checkPositive(out, "force_limit_N", c.force_limit_N);
  if (c.force_limit_N <= c.contact_threshold_N) out << "force_limit_N must be above contact_threshold_N\n";
  checkPositive(out, "yield_rate_per_s", c.yield_rate_per_s);
  checkPositive(out, "target_timeout_s", c.target_timeout_s);
  checkPositive(out, "max_target_distance_m", c.max_target_distance_m);
  checkPositive(out, "door_virtual_mass_kg", c.door_virtual_mass_kg);
  if (!(c.door_contact_threshold_N > c.release_threshold_N && std::isfinite(c.door_contact_threshold_N)))
    out << "door_contact_threshold_N must be finite and above release_threshold_N (got " << c.door_contact_threshold_N
        << ")\n";
  checkPositive(out, "door_max_closing_speed_mps", c.door_max_closing_speed_mps);
  checkNonNegative(out, "door_impact_damping_Ns_per_m", c.door_impact_damping_Ns_per_m);  // 0 turns it off
  checkPositive(out, "door_impact_damping_time_s", c.door_impact_damping_time_s);
  if (!(c.door_max_angle_rad > 0.0 && c.door_max_angle_rad <= geometry::kPi / 2.0))
    out << "door_max_angle_rad must be in (0, pi/2] (got " << c.door_max_angle_rad << ")\n";
  if (!std::isfinite(c.map_margin_m)) out << "map_margin_m must be finite (< 0: the map's own margin)\n";
  checkPositive(out, "observer.gain_per_s", c.observer.gain_per_s);
  if (!(c.observer.filter_constant >= 0.0 && c.observer.filter_constant < 1.0))
    out << "observer.filter_constant must be in [0, 1) (got " << c.observer.filter_constant
        << "; 1 would hold the estimate at 0 for ever)\n";
  if (c.observer.gain_per_s * c.tick_s >= 1.0)
    out << "observer.gain_per_s times tick_s must be < 1 (got " << c.observer.gain_per_s << " per s at a " << c.tick_s
        << " s tick): the discrete observer is unstable beyond\n";
  checkPositive(out, "observer.pinv_eps", c.observer.pinv_eps);
  if (c.observer.pinv_max_iterations < 1)
    out << "observer.pinv_max_iterations must be >= 1 (got " << c.observer.pinv_max_iterations << ")\n";
  if (!c.observer.g_Base_m_s2.allFinite())
    out << "observer.g_Base_m_s2 must be finite (gravity in the base frame, e.g. [0, 0, -9.81])\n";
  if (std::abs(c.observer.sample_frequency_Hz * c.tick_s - 1.0) > 1e-6)
    out << "observer.sample_frequency_Hz must be 1 / tick_s (got " << c.observer.sample_frequency_Hz << " Hz for a "
        << c.tick_s << " s tick)\n";
  try {
    BoardTrajectory::validate(c.motion);
  } catch (const std::invalid_argument& e) {
    out << "motion: " << e.what() << "\n";
  }
  return out.str();
}

struct HapticController::Impl {
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;

  Impl(const model::RobotModel& m, std::shared_ptr<const map::ReachabilityLookup> lookup, const ControllerConfig& c)
      : model(m),
        map(std::move(lookup)),
        config(c),
        kin(model),
        dyn(model, c.observer.g_Base_m_s2),
        observer(model, c.observer),
        static_estimator(model, c.observer.g_Base_m_s2),
        trajectory(c.motion) {
    const int n = model.numJoints();
    tau.setZero(n);
    tau_limit = model.limits().effort_Nm * config.torque_limit_fraction;
    q_good.setZero(n);
    gravity_good.setZero(n);
    q_hold.setZero(n);
    posture.setZero(n);
    tau_task.setZero(n);
    tau_null.setZero(n);
    qdot_ref.setZero(n);
    jt_pinv.setZero(n, 6);
    null_projector.setZero(n, n);
    JJt.setZero();
    K.setZero();
    D.setZero();
    integral_F.setZero();
  }

  // --- set-up and per-tick pieces -------------------------------------------------------

  void setGains(bool stiff) {
    const double k_lin = stiff ? config.hold_stiffness_N_per_m : config.approach_stiffness_N_per_m;
    const double k_rot = stiff ? config.hold_rot_stiffness_Nm_per_rad : config.approach_rot_stiffness_Nm_per_rad;
    const double d_lin = 2.0 * config.damping_ratio * std::sqrt(k_lin * config.effective_mass_kg);
    const double d_rot = 2.0 * config.damping_ratio * std::sqrt(k_rot * config.effective_inertia_kg_m2);
    K.diagonal() << k_lin, k_lin, k_lin, k_rot, k_rot, k_rot;
    D.diagonal() << d_lin, d_lin, d_lin, d_rot, d_rot, d_rot;
  }

  // Returns kNone for a usable state; writes nothing else.
  Fault checkState(const RobotState& s) const {
    const int n = model.numJoints();
    if (s.q_rad.size() != n || s.qdot_rad_s.size() != n || s.tau_measured_Nm.size() != n)
      return Fault::kStateWrongSize;
    if (!std::isfinite(s.t_s) || !allFinite(s.q_rad) || !allFinite(s.qdot_rad_s) || !allFinite(s.tau_measured_Nm))
      return Fault::kStateNotFinite;
    if (started && !(s.t_s > last_t_s)) return Fault::kStateTimeGoesBack;
    const model::JointLimits& lim = model.limits();
    for (int i = 0; i < n; ++i) {
      if (s.q_rad[i] < lim.lower_rad[i] || s.q_rad[i] > lim.upper_rad[i]) return Fault::kJointPositionLimit;
      if (std::abs(s.qdot_rad_s[i]) > config.velocity_limit_fraction * lim.velocity_rad_s[i])
        return Fault::kJointVelocityLimit;
    }
    return Fault::kNone;
  }

  void enterSafeStop(Fault why) {
    // Hold the last good posture: a state past a limit may be a glitch or the arm already
    // drifting out; either way the posture before it is where the arm should stay.
    if (mode != Mode::kSafeStop) q_hold = q_good;
    mode = Mode::kSafeStop;
    fault = why;
    in_contact = false;
  }

  // Joint-space hold at q_hold: gravity, a moderate spring and damping. Used in SAFE_STOP
  // only; with an unusable state only the last good gravity torque (it cannot be computed).
  void safeStopTorque(const RobotState& s, bool state_usable) {
    if (!state_usable) {
      tau = gravity_good;
      return;
    }
    // Critically damped at kHold_rad_s for every joint whatever the posture: the mass
    // matrix scales the spring and the damper (a fixed joint gain rings on the shoulder).
    constexpr double kHold_rad_s = 10.0;
    tau_null.noalias() = (kHold_rad_s * kHold_rad_s) * (q_hold - s.q_rad) - (2.0 * kHold_rad_s) * s.qdot_rad_s;
    tau.noalias() = model::massMatrix(model, dyn, s.q_rad) * tau_null;
    const Eigen::VectorXd& g = model::gravityTorques(model, dyn, s.q_rad);
    gravity_good = g;
    tau += g + model::coriolisTorques(model, dyn, s.q_rad, s.qdot_rad_s);
  }

  // Reachability of a board pose on the map (the door checks its swing with it too).
  map::LookupResult lookup(double yaw_rad, const Eigen::Vector3d& p_BasePanel) const {
    const double margin = config.map_margin_m >= 0.0 ? config.map_margin_m : map->defaultMarginM();
    return map->lookup(yaw_rad, p_BasePanel, margin);
  }

  void holdHere() {
    // Freeze the reference where it is now (the safest "do not move"): at rest.
    const BoardState& st = trajectory.state();
    trajectory.reset(st.pos.head<3>(), st.pos[3]);
    following = false;
  }

  void rejectTarget(Fault why) {
    fault = why;
    if (mode == Mode::kSafeStop) return;
    if (!in_contact) {
      holdHere();
      mode = Mode::kIdle;
    }
    target_active = false;
  }

  void setTarget(const HapticTarget& t, double t_s) {
    if (mode == Mode::kSafeStop) {
      last_target_s = t_s;  // keep the watchdog quiet; the target is not acted on
      return;
    }
    if (t.kind == TargetKind::kNone) {
      target_active = false;
      last_target_s = t_s;
      if (!isSafeStopFault(fault)) fault = Fault::kNone;
      if (!in_contact) {
        holdHere();
        mode = Mode::kIdle;
      }
      status.target_id = t.target_id;
      return;
    }
    if (t.kind != TargetKind::kStaticWall && t.kind != TargetKind::kDoor) return rejectTarget(Fault::kTargetBadKind);
    const bool is_door = t.kind == TargetKind::kDoor;
    bool finite = std::isfinite(t.wall_yaw_rad) && t.p_BaseContact_m.allFinite();
    if (is_door)
      finite = finite && t.p_BaseHinge_m.allFinite() && std::isfinite(t.door_width_m) &&
               std::isfinite(t.door_stiffness_N_per_m) && std::isfinite(t.door_damping_Ns_per_m);
    if (!finite) return rejectTarget(Fault::kTargetNotFinite);
    const auto& samples = map->map().yaw_samples_rad;
    if (t.p_BaseContact_m.norm() > config.max_target_distance_m || t.sample_index < -1 ||
        t.sample_index >= static_cast<std::int32_t>(samples.size()))
      return rejectTarget(Fault::kTargetOutOfRange);

    // The orientation sample: the VR side's, or the nearest one.
    std::int32_t sample = t.sample_index;
    if (sample < 0) sample = map->snap(t.wall_yaw_rad).sample_index;
    const double sample_yaw = samples[static_cast<std::size_t>(sample)];

    std::optional<DoorModel> new_door;
    double door_max_angle = config.door_max_angle_rad;
    if (is_door) {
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
      if (!validateDoorParams(p).empty() || t.door_stiffness_N_per_m <= 0.0)
        return rejectTarget(Fault::kTargetBadDoor);
      DoorModel probe(p);
      // The swing may leave the map's workspace: the door then stops opening where the
      // board can no longer follow (checked every 2 degrees with each angle's own yaw).
      constexpr double kSwingStep_rad = 2.0 * geometry::kPi / 180.0;
      door_max_angle = 0.0;
      for (double a = kSwingStep_rad; a <= config.door_max_angle_rad + 1e-12; a += kSwingStep_rad) {
        const Eigen::Isometry3d X = probe.X_BasePanelAt(a);
        if (!lookup(probe.yawAt(a), X.translation()).reachable) break;
        door_max_angle = a;
      }
      p.max_angle_rad = std::max(door_max_angle, 1e-3);
      new_door.emplace(p);
    }

    const map::LookupResult r = lookup(sample_yaw, t.p_BaseContact_m);
    last_target_s = t_s;
    if (!isSafeStopFault(fault)) fault = Fault::kNone;
    const bool new_target = !target_active || t.target_id != status.target_id || t.kind != target.kind;
    target = t;
    target_active = true;
    status.target_id = t.target_id;
    status.sample_index = sample;
    status.redirection_rad = geometry::wrapToPi(sample_yaw - t.wall_yaw_rad);
    status.reachable = r.reachable;

    if (in_contact) return;  // the hand is on the board: it does not move away under it
    if (!r.reachable) {
      if (mode != Mode::kUnreachable) holdHere();
      mode = Mode::kUnreachable;
      following = false;
      return;
    }
    // Until the hand first touches it, the closed door follows the predicted contact point.
    if (is_door && (new_target || !door || !door_engaged)) door = std::move(new_door);
    if (!is_door) door.reset();
    mode = is_door ? Mode::kDoor : Mode::kApproach;
    following = true;
    if (new_target) door_engaged = false;
    trajectory.setGoal(t.p_BaseContact_m, sample_yaw);
  }

  const Eigen::VectorXd& update(const RobotState& s) {
    const Fault state_fault = checkState(s);
    last_state_good = state_fault == Fault::kNone;
    if (state_fault != Fault::kNone) {
      const bool usable = state_fault == Fault::kJointVelocityLimit || state_fault == Fault::kJointPositionLimit;
      enterSafeStop(state_fault);
      safeStopTorque(s, usable);
      if (usable) last_t_s = s.t_s;
      clampTorque();
      status.mode = mode;
      status.fault = fault;
      return tau;
    }
    last_t_s = s.t_s;
    q_good = s.q_rad;

    // Kinematics and estimation.
    const Eigen::Isometry3d X_BasePanel = model::forwardKinematics(model, kin, s.q_rad);
    const Matrix6Xd& J = model::tipJacobian(model, kin, s.q_rad);
    const Vector6d V = J * s.qdot_rad_s;
    const WrenchEstimate& w = observer.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    status.wrench = w;
    const double f_perp = w.valid ? w.normal_force_N : 0.0;
    const Eigen::VectorXd& g = model::gravityTorques(model, dyn, s.q_rad);
    gravity_good = g;
    status.wrench_static = static_estimator.update(J, X_BasePanel, g, s.tau_measured_Nm);
    // Damped pseudo-inverse J^+ = J^T (J J^T + lambda^2 I)^-1 (nullspace and joint speeds).
    constexpr double kDampingSquared = 1e-4;
    JJt.noalias() = J * J.transpose();
    JJt.diagonal().array() += kDampingSquared;
    JJt_llt.compute(JJt);
    jt_pinv.transpose() = JJt_llt.solve(J);  // (J J^T)^-1 J, i.e. (J^+)^T

    if (mode == Mode::kSafeStop) {
      safeStopTorque(s, true);
      clampTorque();
      fillStatus(X_BasePanel, V);
      return tau;
    }

    // Target watchdog: a target that stops coming is not followed any more.
    if (target_active && s.t_s - last_target_s > config.target_timeout_s) {
      fault = Fault::kTargetStale;
      target_active = false;
      if (!in_contact) {
        holdHere();
        if (mode == Mode::kApproach || mode == Mode::kUnreachable) mode = Mode::kIdle;
      }
    }

    // Contact: onset on the threshold, release after release_time_s below the lower one.
    // While the reference moves, the observer's error from the arm's own dynamics (a model
    // a few percent off) can pass the threshold without a hand: a higher one applies then.
    const bool reference_moving = trajectory.state().vel.head<3>().norm() > config.contact_moving_speed_mps;
    // A door is compliant anyway: a lower threshold lets it start opening sooner, so the
    // hand does not first push a closed door (a breakaway force the door law does not have).
    const double threshold_N = reference_moving    ? config.contact_threshold_moving_N
                               : mode == Mode::kDoor ? config.door_contact_threshold_N
                                                     : config.contact_threshold_N;
    if (!in_contact && f_perp > threshold_N && (mode == Mode::kApproach || mode == Mode::kDoor)) {
      in_contact = true;
      status.contact_time_s = s.t_s;
      below_release_s = 0.0;
      if (mode == Mode::kApproach) {
        // The wall stays where the hand met it; a board still moving stops as fast as its
        // jerk limit allows (freezing the reference at once would jerk the wrist).
        if (trajectory.arrived()) holdHere();
        else { trajectory.stop(); following = false; }
        mode = Mode::kHold;
      } else {
        door_engaged = true;
      }
    } else if (in_contact) {
      below_release_s = f_perp < config.release_threshold_N ? below_release_s + config.tick_s : 0.0;
      if (below_release_s >= config.release_time_s) {
        in_contact = false;
        yield_m = 0.0;
        if (mode == Mode::kHold) mode = target_active && status.reachable ? Mode::kApproach : Mode::kIdle;
        if (mode == Mode::kApproach && target_active) {
          following = true;
          trajectory.setGoal(target.p_BaseContact_m, map->map().yaw_samples_rad[static_cast<std::size_t>(status.sample_index)]);
        }
      }
    }

    // Reference.
    if (mode == Mode::kDoor && door && door_engaged) {
      door->step(config.tick_s, in_contact ? f_perp : 0.0);
      const Eigen::Isometry3d X_door = door->X_BasePanel();
      trajectory.reset(X_door.translation(), door->yawAt(door->state().angle_rad));
      // The hand has left and the spring has closed the door again: wait for the next push.
      if (!in_contact && door->state().angle_rad <= 1e-4 && std::abs(door->state().rate_rad_s) < 1e-3) {
        door->reset();
        door_engaged = false;
      }
    } else {
      // The path's Cartesian limits do not bound the joints' speeds (near a singularity or
      // when the wrist turns the board, a joint turns several times faster than the board):
      // the reference runs slower in time wherever it would ask a joint for more than
      // reference_joint_speed_fraction of its limit. Slows at once, recovers in 0.2 s.
      qdot_ref.noalias() = jt_pinv * trajectory.twist();
      double ratio = 0.0;
      for (int i = 0; i < qdot_ref.size(); ++i)
        ratio = std::max(ratio, std::abs(qdot_ref[i]) /
                                    (config.reference_joint_speed_fraction * model.limits().velocity_rad_s[i]));
      const double wanted = ratio > 1.0 ? 1.0 / ratio : 1.0;
      time_scale = std::min(wanted, time_scale + config.tick_s / 0.2);
      trajectory.step(config.tick_s * time_scale);
    }
    X_ref = trajectory.pose();
    Vector6d V_ref = trajectory.twist() * time_scale;
    Vector6d A_ref = trajectory.accel() * (time_scale * time_scale);
    if (mode == Mode::kDoor && door && door_engaged) {
      // The board moves with the door: its reference velocity is the door leaf's at the
      // contact point (else the damping would resist the swing and the hand would feel it).
      const double angle = door->state().angle_rad;
      const double rate = door->state().rate_rad_s;
      constexpr double kDelta_rad = 1e-6;
      const double sense = (door->yawAt(angle + kDelta_rad) - door->yawAt(angle)) / kDelta_rad;
      V_ref.head<3>() = (door->X_BasePanelAt(angle + kDelta_rad).translation() - X_ref.translation()) *
                        (rate / kDelta_rad);
      V_ref.tail<3>() = Eigen::Vector3d(0.0, 0.0, sense * rate);
      A_ref.setZero();
    }

    // Force limit: past it the reference backs off along the normal, so the board yields.
    const Eigen::Vector3d n_Base = X_ref.linear().col(2);
    if (in_contact) {
      const double excess_N = f_perp - config.force_limit_N;
      const double k_lin = config.hold_stiffness_N_per_m;
      if (excess_N > 0.0) yield_m += config.yield_rate_per_s * config.tick_s * excess_N / k_lin;
      else yield_m = std::max(0.0, yield_m + config.yield_rate_per_s * config.tick_s * excess_N / k_lin);
      X_ref.translation() -= yield_m * n_Base;
    }

    // Cartesian impedance.
    const bool stiff = in_contact || mode == Mode::kHold || (mode == Mode::kDoor && door_engaged);
    setGains(stiff);
    Vector6d e;
    e.head<3>() = X_ref.translation() - X_BasePanel.translation();
    const Eigen::AngleAxisd rot_error(X_ref.linear() * X_BasePanel.linear().transpose());
    e.tail<3>() = rot_error.angle() * rot_error.axis();
    // Co-location integral: removes the static error of the gravity model while the board is
    // near its goal and free; frozen in contact (it would fight the hand).
    // Rotation too: joint friction against the rotational stiffness leaves the yaw short.
    if (!in_contact && e.head<3>().norm() < 0.02 && config.integral_gain_per_s > 0.0) {
      integral_F += config.integral_gain_per_s * config.tick_s * K.diagonal().cwiseProduct(e);
      const double norm_N = integral_F.head<3>().norm();
      if (norm_N > config.integral_limit_N) integral_F.head<3>() *= config.integral_limit_N / norm_N;
      const double norm_Nm = integral_F.tail<3>().norm();
      if (norm_Nm > config.integral_limit_Nm) integral_F.tail<3>() *= config.integral_limit_Nm / norm_Nm;
    }
    Vector6d F = K * e + D * (V_ref - V) + integral_F;
    F.head<3>() += config.effective_mass_kg * A_ref.head<3>();
    F.tail<3>() += config.effective_inertia_kg_m2 * A_ref.tail<3>();

    tau_task.noalias() = J.transpose() * F;

    // Nullspace posture: projector I - J^T (J^+)^T.
    null_projector.setIdentity();
    null_projector.noalias() -= J.transpose() * jt_pinv.transpose();
    tau_null.noalias() = config.posture_stiffness_Nm_per_rad * (posture - s.q_rad) -
                         config.posture_damping_Nm_s_per_rad * s.qdot_rad_s;
    // Joint damping: in IDLE and APPROACH its nullspace part only (it would drag the board
    // off its path); in contact, HOLD and DOOR on every joint (it damps the hand's impact; a
    // door's first tap comes before the door is engaged, and without it the tap's knock-back
    // reached 0.76 N against the door law on the bench, 0.47 N with it).
    const bool damp_all = stiff || mode == Mode::kDoor;
    if (!damp_all) tau_null.noalias() -= config.joint_damping_Nm_s_per_rad * s.qdot_rad_s;
    tau.noalias() = null_projector * tau_null;

    tau += tau_task + g + model::coriolisTorques(model, dyn, s.q_rad, s.qdot_rad_s);
    if (damp_all) tau.noalias() -= config.joint_damping_Nm_s_per_rad * s.qdot_rad_s;

    // Joint limits: a joint past joint_speed_brake_fraction of its speed limit is braked. In
    // the zone next to a position limit a spring pushes the joint back out, and a damper
    // brakes it while it still moves toward the limit (the spring alone lets a joint that
    // arrives fast, pulled by the Cartesian reference, run past its limit).
    const model::JointLimits& lim = model.limits();
    for (int i = 0; i < model.numJoints(); ++i) {
      const double too_fast_rad_s = std::abs(s.qdot_rad_s[i]) - config.joint_speed_brake_fraction * lim.velocity_rad_s[i];
      if (too_fast_rad_s > 0.0)
        tau[i] -= std::copysign(config.joint_speed_brake_Nm_s_per_rad * too_fast_rad_s, s.qdot_rad_s[i]);
      const double to_lower = s.q_rad[i] - lim.lower_rad[i];
      const double to_upper = lim.upper_rad[i] - s.q_rad[i];
      if (to_lower < config.joint_limit_zone_rad) {
        tau[i] += config.joint_limit_stiffness_Nm_per_rad * (config.joint_limit_zone_rad - to_lower);
        if (s.qdot_rad_s[i] < 0.0) tau[i] -= config.joint_limit_damping_Nm_s_per_rad * s.qdot_rad_s[i];
      }
      if (to_upper < config.joint_limit_zone_rad) {
        tau[i] -= config.joint_limit_stiffness_Nm_per_rad * (config.joint_limit_zone_rad - to_upper);
        if (s.qdot_rad_s[i] > 0.0) tau[i] -= config.joint_limit_damping_Nm_s_per_rad * s.qdot_rad_s[i];
      }
    }
    const bool clamped = clampTorque();
    if (clamped && fault == Fault::kNone) fault = Fault::kTorqueClamped;
    if (!clamped && fault == Fault::kTorqueClamped) fault = Fault::kNone;

    fillStatus(X_BasePanel, V);
    return tau;
  }

  bool clampTorque() {
    bool clamped = false;
    for (int i = 0; i < tau.size(); ++i) {
      if (tau[i] > tau_limit[i]) { tau[i] = tau_limit[i]; clamped = true; }
      if (tau[i] < -tau_limit[i]) { tau[i] = -tau_limit[i]; clamped = true; }
    }
    return clamped;
  }

  void fillStatus(const Eigen::Isometry3d& X_BasePanel, const Vector6d& V) {
    status.mode = mode;
    status.fault = fault;
    status.in_contact = in_contact;
    status.X_BasePanel = X_BasePanel;
    status.X_BasePanelRef = X_ref;
    status.V_BasePanel = V;
    status.door_angle_rad = door ? door->state().angle_rad : 0.0;
    status.door_displacement_m = door ? door->state().displacement_m : 0.0;
    // Arrived within 2 mm, 0.01 rad and 1 cm/s; it stays arrived until the board is 3 mm,
    // 0.015 rad off or faster than 2.5 cm/s (half the contact speed target): a board settling
    // at its goal crosses 1 cm/s more than once.
    const bool was = status.board_arrived;
    status.board_arrived = trajectory.arrived() &&
                           (X_ref.translation() - X_BasePanel.translation()).norm() < (was ? 0.003 : 0.002) &&
                           Eigen::AngleAxisd(X_ref.linear() * X_BasePanel.linear().transpose()).angle() < (was ? 0.015 : 0.01) &&
                           V.head<3>().norm() < (was ? 0.025 : 0.01) &&
                           (mode == Mode::kApproach || mode == Mode::kHold || mode == Mode::kDoor);
  }

  void start(const RobotState& s) {
    const int n = model.numJoints();
    if (s.q_rad.size() != n || s.qdot_rad_s.size() != n || s.tau_measured_Nm.size() != n)
      throw std::invalid_argument("HapticController::start: the state must have " + std::to_string(n) +
                                  " values in q, qdot and tau (got " + std::to_string(s.q_rad.size()) + ", " +
                                  std::to_string(s.qdot_rad_s.size()) + ", " +
                                  std::to_string(s.tau_measured_Nm.size()) + ")");
    started = false;
    const Fault f = checkState(s);
    if (f != Fault::kNone) throw std::invalid_argument(std::string("HapticController::start: ") + toString(f));
    posture = config.posture_q_rad.size() == n ? config.posture_q_rad : s.q_rad;
    observer.reset(s.q_rad, s.qdot_rad_s);
    const Eigen::Isometry3d X = model::forwardKinematics(model, kin, s.q_rad);
    const Eigen::Vector3d n_Base = X.linear().col(2);
    trajectory.reset(X.translation(), std::atan2(n_Base.y(), n_Base.x()));
    X_ref = trajectory.pose();
    gravity_good = model::gravityTorques(model, dyn, s.q_rad);
    q_good = s.q_rad;
    q_hold = s.q_rad;
    integral_F.setZero();
    mode = Mode::kIdle;
    fault = Fault::kNone;
    in_contact = false;
    target_active = false;
    following = false;
    door.reset();
    door_engaged = false;
    yield_m = 0.0;
    last_t_s = s.t_s;
    last_target_s = s.t_s;
    last_state_good = true;
    status = ControllerStatus{};
    fillStatus(X, Vector6d::Zero());
    started = true;
  }

  bool resetFault() {
    if (mode != Mode::kSafeStop || !last_state_good) return false;
    // The last state must have been good: q_good and last_t_s come from it.
    const Eigen::Isometry3d X = model::forwardKinematics(model, kin, q_good);
    const Eigen::Vector3d n_Base = X.linear().col(2);
    trajectory.reset(X.translation(), std::atan2(n_Base.y(), n_Base.x()));
    integral_F.setZero();
    mode = Mode::kIdle;
    fault = Fault::kNone;
    target_active = false;
    following = false;
    door.reset();
    door_engaged = false;
    return true;
  }

  // --- data ----------------------------------------------------------------------------
  model::RobotModel model;
  std::shared_ptr<const map::ReachabilityLookup> map;
  ControllerConfig config;
  model::RobotData kin;
  model::DynamicsData dyn;
  MomentumObserver observer;
  StaticWrenchEstimator static_estimator;
  BoardTrajectory trajectory;
  std::optional<DoorModel> door;

  Mode mode = Mode::kIdle;
  Fault fault = Fault::kNone;
  bool started = false;
  bool last_state_good = false;
  bool in_contact = false;
  bool target_active = false;
  bool following = false;
  bool door_engaged = false;
  double below_release_s = 0.0;
  double yield_m = 0.0;
  double time_scale = 1.0;  // reference time per real time (joint speed limit)
  double last_t_s = 0.0;
  double last_target_s = 0.0;
  HapticTarget target;
  ControllerStatus status;

  Eigen::Isometry3d X_ref = Eigen::Isometry3d::Identity();
  Eigen::VectorXd tau, tau_limit, q_good, gravity_good, q_hold, posture, tau_task, tau_null, qdot_ref;
  Eigen::MatrixXd jt_pinv, null_projector;
  Matrix6d JJt;
  Eigen::LLT<Matrix6d> JJt_llt;
  Matrix6d K, D;
  Vector6d integral_F;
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
void HapticController::setTarget(const HapticTarget& target, double t_s) { impl_->setTarget(target, t_s); }
const Eigen::VectorXd& HapticController::update(const RobotState& state) {
  if (!impl_->started) {
    // Not started: nothing is known of the arm; the only safe output is no torque change.
    impl_->tau.setZero();
    return impl_->tau;
  }
  return impl_->update(state);
}
bool HapticController::resetFault() { return impl_->resetFault(); }
void HapticController::stop() { impl_->started = false; }
const ControllerStatus& HapticController::status() const { return impl_->status; }
const ControllerConfig& HapticController::config() const { return impl_->config; }

}  // namespace hwall::control
