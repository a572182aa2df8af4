#include "hwall/control/goal_monitor.hpp"

#include <algorithm>
#include <cmath>

#include "hwall/control/controller_stages.hpp"
#include "hwall/geometry/angles.hpp"

namespace hwall::control {

void monitorGoal(const ControllerConfig& c, double t_s, bool watching, const Eigen::Vector4d& goal,
                 const Eigen::Isometry3d& X, const Eigen::Vector3d& v_mps, GoalMonitor& g, bool held) noexcept {
  const Eigen::Vector3d n_Base = X.linear().col(2);
  const double error_m = (goal.head<3>() - X.translation()).norm();
  const double error_rad = std::abs(geometry::wrapToPi(goal[3] - std::atan2(n_Base.y(), n_Base.x())));
  g.error_m = error_m;
  g.watched = watching;
  const bool new_goal = !((goal - g.goal).cwiseAbs().maxCoeff() <= 1e-9);  // NaN (none yet) counts as new
  const bool at_goal = error_m <= c.arrived_position_leave_m && error_rad <= c.arrived_angle_leave_rad;
  g.at_goal = at_goal;
  if (!watching || new_goal || at_goal) {
    g.goal = goal;
    g.best_error_m = error_m;
    g.best_error_rad = error_rad;
    g.last_progress_t_s = t_s;
    g.stalled = false;
    return;
  }
  // Held (HOLD short of the goal): the reference stands still, so the board does not go to its
  // goal whatever it does inside the hold; a board ringing against what it hit dips closer
  // than before by centimetres, which is no progress.
  if (!held && (error_m < g.best_error_m - c.stall_progress_m || error_rad < g.best_error_rad - c.stall_progress_rad)) {
    g.best_error_m = error_m;
    g.best_error_rad = error_rad;
    g.last_progress_t_s = t_s;
  }
  // The deepest a held board rang counts as reached all the same, so that pressing on again
  // from rest (the path restarted after the hold) is progress only beyond it (the impact went
  // deeper than a press from rest goes: bench_stalled_goal's ideal obstacle_9 was reported
  // 0.602 s after it stopped, its restart 2 mm deeper than the point before the impact).
  if (held) {
    g.best_error_m = std::min(g.best_error_m, error_m);
    g.best_error_rad = std::min(g.best_error_rad, error_rad);
  }
  // Once stalled, only progress (or a new goal, the goal reached, the watch's end) clears it, not
  // speed: a board that presses on again from rest (the path restarted after a collision or a
  // hold) is not going anywhere until it gets closer (the report flickered off for every retry).
  g.stalled = t_s - g.last_progress_t_s >= c.stall_window_s && (held || g.stalled || v_mps.norm() < c.stall_speed_mps);
}

double pathLeadTimeScale(const ControllerConfig& c, const Eigen::Vector3d& p_ref, const Eigen::Vector3d& p) noexcept {
  const double lead_m = (p_ref - p).norm();
  if (!(lead_m > c.path_lead_slow_m)) return 1.0;
  return std::max(0.0, (c.path_lead_stop_m - lead_m) / (c.path_lead_stop_m - c.path_lead_slow_m));
}

namespace stages {

void limitPathLead(const ControllerConfig& c, ControllerData& d) noexcept {
  const bool reference_free = !d.in_contact && !(d.mode == Mode::kDoor && d.door_engaged);
  d.lead_scale = reference_free ? pathLeadTimeScale(c, d.ref.X_BasePanel.translation(), d.kin.X_BasePanel.translation())
                                : 1.0;
}

void watchGoal(const ControllerConfig& c, double t_s, ControllerData& d) noexcept {
  GoalMonitor& g = d.goal;
  // A contact's first tick: did it begin short of the goal the board was watched going to?
  if (d.in_contact && !g.in_contact) g.contact_short = g.watched && !g.at_goal;
  if (!d.in_contact) g.contact_short = false;
  g.in_contact = d.in_contact;
  const bool going = d.mode == Mode::kApproach || (d.mode == Mode::kDoor && !d.door_engaged);
  // Held back on purpose by the speed and separation monitoring: not a stall.
  const bool held_for_hand = d.separation_scale < 1.0 || d.hand_brake.holding();
  const bool free_and_going = going && !d.in_contact && !held_for_hand;
  // Held short of the goal by what it met on its way (HOLD since a contact there): the goal
  // stays the one it was going to (the HOLD's trajectory ends where it stopped).
  const bool held_short = d.in_contact && g.contact_short && d.mode == Mode::kHold;
  // Held by the collision reaction (collision_reaction.hpp): its reference is at rest where the
  // board met something, so, as held short, the goal is the one it was going to.
  const bool held_collision = free_and_going && d.collision.active;
  const bool held = held_short || held_collision;
  const bool watching = (free_and_going || held_short) && d.target_active && d.status.reachable;
  const Eigen::Vector4d goal = held ? g.goal : d.trajectory.goal();
  monitorGoal(c, t_s, watching, goal, d.kin.X_BasePanel, d.kin.V_BasePanel.head<3>(), g, held);
  d.status.goal_error_m = d.goal.error_m;
  d.status.goal_stalled = d.goal.stalled;
  d.status.stalled_since_s = d.goal.stalled ? d.goal.last_progress_t_s : -1.0;
  if (d.goal.stalled &&
      (d.fault == Fault::kNone || d.fault == Fault::kTorqueClamped || d.fault == Fault::kBoardCollision))
    d.fault = Fault::kGoalStalled;
  if (!d.goal.stalled && d.fault == Fault::kGoalStalled) d.fault = Fault::kNone;
}

}  // namespace stages
}  // namespace hwall::control
