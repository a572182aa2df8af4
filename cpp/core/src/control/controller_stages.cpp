#include "hwall/control/controller_stages.hpp"

#include <algorithm>
#include <cmath>

namespace hwall::control::stages {

ControllerModel makeControllerModel(const model::RobotModel& robot, const map::ReachabilityLookup& map,
                                    const ControllerConfig& config) {
  return ControllerModel{robot, map, config, robot.limits().effort_Nm * config.torque_limit_fraction};
}

void ControllerData::resize(int n) {
  tau.setZero(n);
  command.setZero(n);
  q_good.setZero(n);
  gravity_good.setZero(n);
  q_hold.setZero(n);
  posture.setZero(n);
  tau_task.setZero(n);
  tau_null.setZero(n);
  qdot_ref.setZero(n);
  null_projector.setZero(n, n);
  link.q_rad.setZero(n);
  link.qdot_rad_s.setZero(n);
  link.tau_measured_Nm.setZero(n);
  tau_J_previous.setZero(n);
  deflection_rate_rad_s.setZero(n);
  link_q_hat_rad.setZero(n);
  link_v_hat_rad_s.setZero(n);
  link_work.setZero(n);
  link_mass_ldlt = Eigen::LDLT<Eigen::MatrixXd>(n);
  qdot_damped_rad_s.setZero(n);
  qdot_leaf_rad_s.setZero(n);
  qdot_relative_rad_s.setZero(n);
  D_joint.setZero(n, n);
  JtD.setZero(n, 6);
  law_offset_rad.setZero(n);
  damping_scale.setOnes(n);
  kin.rigid.resize(n);
  kin.J.setZero(6, n);
  kin.g_Nm.setZero(n);
  kin.jt_pinv.setZero(n, 6);
  gains = ImpedanceGains{};
  integral_F.setZero();
}

Fault checkState(const ControllerModel& m, const RobotState& s, bool started, double last_t_s) {
  const int n = m.robot.numJoints();
  if (s.q_rad.size() != n || s.qdot_rad_s.size() != n || s.tau_measured_Nm.size() != n)
    return Fault::kStateWrongSize;
  if (!std::isfinite(s.t_s) || !s.q_rad.allFinite() || !s.qdot_rad_s.allFinite() || !s.tau_measured_Nm.allFinite())
    return Fault::kStateNotFinite;
  if (started && !(s.t_s > last_t_s)) return Fault::kStateTimeGoesBack;
  const model::JointLimits& lim = m.robot.limits();
  for (int i = 0; i < n; ++i) {
    if (s.q_rad[i] < lim.lower_rad[i] || s.q_rad[i] > lim.upper_rad[i]) return Fault::kJointPositionLimit;
    if (std::abs(s.qdot_rad_s[i]) > m.config.velocity_limit_fraction * lim.velocity_rad_s[i])
      return Fault::kJointVelocityLimit;
  }
  return Fault::kNone;
}

bool isSafeStopFault(Fault fault) {
  return fault == Fault::kStateNotFinite || fault == Fault::kStateWrongSize || fault == Fault::kJointVelocityLimit ||
         fault == Fault::kJointPositionLimit || fault == Fault::kStateTimeGoesBack || fault == Fault::kStateTimeJump;
}

bool stepPeriod(const ControllerConfig& c, double period_s, ControllerData& d) {
  TickTiming& timing = d.status.timing;
  timing.period_s = period_s;
  timing.period_max_s = std::max(timing.period_max_s, period_s);
  if (period_s > c.late_period_s) ++timing.late_periods;
  const bool gap = period_s > c.max_period_s;
  if (gap) ++timing.gaps;
  d.dt_s = gap ? c.max_period_s : period_s;
  return gap;
}

void noteUpdateWork(const ControllerConfig& c, double work_s, TickTiming& timing) {
  if (!std::isfinite(work_s) || work_s < 0.0) return;  // not a measurement
  timing.update_work_s = work_s;
  timing.update_work_max_s = std::max(timing.update_work_max_s, work_s);
  if (work_s > c.update_work_budget_s) ++timing.deadline_misses;
}

void enterSafeStop(ControllerData& d, Fault why) {
  if (d.mode != Mode::kSafeStop) d.q_hold = d.q_good;
  endCollision(d);
  d.mode = Mode::kSafeStop;
  d.fault = why;
  d.in_contact = false;
}

void safeStopTorque(const ControllerModel& m, ControllerData& d, const RobotState& s, bool state_usable) {
  if (!state_usable) {
    d.tau = d.gravity_good;
    return;
  }
  const double w = m.config.safe_stop_bandwidth_rad_s;
  d.tau_null.noalias() = (w * w) * (d.q_hold - s.q_rad) - (2.0 * w) * s.qdot_rad_s;
  d.tau.noalias() = d.kin.rigid.M_kg_m2 * d.tau_null;
  d.gravity_good = d.kin.g_Nm;
  d.tau += d.kin.g_Nm + d.kin.rigid.coriolis_Nm;
}

namespace {

// linkState's link-side state observer (link_velocity_observer_rad_s): the links' model driven
// by the measured joint torque, corrected by the measured link position, one step of dt_s
// (symplectic: velocity, then position, then the correction).
void linkObserver(const ControllerConfig& c, const RobotState& s, double dt_s, bool restart, ControllerData& d) {
  RobotState& l = d.link;
  const Eigen::VectorXd& K = c.joint_stiffness_Nm_per_rad;
  l.q_rad = s.q_rad - s.tau_measured_Nm.cwiseQuotient(K);
  const Eigen::MatrixXd& M = d.kin.rigid.M_kg_m2;
  bool model_usable = !restart && M.rows() == K.size() && M.allFinite() && d.kin.rigid.coriolis_Nm.allFinite() &&
                      d.kin.rigid.gravity_Nm.allFinite();
  if (model_usable) {
    d.link_mass_ldlt.compute(M);
    model_usable = d.link_mass_ldlt.info() == Eigen::Success;
  }
  if (model_usable) {
    d.link_work = s.tau_measured_Nm - d.kin.rigid.coriolis_Nm - d.kin.rigid.gravity_Nm;
    d.link_work = d.link_mass_ldlt.solve(d.link_work);  // the links' acceleration
    d.link_v_hat_rad_s += dt_s * d.link_work;
    d.link_q_hat_rad += dt_s * d.link_v_hat_rad_s;
    const double w = c.link_velocity_observer_rad_s;
    d.link_work = l.q_rad - d.link_q_hat_rad;  // the measured position's correction
    d.link_q_hat_rad += (2.0 * w * dt_s) * d.link_work;
    d.link_v_hat_rad_s += (w * w * dt_s) * d.link_work;
    model_usable = d.link_v_hat_rad_s.allFinite() && d.link_q_hat_rad.allFinite();
  }
  if (!model_usable) {
    // A restart (start, a gap) or no model to predict with: the link at the measured position
    // with the motor's velocity (the joint springs at rest relative to it).
    d.link_q_hat_rad = l.q_rad;
    d.link_v_hat_rad_s = s.qdot_rad_s;
  }
  d.tau_J_previous = s.tau_measured_Nm;
  d.deflection_rate_rad_s = s.qdot_rad_s - d.link_v_hat_rad_s;
  d.link_started = true;
  l.qdot_rad_s = d.link_v_hat_rad_s;
  d.qdot_damped_rad_s = c.damp_motor_velocity != 0 ? s.qdot_rad_s : l.qdot_rad_s;
}

}  // namespace

void linkState(const ControllerConfig& c, const RobotState& s, double dt_s, bool restart, ControllerData& d) {
  RobotState& l = d.link;
  l.t_s = s.t_s;
  l.tau_measured_Nm = s.tau_measured_Nm;
  const Eigen::VectorXd& K = c.joint_stiffness_Nm_per_rad;
  if (K.size() != s.q_rad.size()) {
    l.q_rad = s.q_rad;
    l.qdot_rad_s = s.qdot_rad_s;
    d.qdot_damped_rad_s = s.qdot_rad_s;
    return;
  }
  const bool restarting = restart || !d.link_started;
  if (c.link_velocity_observer_rad_s > 0.0) {
    linkObserver(c, s, dt_s, restarting, d);
    return;
  }
  if (restarting) {
    d.deflection_rate_rad_s.setZero();
  } else {
    // First-order low-pass of the sensor's finite difference (its noise over one period
    // would otherwise reach the damping: 0.05 N m / 2000 N m/rad / 1 ms = 0.025 rad/s).
    const double alpha = dt_s / (c.link_rate_filter_s + dt_s);
    for (Eigen::Index i = 0; i < K.size(); ++i) {
      const double raw = (s.tau_measured_Nm[i] - d.tau_J_previous[i]) / (K[i] * dt_s);
      d.deflection_rate_rad_s[i] += alpha * (raw - d.deflection_rate_rad_s[i]);
    }
  }
  d.tau_J_previous = s.tau_measured_Nm;
  d.link_started = true;
  l.q_rad = s.q_rad - s.tau_measured_Nm.cwiseQuotient(K);
  l.qdot_rad_s = s.qdot_rad_s - d.deflection_rate_rad_s;
  d.qdot_damped_rad_s = c.damp_motor_velocity != 0 ? s.qdot_rad_s : l.qdot_rad_s;
}

Eigen::Isometry3d lawPose(const ControllerConfig& c, const Matrix6d& K_Cart, const Kinematics& k, const RobotState& s,
                          ControllerData& d) {
  const Eigen::VectorXd& K = c.joint_stiffness_Nm_per_rad;
  if (K.size() != s.q_rad.size()) return k.X_BasePanel;
  for (Eigen::Index i = 0; i < K.size(); ++i) {
    double k_ii = 0.0;
    for (int r = 0; r < 6; ++r) k_ii += K_Cart(r, r) * k.J(r, i) * k.J(r, i);
    const double b = k_ii > 0.0 ? std::min(1.0, c.link_torque_feedback_max * K[i] / k_ii) : 1.0;
    d.law_offset_rad[i] = (1.0 - b) * (s.tau_measured_Nm[i] - k.g_Nm[i]) / K[i];
  }
  // Small offsets (mrad): first order through J.
  const Vector6d dX = k.J * d.law_offset_rad;
  Eigen::Isometry3d X = k.X_BasePanel;
  X.translation() += dX.head<3>();
  const double angle = dX.tail<3>().norm();
  if (angle > 0.0) X.linear() = Eigen::AngleAxisd(angle, dX.tail<3>() / angle).toRotationMatrix() * X.linear();
  return X;
}

void boundDelayedDamping(const ControllerConfig& c, const Eigen::MatrixXd& M, Eigen::MatrixXd& D,
                         Eigen::VectorXd& scale) {
  scale.setOnes();
  if (!(c.loop_delay_s > 0.0)) return;
  for (Eigen::Index i = 0; i < D.rows(); ++i) {
    const bool motor = c.motor_inertia_kg_m2.size() == D.rows() && c.joint_stiffness_Nm_per_rad.size() == D.rows() &&
                       c.damp_motor_velocity != 0;
    const double inertia = motor ? c.motor_inertia_kg_m2[i] : M(i, i);
    const double bound = c.damping_phase_lag_rad * inertia / c.loop_delay_s;
    if (D(i, i) > bound && D(i, i) > 0.0) scale[i] = std::sqrt(bound / D(i, i));
  }
  // S D S: a congruence, so D stays symmetric positive semi-definite (passive).
  for (Eigen::Index i = 0; i < D.rows(); ++i)
    for (Eigen::Index j = 0; j < D.cols(); ++j) D(i, j) *= scale[i] * scale[j];
}

bool computeKinematics(const ControllerModel& m, model::TickDynamicsSolver& solver, const RobotState& s,
                       Kinematics& k) {
  if (!solver.compute(s.q_rad, s.qdot_rad_s, k.rigid) || !k.square.compute(k.rigid.J)) return false;
  k.X_BasePanel = k.rigid.X_BaseTip;
  k.J = k.rigid.J;
  k.g_Nm = k.rigid.gravity_Nm;
  k.V_BasePanel.noalias() = k.J * s.qdot_rad_s;
  // (J J^T + lambda^2 I)^-1 = U diag(1 / (sigma^2 + lambda^2)) U^T from the eigen-decomposition
  // the estimators use too; jt_pinv^T = (J J^T + lambda^2 I)^-1 J, i.e. (J^+)^T.
  const Matrix6d& U = k.square.eigen.eigenvectors();
  Vector6d inverse;
  for (int i = 0; i < 6; ++i)
    inverse[i] = 1.0 / (std::max(k.square.eigen.eigenvalues()[i], 0.0) + m.config.pinv_damping_squared);
  Matrix6d JJt_damped_inverse;
  JJt_damped_inverse.noalias() = U * inverse.asDiagonal() * U.transpose();
  k.jt_pinv.noalias() = k.J.transpose() * JJt_damped_inverse;  // symmetric: (A^-1 J)^T = J^T A^-1
  return true;
}

double estimateWrench(MomentumObserver& observer, StaticWrenchEstimator& static_estimator, const Kinematics& k,
                      const RobotState& s, double dt_s, ControllerStatus& status) {
  const WrenchEstimate& w = observer.update(k.rigid, k.square, s.qdot_rad_s, s.tau_measured_Nm, dt_s);
  status.wrench = w;
  status.wrench_static = static_estimator.update(k.J, k.square, k.X_BasePanel, k.g_Nm, s.tau_measured_Nm);
  return w.valid ? w.normal_force_N : 0.0;
}

void holdHere(ControllerData& d) {
  const BoardState& st = d.trajectory.state();
  d.trajectory.reset(st.pos.head<3>(), st.pos[3]);
  d.following = false;
}

void watchTarget(const ControllerConfig& c, double t_s, ControllerData& d) {
  if (!(d.target_active && t_s - d.last_target_s > c.target_timeout_s)) return;
  d.fault = Fault::kTargetStale;
  d.target_active = false;
  if (!d.in_contact) {
    holdHere(d);
    if (d.mode == Mode::kApproach || d.mode == Mode::kUnreachable) d.mode = Mode::kIdle;
  }
}

double contactThreshold(const ControllerConfig& c, Mode mode, double reference_speed_mps) {
  // While the reference moves, the observer's error from the arm's own dynamics (a model a
  // few percent off) can pass the threshold without a hand: a higher one applies then. A
  // door is compliant anyway: a lower threshold lets it start opening sooner, so the hand
  // does not first push a closed door (a breakaway force the door law does not have).
  const bool reference_moving = reference_speed_mps > c.contact_moving_speed_mps;
  return reference_moving ? c.contact_threshold_moving_N
         : mode == Mode::kDoor ? c.door_contact_threshold_N
                                : c.contact_threshold_N;
}

void detectContact(const ControllerModel& m, double t_s, double f_perp_N, double f_onset_N, ControllerData& d) {
  const ControllerConfig& c = m.config;
  // An engaged door's reference is its leaf (stepReference resets the path onto it every tick,
  // at rest): the leaf's speed is the reference's. A released door that its spring swings shut
  // moves the board at up to door_max_closing_speed_mps, and the observer's model error then
  // (the soak: 2 to 3 N at 0.15 m/s) is no hand: without it the door's 2 N threshold re-started
  // the contact a few ticks after each release and the door closed as an impedance, its board
  // free along the leaf's normal (bench_soak seed 4: a SAFE_STOP after the next target came).
  double reference_speed_mps = d.trajectory.state().vel.head<3>().norm();
  if (d.mode == Mode::kDoor && d.door && d.door_engaged)
    reference_speed_mps = std::max(reference_speed_mps, std::abs(d.door->state().speed_mps));
  double threshold_N = contactThreshold(c, d.mode, reference_speed_mps);
  // The onset channel (observer.onset_gain_per_s): a wall's board at rest only (where the
  // low threshold applies: the dynamic model's error while the reference moves is larger in
  // the faster channel too), confirmed by the main estimate above contact_onset_confirm_N.
  // And the board itself at rest: an elastic board still settling onto a stopped reference
  // carries the same model error (contact_onset_board_speed_mps). Its speed low-passed over
  // contact_onset_board_speed_filter_s: the palm's impact moves the board within a tick or two
  // (the raw speed gated the true onsets too: detection 4 -> 7 ms), the settling lasts 0.1 to 0.4 s.
  const double alpha = d.dt_s / (c.contact_onset_board_speed_filter_s + d.dt_s);
  d.board_speed_filtered_mps += alpha * (d.kin.V_BasePanel.head<3>().norm() - d.board_speed_filtered_mps);
  const bool board_settled =
      !(c.contact_onset_board_speed_mps > 0.0) || !(d.board_speed_filtered_mps > c.contact_onset_board_speed_mps);
  // A door engages only with the board at its leaf (door_engage_distance_m).
  const bool at_leaf = d.mode == Mode::kDoor && d.door &&
                       (d.kin.X_BasePanel.translation() - d.door->X_BasePanel().translation()).norm() <=
                           c.door_engage_distance_m;
  // The door's lower threshold (door_contact_threshold_N) is for a hand on the door: the board
  // at the leaf and settled there (the onset gate's speed, as the wall's onset channel). A board
  // still on its way to the door or settling onto it carries the dynamic model's error like a
  // wall's board: the wall's thresholds apply (the moving one while it settles). In the gym walk
  // the door's 2 N fired on a board still settling 0.10 m short of the leaf with the hand 0.24 to
  // 0.34 m away: the board stopped there as a wall's and the push met it at 112.9 N.
  if (d.mode == Mode::kDoor && !d.door_engaged && !(at_leaf && board_settled))
    threshold_N = board_settled ? contactThreshold(c, Mode::kApproach, reference_speed_mps) : c.contact_threshold_moving_N;
  const bool onset_watched = c.observer.onset_gain_per_s > 0.0 && d.mode == Mode::kApproach &&
                             !(reference_speed_mps > c.contact_moving_speed_mps) && board_settled;
  const bool fast_onset =
      onset_watched && f_onset_N > c.contact_onset_threshold_N && f_perp_N > c.contact_onset_confirm_N;
  const bool onset = f_perp_N > threshold_N || fast_onset;
  if (!d.in_contact && onset && (d.mode == Mode::kApproach || d.mode == Mode::kDoor)) {
    d.in_contact = true;
    d.status.contact_time_s = t_s;
    d.below_release_s = 0.0;
    d.release_force_N = f_perp_N;
    // A contact short of the door's leaf (at_leaf above) is met as a wall's, and the board goes
    // on to the door after the release.
    if (d.mode == Mode::kApproach || !at_leaf) {
      // The wall stays where the hand met it; a board still moving slowly stops as fast as its
      // jerk limit allows (freezing the reference at once would jerk the wrist). One met while
      // its reference moves fast (above contact_moving_speed_mps: no hand is met so, the
      // separation monitoring sees to that; an obstacle across its way) stops where it is, as
      // the collision reaction stops it (collision_reaction.hpp): a jerk-limited stop from
      // 0.7 m/s ran on 6 cm into the obstacle under the hold's stiffness (bench_stalled_goal:
      // clamped torques, a joint velocity SAFE_STOP).
      if (d.trajectory.arrived()) {
        holdHere(d);
      } else if (reference_speed_mps * d.time_scale > c.contact_moving_speed_mps) {  // as it runs (time scale)
        holdAtBoard(d);
      } else {
        // The stop brakes from the reference as it runs: a path held back by the time scale
        // (the separation monitoring near the hand) is first re-planned from its slowed state.
        // Braked from the path's own speed, the stop's end lay up to 90 mm on, and once the
        // contact lifted the hand's hold the reference ran there at full speed (bench_quick_users
        // seed 14, user 3: 0.5 m/s in HOLD, and the board met the retracting palm at 0.22 m/s).
        if (d.time_scale < 1.0) {
          d.trajectory.retime(d.time_scale);
          d.time_scale = 1.0;
        }
        d.trajectory.stop();
        d.following = false;
      }
      if (d.mode == Mode::kApproach) d.mode = Mode::kHold;
    } else {
      d.door_engaged = true;
    }
  } else if (d.in_contact) {
    // The time below the threshold counts the ticks below it; only a push (the force
    // low-passed over release_filter_s above the threshold) restarts it. A tick's noise above
    // it is not a push: restarting on it, the simulated rig's observer noise at rest (0.7-0.8 N
    // a tick) passed 1.5 N every 30-60 ticks and a released hand was held for 35 s.
    d.release_force_N += std::min(1.0, d.dt_s / c.release_filter_s) * (f_perp_N - d.release_force_N);
    if (f_perp_N < c.release_threshold_N)
      d.below_release_s += d.dt_s;
    else if (d.release_force_N >= c.release_threshold_N)
      d.below_release_s = 0.0;
    // 1e-9 s: a sum of measured periods (differences of float64 stamps) lands a rounding
    // error short of the release time it reaches in whole periods.
    if (d.below_release_s >= c.release_time_s - 1e-9) {
      d.in_contact = false;
      d.yield_m = 0.0;
      if (d.mode == Mode::kHold) d.mode = d.target_active && d.status.reachable ? Mode::kApproach : Mode::kIdle;
      if ((d.mode == Mode::kApproach || (d.mode == Mode::kDoor && !d.door_engaged)) && d.target_active) {
        d.following = true;
        d.trajectory.setGoal(d.target.p_BaseContact_m, d.target_sample_yaw_rad);
      }
    }
  }
}

double referenceTimeScale(const ControllerConfig& c, const Eigen::VectorXd& velocity_limit_rad_s,
                          const Eigen::VectorXd& qdot_ref_rad_s) {
  double ratio = 0.0;
  for (int i = 0; i < qdot_ref_rad_s.size(); ++i)
    ratio = std::max(ratio, std::abs(qdot_ref_rad_s[i]) / (c.reference_joint_speed_fraction * velocity_limit_rad_s[i]));
  return ratio > 1.0 ? 1.0 / ratio : 1.0;
}

double stepTimeScale(const ControllerConfig& c, double previous_scale, double allowed_scale, BoardTrajectory& trajectory) {
  if (allowed_scale <= previous_scale) return std::max(0.0, allowed_scale);  // slower at once
  // A rise is taken only through a re-plan from the state the slowed reference has
  // (BoardTrajectory::retime): raising the scale itself would step the reference's speed (from
  // 0.03 to 0.6 m/s within 0.2 s in the soak, once a palm let go: the elastic arm followed at
  // 0.63 m/s into a joint speed SAFE_STOP). Rises under reference_rise_ratio are not taken
  // (the path stays slower than it may: safe), so a limit that wavers does not re-plan every tick.
  if (previous_scale >= 1.0 || allowed_scale < std::min(1.0, c.reference_rise_ratio * previous_scale))
    return previous_scale;
  trajectory.retime(previous_scale);
  return 1.0;
}

double doorForceCorrection(const ControllerConfig& c, double f_perp_N, double f_law_N, double authority,
                           ControllerData& d) {
  // An invalid estimate (f_perp 0) says nothing of the hand: the loop keeps its correction.
  if (!d.status.wrench.valid || !std::isfinite(f_perp_N) || !std::isfinite(f_law_N) || !std::isfinite(authority))
    return d.door_force_correction_N;
  const double limit_N = c.door_force_limit_N * std::clamp(authority, 0.0, 1.0);
  // The hand pushes this much more than the law, through the loop's low-pass. A hand letting
  // go (the push under release_threshold_N) is not a door the arm holds back: there the error
  // counts as 0 and the correction decays, instead of the board pushing after the hand (the
  // law plus the limit) until the release is confirmed.
  const double raw_error_N = f_perp_N < c.release_threshold_N ? 0.0 : f_perp_N - f_law_N;
  const double alpha = c.door_force_filter_s > 0.0 ? std::min(1.0, d.dt_s / c.door_force_filter_s) : 1.0;
  d.door_force_error_N += alpha * (raw_error_N - d.door_force_error_N);
  d.door_force_correction_N = std::clamp(c.door_force_gain * d.door_force_error_N, -limit_N, limit_N);
  return d.door_force_correction_N;
}

void addDoorFrictionCompensation(const ControllerConfig& c, ControllerData& d) {
  if (d.door_free_axis.squaredNorm() == 0.0) return;
  const Eigen::Index n = d.tau.size();
  if (c.door_friction_coulomb_Nm.size() != n || d.qdot_damped_rad_s.size() != n || !(c.door_friction_speed_rad_s > 0.0))
    return;
  // Only under a push: from release_threshold_N (nothing) to door_contact_threshold_N (all).
  // A palm that taps the door and bounces off would otherwise send the board on, the arm's
  // friction no longer stopping it (on the bench the board ran 15 mm/s away from the palm
  // for 0.1 s after its arrival).
  const double f_N = d.status.wrench.valid ? d.f_perp_N : 0.0;
  const double span_N = c.door_contact_threshold_N - c.release_threshold_N;
  const double weight = span_N > 0.0 ? std::clamp((f_N - c.release_threshold_N) / span_N, 0.0, 1.0)
                                     : (f_N >= c.door_contact_threshold_N ? 1.0 : 0.0);
  if (!(weight > 0.0)) return;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = d.qdot_damped_rad_s[i];
    d.tau[i] += weight * c.door_friction_coulomb_Nm[i] * std::clamp(v / c.door_friction_speed_rad_s, -1.0, 1.0);
  }
}

