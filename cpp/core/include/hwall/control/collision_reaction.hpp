// Collision reaction: the board met something that is not a hand on its face. The contact
// logic (detectContact) sees only f_perp, the push along -n; an obstacle across the board's
// way (a person's arm, a box, the cart), a hand on its edge or a user pulling it from behind
// push or pull it in any other direction, and before this stage the path ran on into them
// (bench_stalled_goal: every obstacle met off the board's normal ended in a joint velocity
// SAFE_STOP; the soak's palm pulling a board from behind drove the torques to their clamps).
//
// Watched out of contact, in every mode but HOLD, an engaged door and SAFE_STOP: a collision is the
// momentum observer's whole force on the board (WrenchEstimate::F_Base, any direction) above
// collision_threshold_N (collision_threshold_moving_N while the reference moves faster than
// contact_moving_speed_mps: the observer then carries the dynamic model's error). A push on
// the board's face passes the contact thresholds first (they are lower) and is a contact.
//
// The reaction: the board stops where it is. Its reference is set at rest at the measured
// board pose (not a jerk-limited stop of the reference: from 0.8 m/s that runs on 6 cm and
// more, into what the board hit), so the approach spring stops pushing and the damping
// brakes what momentum is left; the co-location integral is frozen (as in contact) and the
// joint damping acts on every joint. While the collision lasts the board is compliant: where
// it is pushed or pulled farther than collision_yield_N of the approach spring (and
// collision_yield_Nm of the rotational one) from its reference, the reference follows it, so
// whatever holds the board meets at most that (plus the damping), and a board let go springs
// back by at most that much. Once the force has stayed below collision_release_N for
// collision_resume_s the collision is over: a board that was going to a goal goes on along a
// path planned from rest (jerk-limited), which meets a still-present obstacle slowly and
// stops again. A new target (another id or kind) ends the collision at once.
//
// Reported in the status (collision: the reaction holds the board; collision_force_N: the
// force that started it) and, while the fault slot is free, as Fault::kBoardCollision; the
// stalled goal (goal_monitor.hpp) watches a board held by a collision as it watches one held
// short in HOLD (no progress counts, no speed condition): status.goal_stalled within
// stall_window_s of the board's last progress.
#pragma once

#include <Eigen/Core>

#include "hwall/control/controller_config.hpp"

namespace hwall::control {

struct CollisionState {
  bool active = false;
  double since_s = 0.0;       // the onset's state time
  double quiet_s = 0.0;       // how long the force has been below collision_release_N
  double onset_force_N = 0.0; // |f| at the onset
};

// The threshold of |f| that is a collision: collision_threshold_moving_N while the reference
// moves faster than contact_moving_speed_mps, else collision_threshold_N.
double collisionThreshold(const ControllerConfig& config, double reference_speed_mps) noexcept;

// The reference while a collision holds the board: p_ref and yaw_ref moved toward the measured
// board (p, yaw) so that the approach spring is at most collision_yield_N / _Nm. Returns whether
// it moved.
bool yieldReference(const ControllerConfig& config, const Eigen::Vector3d& p_BasePanel_m, double yaw_rad,
                    Eigen::Vector3d& p_BasePanelRef_m, double& yaw_ref_rad) noexcept;

namespace stages {
struct ControllerData;
// The stage (update(), after detectContact, before monitorSeparation): onset, the compliant
// hold, the end of a collision, and status.collision / collision_force_N and
// Fault::kBoardCollision (set while the fault slot holds nothing or kTorqueClamped, cleared
// at the end).
void reactToCollision(const ControllerConfig& config, double t_s, ControllerData& d) noexcept;
// A collision ends now (a new target, a reset, SAFE_STOP): no path is restarted.
void endCollision(ControllerData& d) noexcept;
// The board stops where it is: its reference at rest at the measured pose (d.kin), not followed.
// The collision's onset, and a contact met while the reference moves fast (detectContact).
void holdAtBoard(ControllerData& d) noexcept;
}  // namespace stages

}  // namespace hwall::control
