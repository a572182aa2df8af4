#include "hwall/control/separation_monitor.hpp"

#include <algorithm>
#include <cmath>

#include "hwall/control/controller_stages.hpp"

namespace hwall::control {

double allowedApproachSpeed(const ControllerConfig& c, double separation_m, double hand_approach_mps) noexcept {
  const double vc = c.ssm_contact_speed_mps;
  const double a = c.ssm_decel_mps2;
  const double T = c.ssm_reaction_time_s;
  const double vh = std::max(0.0, hand_approach_mps);
  // (1 / 2a) v^2 + (T + vh / a) v + (vh T - vh vc / a - vc^2 / 2a - separation) <= 0
  const double B = T + vh / a;
  const double C = vh * T - vh * vc / a - vc * vc / (2.0 * a) - separation_m;
  const double discriminant = B * B - 2.0 * C / a;
  if (!(discriminant > 0.0)) return vc;
  return std::max(vc, a * (-B + std::sqrt(discriminant)));
}

namespace {

// The rectangle's nearest point to p (base frame), given X^-1.
Eigen::Vector3d nearestOnBoard(const ControllerConfig& c, const Eigen::Isometry3d& X, const Eigen::Isometry3d& X_inv,
                               const Eigen::Vector3d& p_Base) noexcept {
  const Eigen::Vector3d p_Panel = X_inv * p_Base;
  const Eigen::Vector3d nearest_Panel(std::clamp(p_Panel.x(), -c.ssm_board_half_width_m, c.ssm_board_half_width_m),
                                      std::clamp(p_Panel.y(), -c.ssm_board_half_height_m, c.ssm_board_half_height_m),
                                      0.0);
  return X * nearest_Panel;
}

}  // namespace

SeparationLimit separationLimit(const ControllerConfig& c, const UserHand& hand, double t_s,
                                const Eigen::Isometry3d& X, const Eigen::Vector3d& d_BaseForearm) noexcept {
  SeparationLimit out;
  const double age_s = t_s - hand.t_s;
  if (!hand.tracked || !(std::abs(age_s) <= c.ssm_hand_timeout_s) || !hand.p_BaseHand_m.allFinite() ||
      !hand.v_BaseHand_mps.allFinite())
    return out;
  out.hand_known = true;
  const Eigen::Vector3d p_hand = hand.p_BaseHand_m + hand.v_BaseHand_mps * std::max(0.0, age_s);
  const Eigen::Isometry3d X_inv = X.inverse();
  // The capsule's axis p_hand + s L d, s in [0, 1]: its distance to the (convex) rectangle is
  // convex in s, so a ternary search finds the nearest axis point (48 halvings of 2/3: 1e-8 of L).
  const double norm_d = d_BaseForearm.allFinite() ? d_BaseForearm.norm() : 0.0;
  const Eigen::Vector3d axis = norm_d > 1e-9 ? Eigen::Vector3d(d_BaseForearm * (c.ssm_forearm_length_m / norm_d))
                                             : Eigen::Vector3d::Zero();
  const auto distanceAt = [&](double s) {
    const Eigen::Vector3d p = p_hand + s * axis;
    return (p - nearestOnBoard(c, X, X_inv, p)).norm();
  };
  double s_best = 0.0;
  if (axis.squaredNorm() > 0.0) {
    double lo = 0.0, hi = 1.0;
    for (int i = 0; i < 48; ++i) {
      const double m1 = lo + (hi - lo) / 3.0, m2 = hi - (hi - lo) / 3.0;
      if (distanceAt(m1) <= distanceAt(m2)) hi = m2;
      else lo = m1;
    }
    s_best = 0.5 * (lo + hi);
    if (distanceAt(0.0) <= distanceAt(s_best)) s_best = 0.0;  // ties (a flat minimum): the palm
  }
  out.p_BaseHandNearest_m = p_hand + s_best * axis;
  out.p_BaseNearest_m = nearestOnBoard(c, X, X_inv, out.p_BaseHandNearest_m);
  const Eigen::Vector3d r = out.p_BaseHandNearest_m - out.p_BaseNearest_m;
  const double distance_m = r.norm();
  // A palm in the board's plane and inside its outline: along the board's normal.
  out.u_Base = distance_m > 1e-9 ? Eigen::Vector3d(r / distance_m) : Eigen::Vector3d(X.linear().col(2));
  out.separation_m = distance_m - c.ssm_hand_radius_m - c.ssm_tracking_margin_m;
  out.hand_approach_mps = std::max(0.0, -hand.v_BaseHand_mps.dot(out.u_Base));
  out.speed_limit_mps = allowedApproachSpeed(c, out.separation_m, out.hand_approach_mps);
  // The hand is somewhere within the tracking margin of where it is measured: seen from the
  // board across the gap (separation + margin) the direction to it is uncertain by up to
  // asin(margin / gap); once contact is possible it can be anywhere around the board's point.
  const double gap_m = out.separation_m + c.ssm_tracking_margin_m;
  out.sin_direction_uncertainty = out.separation_m > 0.0 ? std::min(1.0, c.ssm_tracking_margin_m / gap_m) : 1.0;
  return out;
}

double speedTowardHand(const SeparationLimit& limit, const Eigen::Matrix<double, 6, 1>& V,
                       const Eigen::Vector3d& p_BasePanel_m) noexcept {
  if (!limit.hand_known) return 0.0;
  const Eigen::Vector3d v_point = V.head<3>() + V.tail<3>().cross(limit.p_BaseNearest_m - p_BasePanel_m);
  return v_point.dot(limit.u_Base);
}

double separationTimeScale(const SeparationLimit& limit, const Eigen::Matrix<double, 6, 1>& V_ref,
                           const Eigen::Vector3d& p_BasePanelRef_m, bool count_across) noexcept {
  if (!limit.hand_known) return 1.0;
  const Eigen::Vector3d v_point =
      V_ref.head<3>() + V_ref.tail<3>().cross(limit.p_BaseNearest_m - p_BasePanelRef_m);
  const double along_mps = v_point.dot(limit.u_Base);
  const double across_mps = (v_point - along_mps * limit.u_Base).norm();
  const double toward_mps = along_mps + (count_across ? limit.sin_direction_uncertainty * across_mps : 0.0);
  return toward_mps > limit.speed_limit_mps ? limit.speed_limit_mps / toward_mps : 1.0;
}

namespace stages {

void monitorSeparation(const ControllerConfig& c, double t_s, ControllerData& d) noexcept {
  const bool wall_known = d.target_active && d.target.kind != TargetKind::kNone && std::isfinite(d.target.wall_yaw_rad);
  const Eigen::Vector3d d_forearm = wall_known ? Eigen::Vector3d(std::cos(d.target.wall_yaw_rad),
                                                                 std::sin(d.target.wall_yaw_rad), 0.0)
                                               : Eigen::Vector3d::Zero();
  const SeparationLimit board = separationLimit(c, d.hand, t_s, d.kin.X_BasePanel, d_forearm);
  const Eigen::Isometry3d X_ref = d.trajectory.pose();
  const SeparationLimit reference = separationLimit(c, d.hand, t_s, X_ref, d_forearm);
  const bool reference_binds = reference.speed_limit_mps < board.speed_limit_mps;
  d.separation = reference_binds ? reference : board;
  d.status.separation_m = std::min(board.separation_m, reference.separation_m);
  d.status.approach_speed_limit_mps = d.separation.speed_limit_mps;
  const bool reference_free = !d.in_contact && !(d.mode == Mode::kDoor && d.door_engaged);
  if (!reference_free) {
    d.separation_scale = 1.0;
    return;
  }
  const auto& V = d.trajectory.twist();
  const Eigen::Vector3d p_ref = d.trajectory.state().pos.head<3>();
  // Toward the hand: at once (the braking curve plans the deceleration). With the sideways
  // share: no faster than ssm_decel_mps2 slows the reference's point (the share grows as
  // 1 / gap, and a slide braked within a few ticks showed the contact detector a false contact).
  const double s_along = std::min(separationTimeScale(board, V, p_ref, false), separationTimeScale(reference, V, p_ref, false));
  const double s_total = std::min(separationTimeScale(board, V, p_ref, true), separationTimeScale(reference, V, p_ref, true));
  const double point_speed_mps =
      V.head<3>().norm() + V.tail<3>().norm() * (d.separation.p_BaseNearest_m - p_ref).norm();
  const double floor = point_speed_mps > 1e-9 ? d.separation_scale - c.ssm_decel_mps2 * d.dt_s / point_speed_mps : 0.0;
  d.separation_scale = std::clamp(std::min(s_along, std::max(s_total, floor)), 0.0, 1.0);
}

}  // namespace stages
}  // namespace hwall::control