void stepReference(const ControllerModel& m, double f_perp_N, ControllerData& d) {
  const ControllerConfig& c = m.config;
  const bool door_moves = d.mode == Mode::kDoor && d.door && d.door_engaged;
  d.door_F.setZero();
  d.door_free_axis.setZero();
  const bool door_force_loop = door_moves && c.door_impedance != 0 && d.in_contact;
  if (!door_force_loop) {
    d.door_force_correction_N = 0.0;
    d.door_force_error_N = 0.0;
  }
  if (door_moves) {
    DoorModel& door = *d.door;
    if (c.door_impedance != 0 && d.in_contact) {
      // The hand is on the door: the leaf is where the board is (its motor-side twist, which
      // the joint damping sees too, so that the damping does not resist the swing), and the
      // door law pushes back.
      Vector6d V_motor;
      V_motor.noalias() = d.kin.J * d.qdot_damped_rad_s;
      const Eigen::Vector3d& p = d.kin.X_BasePanel.translation();
      door.follow(d.dt_s, door.angleThrough(p), door.rateThrough(p, V_motor.head<3>()));
      // The loop's authority grows as the door leaves its frame (door_impact_damping_time_s):
      // a palm's arrival is a knock of 10 to 15 N against the arm's inertia, and a loop taking
      // that off the law would throw the board away from the palm (on the bench it ran 23 mm/s
      // ahead of it for 0.1 s).
      const double authority = 1.0 - std::exp(-door.state().open_time_s / c.door_impact_damping_time_s);
      double force_N = door.lawForce_N() - doorForceCorrection(c, f_perp_N, door.lawForce_N(), authority, d);
      // The door closer: closing faster than door_max_closing_speed_mps meets the hold's damping.
      const double closing_excess_mps = -door.state().speed_mps - c.door_max_closing_speed_mps;
      if (closing_excess_mps > 0.0)
        force_N -= 2.0 * c.damping_ratio * std::sqrt(c.hold_stiffness_N_per_m * c.effective_mass_kg) * closing_excess_mps;
      // The door's frame: a board that the spring has swung past the closed leaf (toward the user)
      // meets the hold's stiffness there, as a wall's board does. Free along the normal, the
      // board closing at the closer's speed after the hand had gone ran 9 mm past the frame
      // (bench_soak seed 4), the door clamped at 0 deg and its law giving nothing back.
      const Eigen::Isometry3d X_closed = door.X_BasePanelAt(0.0);
      const double past_frame_m = (p - X_closed.translation()).dot(X_closed.linear().col(2));
      if (past_frame_m > 0.0) force_N -= c.hold_stiffness_N_per_m * past_frame_m;
      // Along the leaf's normal at this angle, toward the user: it closes the door.
      const double yaw = door.yawAt(door.state().angle_rad);
      d.door_free_axis = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
      d.door_F.head<3>() = force_N * d.door_free_axis;
    } else {
      door.step(d.dt_s, d.in_contact ? f_perp_N : 0.0);
    }
    const Eigen::Isometry3d X_door = door.X_BasePanel();
    d.trajectory.reset(X_door.translation(), door.yawAt(door.state().angle_rad));
    // The hand has left and the spring has closed the door again: wait for the next push.
    if (!d.in_contact && door.state().angle_rad <= c.door_rest_angle_rad &&
        std::abs(door.state().rate_rad_s) < c.door_rest_rate_rad_s) {
      door.reset();
      d.door_engaged = false;
    }
  } else {
    // The path's Cartesian limits do not bound the joints' speeds (near a singularity or
    // when the wrist turns the board, a joint turns several times faster than the board).
    d.qdot_ref.noalias() = d.kin.jt_pinv * d.trajectory.twist();
    const double allowed = std::min(referenceTimeScale(c, m.robot.limits().velocity_rad_s, d.qdot_ref),
                                    std::min(d.separation_scale, d.lead_scale));  // issue 11's monitors: the hand, a blocked path
    d.time_scale = stepTimeScale(c, d.time_scale, allowed, d.trajectory);
    if (d.time_scale > 0.0) d.trajectory.step(d.dt_s * d.time_scale);
  }
  d.ref.X_BasePanel = d.trajectory.pose();
  d.ref.V = d.trajectory.twist() * d.time_scale;
  d.ref.A = d.trajectory.accel() * (d.time_scale * d.time_scale);
  if (d.mode == Mode::kDoor && d.door && d.door_engaged) {
    // The board moves with the door: its reference velocity is the door leaf's at the
    // contact point (else the damping would resist the swing and the hand would feel it).
    // kDelta_rad: the finite difference's step (numerics, not tuning).
    const DoorModel& door = *d.door;
    const double angle = door.state().angle_rad;
    const double rate = door.state().rate_rad_s;
    constexpr double kDelta_rad = 1e-6;
    const double sense = (door.yawAt(angle + kDelta_rad) - door.yawAt(angle)) / kDelta_rad;
    d.ref.V.head<3>() =
        (door.X_BasePanelAt(angle + kDelta_rad).translation() - d.ref.X_BasePanel.translation()) * (rate / kDelta_rad);
    d.ref.V.tail<3>() = Eigen::Vector3d(0.0, 0.0, sense * rate);
    d.ref.A.setZero();
  }
}

