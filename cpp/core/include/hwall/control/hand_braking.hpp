// Hand-aware braking (issue 13, part 3): the controller's decisions on the user's tracked hand
// beside the speed and separation monitoring (separation_monitor.hpp), which only slows the
// board's motion toward the hand.
//
// Hand first. In APPROACH to a static wall, out of contact and of a collision, with the board's
// reference still travelling: the hand's arrival at the target wall's plane (the goal pose's
// x-y plane) at its constant velocity, t_hand = d / v_n (d the palm's height above the plane on
// the user's side, v_n its speed toward it, at least hand_first_min_speed_mps; its crossing point
// within the board's rectangle at the goal grown by the hand's ball, ssm_hand_radius_m +
// ssm_tracking_margin_m), against the reference's remaining time to the goal t_board
// (BoardTrajectory::remainingTime_s: the plan's, a lower bound, the time scales only slow it).
// t_hand + hand_first_margin_s < t_board: the hand will be there first, and a board arriving
// later meets it from the side or under it. The board stops (BoardTrajectory::stop: the
// jerk-limited stop) and status.hand_first_brake is set; target messages do not re-aim it
// (applyTarget) until the hand no longer comes: not approaching the plane at
// hand_first_min_speed_mps (it stopped on the virtual wall, went back or is past the plane).
// Then the board goes on to its goal (the separation monitoring keeps it slow near the hand).
// The decision is taken on a fresh tracked hand only (tracked, measured within
// ssm_hand_timeout_s); the palm is extrapolated by its age like the separation monitoring's.
//
// Lost hand. A hand that was tracked while the separation monitoring was slowing the board
// (its speed limit below the board's top speed, motion.speed_mps) and is then lost (confidence
// 0: tracked = false, or older than ssm_hand_timeout_s) before the board's reference has arrived
// is the case decision 80 of
// docs/architecture.md names: a hand extrapolated through an occlusion must not move the
// board, and neither may its absence (no limit). The board stops where it is (the same stop),
// status.hand_lost_hold is set, and it holds until the hand is tracked again or
// hand_lost_hold_s has passed (a hand hidden that long has been taken away: the tracker's
// track timeout is far shorter). No hand-first decision is taken meanwhile. A hand lost far
// from the board, or never seen, changes nothing (no limit, as before).
//
// In contact, in a collision, in DOOR, IDLE, UNREACHABLE or SAFE_STOP neither applies (the
// contact, collision and door logic own the board) and both flags clear.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>

#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"

namespace hwall::control {

// The braking's state (in ControllerData).
struct HandBraking {
  bool hand_first = false;      // stopped for a hand that comes first
  bool lost_hold = false;       // stopped for a hand lost near the board
  double lost_since_s = 0.0;    // state time the hold began
  bool last_known_near = false; // the last fresh hand had the separation monitoring slowing the board
  bool holding() const noexcept { return hand_first || lost_hold; }
};

// Whether the hand is fresh: tracked, finite, measured within ssm_hand_timeout_s of t_s.
bool handFresh(const ControllerConfig& config, const UserHand& hand, double t_s) noexcept;

// The time (s from t_s) a fresh hand reaches the plane of the board at X_BaseGoal (its x-y plane,
// z toward the user) at constant velocity, within the board's rectangle there grown by the
// hand's ball; +inf when it does not (not fresh, not on the user's side, slower than
// hand_first_min_speed_mps toward the plane, or crossing outside).
double handArrivalTime_s(const ControllerConfig& config, const UserHand& hand, double t_s,
                         const Eigen::Isometry3d& X_BaseGoal) noexcept;

namespace stages {
struct ControllerData;
// The stage (update(), after monitorSeparation, before stepReference): the decisions above on
// d.hand, d.separation (this tick's), d.trajectory and d.target; stops or resumes the
// trajectory and sets status.hand_first_brake / status.hand_lost_hold.
void brakeForHand(const ControllerConfig& config, double t_s, ControllerData& d) noexcept;
}  // namespace stages

}  // namespace hwall::control
