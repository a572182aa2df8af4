// A board that cannot reach its goal: blocked on its way (an obstacle, a person), held back
// by the arm (a joint limit, a torque limit) or sent where the map promised more than the arm
// gives. Watched while the board should be going to its goal (APPROACH, a door not yet
// engaged; target active and reachable; out of contact; not held back on purpose by the
// speed and separation monitoring): the board is stalled when it is farther from its goal
// than the arrived_*_leave bounds, slower than stall_speed_mps, and neither its distance
// (stall_progress_m) nor its angle (stall_progress_rad) to the goal has shrunk for
// stall_window_s; once stalled it stays so until it progresses (speed alone does not clear
// it). The goal is the reference path's end (the contact point and the sample's
// yaw), not the moving reference: a board that follows its path is progressing.
// A contact that begins while the board is watched and short of its goal (the observer
// sees the obstacle's push on the board's face as a hand: HOLD) does not end the watch: the
// board held there is as blocked as one pushing sideways, and the stall is reported the
// same (watchGoal). A contact at the goal (the wall the user touches) or while the speed and
// separation monitoring held the board back for the hand is the touch itself: not watched.
// Reported in the status (goal_stalled, goal_error_m, stalled_since_s: the time of the last
// progress) and, while the fault slot is free, as Fault::kGoalStalled. The reference does
// not run on without the board (pathLeadTimeScale): a blocked path pauses, and the stall is
// then seen like one at the goal. The controller keeps
// doing what it did: the report is for the VR side (show the wall elsewhere) and the operator.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>

#include "hwall/control/controller_config.hpp"

namespace hwall::control {

struct GoalMonitor {
  Eigen::Vector4d goal = Eigen::Vector4d::Constant(std::numeric_limits<double>::quiet_NaN());  // x, y, z, yaw
  double best_error_m = std::numeric_limits<double>::infinity();
  double best_error_rad = std::numeric_limits<double>::infinity();
  double last_progress_t_s = 0.0;
  double error_m = 0.0;  // now
  bool at_goal = false;   // within the arrived_*_leave bounds, at the last monitorGoal
  bool stalled = false;
  // The watch before a contact (watchGoal): whether the last tick was watched, and whether the
  // contact in progress began while the board was watched and short of its goal (an
  // obstacle on its way, or a hand meeting it early: the board is held short either way).
  bool watched = false;
  bool in_contact = false;
  bool contact_short = false;
};

// One tick. watching: the board should be going to `goal` (x, y, z, yaw of the panel).
// X, v: the measured panel pose and linear velocity. held: the board is held where it met
// something (HOLD short of the goal, its reference standing still): neither the speed
// condition nor progress counts then (a board that hit an obstacle at 0.5 m/s rings against it
// for a second, at up to 0.4 m/s and dipping centimetres closer), so it is stalled
// stall_window_s after its last progress before the hold.
void monitorGoal(const ControllerConfig& config, double t_s, bool watching, const Eigen::Vector4d& goal,
                 const Eigen::Isometry3d& X_BasePanel, const Eigen::Vector3d& v_BasePanel_mps,
                 GoalMonitor& monitor, bool held = false) noexcept;

// The reference's time scale that keeps it from running away from a board that cannot
// follow: 1 while the board is within path_lead_slow_m of its reference, falling linearly to
// 0 at path_lead_stop_m. A blocked board then meets at most the approach stiffness times
// path_lead_stop_m (plus the co-location integral), not a force that grows with the lead
// until the torques clamp and the arm whips round the obstacle.
double pathLeadTimeScale(const ControllerConfig& config, const Eigen::Vector3d& p_BasePanelRef_m,
                         const Eigen::Vector3d& p_BasePanel_m) noexcept;

namespace stages {
struct ControllerData;
// The stage (update(), before stepReference): d.lead_scale from the reference and the board
// (out of contact and with no door engaged; else 1).
void limitPathLead(const ControllerConfig& config, ControllerData& d) noexcept;
// The stage (update(), after the torques): monitorGoal on the controller's state, then
// status.goal_stalled / goal_error_m / stalled_since_s and Fault::kGoalStalled (set while the
// fault slot holds nothing or kTorqueClamped, cleared when the board moves on).
void watchGoal(const ControllerConfig& config, double t_s, ControllerData& d) noexcept;
}  // namespace stages

}  // namespace hwall::control