void applyForceLimit(const ControllerConfig& c, double dt_s, bool in_contact, double f_perp_N, double& yield_m,
                     Eigen::Isometry3d& X_BasePanelRef) {
  const Eigen::Vector3d n_Base = X_BasePanelRef.linear().col(2);
  if (!in_contact) return;
  const double excess_N = f_perp_N - c.force_limit_N;
  const double k_lin = c.hold_stiffness_N_per_m;
  if (excess_N > 0.0) yield_m += c.yield_rate_per_s * dt_s * excess_N / k_lin;
  else yield_m = std::max(0.0, yield_m + c.yield_rate_per_s * dt_s * excess_N / k_lin);
  X_BasePanelRef.translation() -= yield_m * n_Base;
}

ImpedanceGains impedanceGains(const ControllerConfig& c, bool stiff) {
  const double k_lin = stiff ? c.hold_stiffness_N_per_m : c.approach_stiffness_N_per_m;
  const double k_rot = stiff ? c.hold_rot_stiffness_Nm_per_rad : c.approach_rot_stiffness_Nm_per_rad;
  const double d_lin = 2.0 * c.damping_ratio * std::sqrt(k_lin * c.effective_mass_kg);
  const double d_rot = 2.0 * c.damping_ratio * std::sqrt(k_rot * c.effective_inertia_kg_m2);
  ImpedanceGains g;
  g.K.diagonal() << k_lin, k_lin, k_lin, k_rot, k_rot, k_rot;
  g.D.diagonal() << d_lin, d_lin, d_lin, d_rot, d_rot, d_rot;
  return g;
}

