#include "hwall/control/hand_braking.hpp"

#include <algorithm>
#include <cmath>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/controller_stages.hpp"

namespace hwall::control {

bool handFresh(const ControllerConfig& c, const UserHand& hand, double t_s) noexcept {
  return hand.tracked && std::abs(t_s - hand.t_s) <= c.ssm_hand_timeout_s && hand.p_BaseHand_m.allFinite() &&
         hand.v_BaseHand_mps.allFinite();
}

double handArrivalTime_s(const ControllerConfig& c, const UserHand& hand, double t_s,
                         const Eigen::Isometry3d& X_BaseGoal) noexcept {
  constexpr double kNever = std::numeric_limits<double>::infinity();
  if (!handFresh(c, hand, t_s)) return kNever;
  const double age_s = std::max(0.0, t_s - hand.t_s);
  const Eigen::Isometry3d X_GoalBase = X_BaseGoal.inverse();
  const Eigen::Vector3d p_Goal = X_GoalBase * (hand.p_BaseHand_m + hand.v_BaseHand_mps * age_s);
  const Eigen::Vector3d v_Goal = X_GoalBase.linear() * hand.v_BaseHand_mps;
  const double toward_mps = -v_Goal.z();
  if (!(p_Goal.z() > 0.0) || !(toward_mps >= c.hand_first_min_speed_mps)) return kNever;
  const double t_hand_s = p_Goal.z() / toward_mps;
  const Eigen::Vector3d crossing = p_Goal + v_Goal * t_hand_s;
  const double grow_m = c.ssm_hand_radius_m + c.ssm_tracking_margin_m;
  if (std::abs(crossing.x()) > c.ssm_board_half_width_m + grow_m ||
      std::abs(crossing.y()) > c.ssm_board_half_height_m + grow_m)
    return kNever;
  return t_hand_s;
}

namespace stages {

namespace {

void resume(ControllerData& d) noexcept {
  if (d.mode == Mode::kApproach && d.target_active && d.status.reachable && d.following)
    d.trajectory.setGoal(d.target.p_BaseContact_m, d.target_sample_yaw_rad);
}

void publish(ControllerData& d) noexcept {
  d.status.hand_first_brake = d.hand_brake.hand_first;
  d.status.hand_lost_hold = d.hand_brake.lost_hold;
}

}  // namespace

void brakeForHand(const ControllerConfig& c, double t_s, ControllerData& d) noexcept {
  HandBraking& b = d.hand_brake;
  const bool fresh = handFresh(c, d.hand, t_s);
  if (fresh) b.last_known_near = d.separation.hand_known && d.separation.speed_limit_mps < c.motion.speed_mps;
  const bool watched = d.mode == Mode::kApproach && !d.in_contact && !d.collision.active && d.target_active &&
                       d.target.kind == TargetKind::kStaticWall && d.status.reachable && d.following;
  if (!watched) {
    // The contact, collision, door or hold logic owns the board now: nothing to resume.
    b.hand_first = false;
    b.lost_hold = false;
    return publish(d);
  }
  if (!fresh) {
    // No decision on a stale hand. Lost while the board was slowed for it: hold.
    b.hand_first = false;
    if (!b.lost_hold && b.last_known_near && c.hand_lost_hold_s > 0.0 && !d.trajectory.arrived()) {
      b.lost_hold = true;
      b.lost_since_s = t_s;
      d.trajectory.stop();
    } else if (b.lost_hold && t_s - b.lost_since_s >= c.hand_lost_hold_s - 1e-9) {
      // Hidden this long: the hand has been taken away.
      b.lost_hold = false;
      b.last_known_near = false;
      resume(d);
    }
    return publish(d);
  }
  const bool was_holding = b.holding();
  b.lost_hold = false;
  const Eigen::Isometry3d X_BaseGoal = boardPose(d.target.p_BaseContact_m, d.target_sample_yaw_rad);
  const double t_hand_s = c.hand_first_brake != 0 ? handArrivalTime_s(c, d.hand, t_s, X_BaseGoal)
                                                   : std::numeric_limits<double>::infinity();
  if (b.hand_first) {
    // Braked: until the hand no longer comes.
    b.hand_first = std::isfinite(t_hand_s);
  } else {
    const double t_board_s = d.trajectory.arrived() ? 0.0 : d.trajectory.remainingTime_s();
    // Just back from a lost-hand hold the trajectory is at rest where it stopped: the board's
    // time is unknown until it is re-aimed, so the hold's own stop decides nothing here.
    b.hand_first = !was_holding && std::isfinite(t_hand_s) && t_hand_s + c.hand_first_margin_s < t_board_s;
    if (b.hand_first) d.trajectory.stop();
  }
  if (was_holding && !b.holding()) resume(d);
  publish(d);
}

}  // namespace stages
}  // namespace hwall::control
