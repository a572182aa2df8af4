// Speed and separation monitoring against the user's hand (the idea of ISO/TS 15066's
// speed and separation monitoring, 5.5.4: the robot keeps a protective separation that
// covers its own stopping and the person's approach). Here the robot need not stop: the
// board may meet the hand, but at most at ssm_contact_speed_mps (issue 11: <= 0.05 m/s).
//
// Geometry: the hand is a capsule (ssm_hand_radius_m grown by ssm_tracking_margin_m) about the
// segment from the measured palm centre ssm_forearm_length_m back toward the user (the
// forearm: a palm that went through the wall before the board came has its arm in front of
// the board's goal; with the ball alone the board slid sideways in front of the palm and the
// retracting hand met its back at 0.5 to 4 m/s), the board the rectangle
// ssm_board_half_width_m x _height_m about the panel origin in its x-y plane. separation_m =
// the capsule's distance to the rectangle (<= 0: contact is possible); u = the unit vector
// from the board's nearest point to the capsule's. The hand's approach speed
// v_h = max(0, -v_hand . u); its position is extrapolated by v_hand times the measurement's
// age.
//
// The limit: a board moving toward the hand at v (its nearest point's speed along u) that
// starts braking after the reaction time T at the deceleration a, down to v_c, covers
// v T + (v^2 - v_c^2) / (2 a) while the hand covers v_h (T + (v - v_c) / a). Both must fit
// in the separation:
//   separation >= v_h (T + (v - v_c) / a) + v T + (v^2 - v_c^2) / (2 a),
// solved for the largest v (allowedApproachSpeed), never below v_c: as the separation
// shrinks the limit falls along a braking curve, so the board is at v_c or slower when the
// hand can first touch it, whatever the timing. A board that arrives first is at rest; one
// whose hand comes first stops short (its speed toward the hand is held at v_c and below).
// The board's reference runs slower in time (its path unchanged) so that its speed toward
// the hand keeps the limit (separationTimeScale); motion away from the hand is free.
// The elastic arm lags its reference (up to 30 mm on the realistic rig) and overshoots a
// slowing one, so the limit is taken at the reference's pose as well as the board's (the
// smaller time scale binds: the board goes where its reference is). Sideways motion is free while
// the hand is far; near it, the tracker's margin makes the direction to the hand uncertain,
// and that share of the sideways speed counts toward the hand (all of it once contact is
// possible).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>

#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"

namespace hwall::control {

struct SeparationLimit {
  bool hand_known = false;
  double separation_m = std::numeric_limits<double>::infinity();
  double hand_approach_mps = 0.0;                             // >= 0
  double speed_limit_mps = std::numeric_limits<double>::infinity();  // toward the hand
  Eigen::Vector3d u_Base = Eigen::Vector3d::Zero();           // board -> hand, unit
  Eigen::Vector3d p_BaseNearest_m = Eigen::Vector3d::Zero();  // the board's nearest point
  Eigen::Vector3d p_BaseHandNearest_m = Eigen::Vector3d::Zero();  // the capsule axis's nearest point
  // sin of how far the direction to the hand may be off u_Base (the tracking margin across the
  // gap; 1 once contact is possible): that share of the board's motion across u counts as
  // motion toward the hand.
  double sin_direction_uncertainty = 0.0;
};

// The largest speed toward the hand from which the board brakes to ssm_contact_speed_mps
// before the hand (approaching at hand_approach_mps) can reach it; at least that speed.
double allowedApproachSpeed(const ControllerConfig& config, double separation_m, double hand_approach_mps) noexcept;

// The limit for the board at X_BasePanel at state time t_s. d_BaseForearm: the unit direction
// from the palm toward the user's body (the forearm's axis; zero: the hand is a ball). An
// untracked hand, or one measured more than ssm_hand_timeout_s ago (or in the future by as
// much), is unknown: no limit.
SeparationLimit separationLimit(const ControllerConfig& config, const UserHand& hand, double t_s,
                                const Eigen::Isometry3d& X_BasePanel,
                                const Eigen::Vector3d& d_BaseForearm = Eigen::Vector3d::Zero()) noexcept;

// The speed toward the hand (along limit.u_Base) of the limit's nearest board point for a
// board at p_BasePanel_m moving with the twist V (linear, angular; base frame).
double speedTowardHand(const SeparationLimit& limit, const Eigen::Matrix<double, 6, 1>& V,
                       const Eigen::Vector3d& p_BasePanel_m) noexcept;

// The reference's time scale in [0, 1] that keeps the speed toward the hand of the board's
// nearest point (reference twist V_ref at a reference panel origin p_BasePanelRef) within the
// limit; 1 when no limit applies or the reference does not move toward the hand. The speed
// toward the hand is the point's speed along u plus sin_direction_uncertainty times its speed
// across u (count_across): a board sliding under a palm that may touch it meets the palm with
// all of it (its tilt and edges turn sideways motion into motion toward the palm).
double separationTimeScale(const SeparationLimit& limit, const Eigen::Matrix<double, 6, 1>& V_ref,
                           const Eigen::Vector3d& p_BasePanelRef_m, bool count_across = true) noexcept;

namespace stages {
struct ControllerData;
// The stage (update(), before stepReference): out of contact and with no door engaged,
// d.separation_scale from the hand, the board (measured) and its reference (else 1), and
// status.separation_m, status.approach_speed_limit_mps (the binding one of board and
// reference). The forearm points along the active target's wall normal (the user stands in
// front of the wall).
void monitorSeparation(const ControllerConfig& config, double t_s, ControllerData& d) noexcept;
}  // namespace stages

}  // namespace hwall::control