ImpedanceGains blendedGains(const ControllerConfig& c, double blend) {
  const double k_lin = c.approach_stiffness_N_per_m + blend * (c.hold_stiffness_N_per_m - c.approach_stiffness_N_per_m);
  const double k_rot = c.approach_rot_stiffness_Nm_per_rad +
                       blend * (c.hold_rot_stiffness_Nm_per_rad - c.approach_rot_stiffness_Nm_per_rad);
  const double d_lin = 2.0 * c.damping_ratio * std::sqrt(k_lin * c.effective_mass_kg);
  const double d_rot = 2.0 * c.damping_ratio * std::sqrt(k_rot * c.effective_inertia_kg_m2);
  ImpedanceGains g;
  g.K.diagonal() << k_lin, k_lin, k_lin, k_rot, k_rot, k_rot;
  g.D.diagonal() << d_lin, d_lin, d_lin, d_rot, d_rot, d_rot;
  return g;
}

double stepGainBlend(const ControllerConfig& c, double dt_s, bool stiff, double blend) {
  const double target = stiff ? 1.0 : 0.0;
  if (!(c.gain_transition_s > 0.0)) return target;
  const double step = dt_s / c.gain_transition_s;
  return target > blend ? std::min(target, blend + step) : std::max(target, blend - step);
}

