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

SeparationLimit separationLimit(const ControllerConfig& c, const UserHand& hand, double t_s,
                                const Eigen::Isometry3d& X) noexcept {
  SeparationLimit out;
  const double age_s = t_s - hand.t_s;
  if (!hand.tracked || !(std::abs(age_s) <= c.ssm_hand_timeout_s) || !hand.p_BaseHand_m.allFinite() ||
      !hand.v_BaseHand_mps.allFinite())
    return out;
  out.hand_known = true;
  const Eigen::Vector3d p_hand = hand.p_BaseHand_m + hand.v_BaseHand_mps * std::max(0.0, age_s);
  // The palm in the panel frame, and the rectangle's nearest point to it.
  const Eigen::Vector3d p_Panel = X.inverse() * p_hand;
  const Eigen::Vector3d nearest_Panel(std::clamp(p_Panel.x(), -c.ssm_board_half_width_m, c.ssm_board_half_width_m),
                                      std::clamp(p_Panel.y(), -c.ssm_board_half_height_m, c.ssm_board_half_height_m),
                                      0.0);
  out.p_BaseNearest_m = X * nearest_Panel;
  const Eigen::Vector3d r = p_hand - out.p_BaseNearest_m;
  const double distance_m = r.norm();
  // A palm in the board's plane and inside its outline: along the board's normal.
  out.u_Base = distance_m > 1e-9 ? Eigen::Vector3d(r / distance_m) : Eigen::Vector3d(X.linear().col(2));
  out.separation_m = distance_m - c.ssm_hand_radius_m - c.ssm_tracking_margin_m;
  out.hand_approach_mps = std::max(0.0, -hand.v_BaseHand_mps.dot(out.u_Base));
  out.speed_limit_mps = allowedApproachSpeed(c, out.separation_m, out.hand_approach_mps);
  return out;
}

double separationTimeScale(const SeparationLimit& limit, const Eigen::Matrix<double, 6, 1>& V_ref,
                           const Eigen::Vector3d& p_BasePanelRef_m) noexcept {
  if (!limit.hand_known) return 1.0;
  const Eigen::Vector3d v_point = V_ref.head<3>() + V_ref.tail<3>().cross(limit.p_BaseNearest_m - p_BasePanelRef_m);
  const double toward_mps = v_point.dot(limit.u_Base);
  return toward_mps > limit.speed_limit_mps ? limit.speed_limit_mps / toward_mps : 1.0;
}

namespace stages {

void monitorSeparation(const ControllerConfig& c, double t_s, ControllerData& d) noexcept {
  d.separation = separationLimit(c, d.hand, t_s, d.kin.X_BasePanel);
  d.status.separation_m = d.separation.separation_m;
  d.status.approach_speed_limit_mps = d.separation.speed_limit_mps;
  const bool reference_free = !d.in_contact && !(d.mode == Mode::kDoor && d.door_engaged);
  d.separation_scale = reference_free ? separationTimeScale(d.separation, d.trajectory.twist(),
                                                            d.trajectory.state().pos.head<3>())
                                      : 1.0;
}

}  // namespace stages
}  // namespace hwall::control