Vector6d poseError(const Eigen::Isometry3d& X_ref, const Eigen::Isometry3d& X) {
  Vector6d e;
  e.head<3>() = X_ref.translation() - X.translation();
  const Eigen::AngleAxisd rot_error(X_ref.linear() * X.linear().transpose());
  e.tail<3>() = rot_error.angle() * rot_error.axis();
  return e;
}

void integrateColocation(const ControllerConfig& c, double dt_s, bool in_contact, const Matrix6d& K,
                         const Vector6d& e, Vector6d& integral_F) {
  // Removes the static error of the gravity model while the board is near its goal and
  // free; frozen in contact (it would fight the hand). Rotation too: joint friction against
  // the rotational stiffness leaves the yaw short.
  if (in_contact || !(e.head<3>().norm() < c.integral_zone_m) || !(c.integral_gain_per_s > 0.0)) return;
  integral_F += c.integral_gain_per_s * dt_s * K.diagonal().cwiseProduct(e);
  const double norm_N = integral_F.head<3>().norm();
  if (norm_N > c.integral_limit_N) integral_F.head<3>() *= c.integral_limit_N / norm_N;
  const double norm_Nm = integral_F.tail<3>().norm();
  if (norm_Nm > c.integral_limit_Nm) integral_F.tail<3>() *= c.integral_limit_Nm / norm_Nm;
}

Vector6d impedanceWrench(const ControllerConfig& c, double stiff_blend, const Eigen::Isometry3d& X, const Vector6d& V,
                         ControllerData& d) {
  // blend 0 / 1 gives impedanceGains' exact values (k + 0 (k' - k), k + 1 (k' - k) = k').
  d.gains = stiff_blend >= 1.0 ? impedanceGains(c, true) : stiff_blend <= 0.0 ? impedanceGains(c, false)
                                                                                : blendedGains(c, stiff_blend);
  if (d.door_free_axis.squaredNorm() > 0.0) {
    // An impedance-rendered door: free along the leaf's normal (the door law's force acts
    // there), stiff and damped across it. The gains are diagonal with equal linear terms.
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d.door_free_axis * d.door_free_axis.transpose();
    d.gains.K.topLeftCorner<3, 3>() = d.gains.K(0, 0) * P;
  }
  const Vector6d e = poseError(d.ref.X_BasePanel, X);
  // Frozen in a collision too (it would push on what the board met).
  integrateColocation(c, d.dt_s, d.in_contact || d.collision.active, d.gains.K, e, d.integral_F);
  // D (V_ref - V) is applied in joint space (jointTorques), where the loop delay bounds it:
  // there, not here, so that its V_ref part is bounded with its V part (a door's leaf too).
  (void)V;
  const bool door_free = d.door_free_axis.squaredNorm() > 0.0;
  Vector6d F = d.gains.K * e + d.integral_F + d.door_F;
  if (door_free) {
    // The co-location integral stood against K e along the leaf's normal, which the free
    // axis no longer has: there it would push the hand (3 to 5 N on the elastic rig).
    F.head<3>() -= d.door_free_axis * d.door_free_axis.dot(d.integral_F.head<3>());
  }
  F.head<3>() += c.effective_mass_kg * d.ref.A.head<3>();
  F.tail<3>() += c.effective_inertia_kg_m2 * d.ref.A.tail<3>();
  return F;
}

void jointTorques(const ControllerModel& m, const RobotState& s, const Vector6d& F, bool damp_all, ControllerData& d) {
  const ControllerConfig& c = m.config;
  d.tau_task.noalias() = d.kin.J.transpose() * F;
  // Nullspace posture: projector I - J^T (J^+)^T.
  d.null_projector.setIdentity();
  d.null_projector.noalias() -= d.kin.J.transpose() * d.kin.jt_pinv.transpose();
  d.tau_null.noalias() = c.posture_stiffness_Nm_per_rad * (d.posture - s.q_rad) - c.posture_damping_Nm_s_per_rad * s.qdot_rad_s;
  // Joint damping: in IDLE and APPROACH its nullspace part only (it would drag the board
  // off its path); in contact, HOLD and DOOR on every joint (it damps the hand's impact; a
  // door's first tap comes before the door is engaged, and without it the tap's knock-back
  // reached 0.76 N against the door law on the bench, 0.47 N with it).
  if (!damp_all) d.tau_null.noalias() -= c.joint_damping_Nm_s_per_rad * s.qdot_rad_s;
  d.tau.noalias() = d.null_projector * d.tau_null;
  d.tau += d.tau_task + d.kin.g_Nm + d.kin.rigid.coriolis_Nm;
  // The damping in joint space: the Cartesian part J^T D J (D_Cart (V_ref - V) with V = J
  // qdot) and the joint damping, bounded for the loop delay joint by joint.
  d.JtD.noalias() = d.kin.J.transpose() * d.gains.D;  // workspaces: no temporaries
  d.D_joint.noalias() = d.JtD * d.kin.J;
  if (damp_all) d.D_joint.diagonal().array() += c.joint_damping_Nm_s_per_rad;
  boundDelayedDamping(c, d.kin.rigid.M_kg_m2, d.D_joint, d.damping_scale);
  // The damping acts on the motion relative to the reference's (an impedance-rendered door:
  // the leaf's, so its measured swing is not damped): D_joint (qdot - J^+ V_ref), the bounded
  // matrix on both parts. A feed-forward D_Cart V_ref beside a bounded -D_joint qdot pushed
  // the board along its path by (J^T D_Cart J - D_joint) qdot: on the elastic rig, where the
  // bound takes most of J1-J3's damping, the board ran 29 mm ahead of its reference at
  // 1.15 m/s (K e = 174 N against D V = 285 N) and overshot the path's end into a false
  // contact, HOLD's gains on a 38 mm error, clamped torques and a joint speed SAFE_STOP.
  d.qdot_leaf_rad_s.noalias() = d.kin.jt_pinv * d.ref.V;
  d.qdot_relative_rad_s = d.qdot_damped_rad_s - d.qdot_leaf_rad_s;
  d.tau.noalias() -= d.D_joint * d.qdot_relative_rad_s;
}

void addJointLimitTorques(const ControllerConfig& c, const model::JointLimits& lim, const RobotState& s,
                          Eigen::VectorXd& tau) {
  // A joint past joint_speed_brake_fraction of its speed limit is braked. In the zone next
  // to a position limit a spring pushes the joint back out, and a damper brakes it while it
  // still moves toward the limit (the spring alone lets a joint that arrives fast, pulled by
  // the Cartesian reference, run past its limit). The damper grows with the depth into the
  // zone (zero at its edge, full at the limit), as the spring does: switched on at once at the
  // edge it stepped a joint's command by joint_limit_damping_Nm_s_per_rad times its speed in
  // one tick (A4 at 0.9 rad/s: 45 N m), which the drives' torque rate limit spread over 4 ms
  // and the momentum observer read as a 24 N push on a free board (a false collision stop at
  // 0.9 m/s, then a false contact in the hard brake: bench_quick_users seed 14 user 8). Ramped
  // over the zone's first third only, the 45 N m in 50 ms still read as an 8 N push on the
  // face (a false contact, HOLD, the same hard brake).
  const double ramp_rad = c.joint_limit_zone_rad;
  for (int i = 0; i < tau.size(); ++i) {
    const double too_fast_rad_s = std::abs(s.qdot_rad_s[i]) - c.joint_speed_brake_fraction * lim.velocity_rad_s[i];
    if (too_fast_rad_s > 0.0) tau[i] -= std::copysign(c.joint_speed_brake_Nm_s_per_rad * too_fast_rad_s, s.qdot_rad_s[i]);
    const double to_lower = s.q_rad[i] - lim.lower_rad[i];
    const double to_upper = lim.upper_rad[i] - s.q_rad[i];
    if (to_lower < c.joint_limit_zone_rad) {
      tau[i] += c.joint_limit_stiffness_Nm_per_rad * (c.joint_limit_zone_rad - to_lower);
      if (s.qdot_rad_s[i] < 0.0)
        tau[i] -= std::min(1.0, (c.joint_limit_zone_rad - to_lower) / ramp_rad) * c.joint_limit_damping_Nm_s_per_rad * s.qdot_rad_s[i];
    }
    if (to_upper < c.joint_limit_zone_rad) {
      tau[i] -= c.joint_limit_stiffness_Nm_per_rad * (c.joint_limit_zone_rad - to_upper);
      if (s.qdot_rad_s[i] > 0.0)
        tau[i] -= std::min(1.0, (c.joint_limit_zone_rad - to_upper) / ramp_rad) * c.joint_limit_damping_Nm_s_per_rad * s.qdot_rad_s[i];
    }
  }
}

bool clampTorque(const Eigen::VectorXd& tau_limit, Eigen::VectorXd& tau) {
  bool clamped = false;
  for (int i = 0; i < tau.size(); ++i) {
    if (tau[i] > tau_limit[i]) {
      tau[i] = tau_limit[i];
      clamped = true;
    }
    if (tau[i] < -tau_limit[i]) {
      tau[i] = -tau_limit[i];
      clamped = true;
    }
  }
  return clamped;
}

void commandTorque(const ControllerModel& m, ControllerData& d) {
  const ControllerConfig& c = m.config;
  const bool compensated = c.robot_compensates_gravity != 0;
  if (c.dry_run != 0) {
    if (compensated) {
      d.command.setZero();
    } else {
      d.command = d.gravity_good;
      clampTorque(m.tau_limit_Nm, d.command);
    }
    return;
  }
  d.command = d.tau;
  if (compensated) d.command -= d.gravity_good;
}

bool boardArrived(const ControllerConfig& c, bool was, bool reference_at_goal, Mode mode,
                  const Eigen::Isometry3d& X_ref, const Eigen::Isometry3d& X, const Vector6d& V) {
  return reference_at_goal &&
         (X_ref.translation() - X.translation()).norm() < (was ? c.arrived_position_leave_m : c.arrived_position_m) &&
         Eigen::AngleAxisd(X_ref.linear() * X.linear().transpose()).angle() <
             (was ? c.arrived_angle_leave_rad : c.arrived_angle_rad) &&
         V.head<3>().norm() < (was ? c.arrived_speed_leave_mps : c.arrived_speed_mps) &&
         (mode == Mode::kApproach || mode == Mode::kHold || mode == Mode::kDoor);
}

void fillStatus(const ControllerConfig& c, const Eigen::Isometry3d& X_BasePanel, const Vector6d& V, ControllerData& d) {
  ControllerStatus& st = d.status;
  st.mode = d.mode;
  st.fault = d.fault;
  st.in_contact = d.in_contact;
  st.X_BasePanel = X_BasePanel;
  st.X_BasePanelRef = d.ref.X_BasePanel;
  st.V_BasePanel = V;
  st.door_angle_rad = d.door ? d.door->state().angle_rad : 0.0;
  st.door_displacement_m = d.door ? d.door->state().displacement_m : 0.0;
  // A board a collision stopped (its reference at rest where it met something) is not at its goal.
  // Nor is one stopped for the hand (hand_braking.hpp).
  st.board_arrived = !d.collision.active && !d.hand_brake.holding() &&
                     boardArrived(c, st.board_arrived, d.trajectory.arrived(), d.mode, d.ref.X_BasePanel, X_BasePanel, V);
}

}  // namespace hwall::control::stages
