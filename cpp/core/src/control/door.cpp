#include "hwall/control/door.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/geometry/angles.hpp"

namespace hwall::control {

namespace {

// Closer than kDoorMinRadius_m to the hinge, a push of a few newtons turns the door by tens
// of degrees per millimetre: not a door one can render with a board.
// kDoorMaxHingeOffPlane_deg: the leaf contains the hinge axis, so the hinge lies in the closed
// board's plane, up to the redirection: the board shows the wall at the map's sample (the VR
// side keeps it within half the 15 deg sample spacing of the wall, plus its hysteresis), turning
// the plane but not the VR side's hinge. Off the plane by an angle a (seen from the contact),
// the contact starts off along -n turned by a and a push along n does cos(a) of the work: 3.4 %
// less at 15 deg. A hinge farther off is a mistake.
constexpr double kMaxHingeOffPlane_rad = geometry::degToRad(kDoorMaxHingeOffPlane_deg);

// Horizontal offset hinge axis -> contact (the axis is vertical, so heights do not matter).
Eigen::Vector3d hingeToContact(const DoorParams& params) {
  Eigen::Vector3d r_m = params.p_BaseContact_m - params.p_BaseHinge_m;
  r_m.z() = 0.0;
  return r_m;
}

Eigen::Vector3d closedNormal(const DoorParams& params) {
  return {std::cos(params.closed_yaw_rad), std::sin(params.closed_yaw_rad), 0.0};
}

}  // namespace

DoorGeometryCheck checkDoorGeometry(const Eigen::Vector3d& p_BaseHinge_m, const Eigen::Vector3d& p_BaseContact_m,
                                    double closed_yaw_rad, double width_m) noexcept {
  DoorGeometryCheck c;
  if (!p_BaseHinge_m.allFinite() || !p_BaseContact_m.allFinite() || !std::isfinite(closed_yaw_rad) ||
      !std::isfinite(width_m)) {
    c.problem = DoorGeometryProblem::kNotFinite;
    return c;
  }
  Eigen::Vector3d r_m = p_BaseContact_m - p_BaseHinge_m;
  r_m.z() = 0.0;
  c.radius_m = r_m.norm();
  if (c.radius_m > 0.0) {
    const Eigen::Vector3d n(std::cos(closed_yaw_rad), std::sin(closed_yaw_rad), 0.0);
    c.hinge_off_plane_rad = std::asin(std::min(1.0, std::fabs(r_m.dot(n)) / c.radius_m));
  }
  if (width_m > 0.0 && c.radius_m > width_m) {
    c.problem = DoorGeometryProblem::kBeyondWidth;
  } else if (c.radius_m < kDoorMinRadius_m) {
    c.problem = DoorGeometryProblem::kTooNearTheHinge;
  } else if (c.hinge_off_plane_rad > kMaxHingeOffPlane_rad) {
    c.problem = DoorGeometryProblem::kHingeOffPlane;
  }
  return c;
}

std::string validateDoorParams(const DoorParams& params) {
  std::ostringstream problems;
  auto problem = [&](const std::string& line) { problems << line << '\n'; };
  const bool points_finite = params.p_BaseHinge_m.allFinite() && params.p_BaseContact_m.allFinite();
  if (!params.p_BaseHinge_m.allFinite()) {
    problem(
        "DoorParams.p_BaseHinge_m is not finite: give a point of the hinge axis (m, base frame)");
  }
  if (!params.p_BaseContact_m.allFinite()) {
    problem("DoorParams.p_BaseContact_m is not finite: give the panel centre on the closed door "
            "(m, base frame)");
  }
  if (!std::isfinite(params.closed_yaw_rad)) {
    problem("DoorParams.closed_yaw_rad is not finite: give the yaw of the closed door's normal");
  }
  const bool width_ok = std::isfinite(params.width_m) && params.width_m > 0.0;
  if (!width_ok) {
    problem("DoorParams.width_m = " + std::to_string(params.width_m) +
            " must be finite and positive: give the leaf width (m)");
  }
  if (!std::isfinite(params.stiffness_N_per_m) || params.stiffness_N_per_m < 0.0) {
    problem("DoorParams.stiffness_N_per_m = " + std::to_string(params.stiffness_N_per_m) +
            " must be finite and >= 0 (0: a door without a closing spring)");
  }
  if (!std::isfinite(params.damping_Ns_per_m) || params.damping_Ns_per_m < 0.0) {
    problem("DoorParams.damping_Ns_per_m = " + std::to_string(params.damping_Ns_per_m) +
            " must be finite and >= 0");
  }
  if (!std::isfinite(params.virtual_mass_kg) || params.virtual_mass_kg <= 0.0) {
    problem("DoorParams.virtual_mass_kg = " + std::to_string(params.virtual_mass_kg) +
            " must be finite and positive (the controller uses 0.2 kg: lighter, the hand feels less of "
            "it; too light, the admittance rings)");
  }
  if (!std::isfinite(params.max_closing_speed_mps) || params.max_closing_speed_mps <= 0.0) {
    problem("DoorParams.max_closing_speed_mps = " + std::to_string(params.max_closing_speed_mps) +
            " must be finite and > 0 (m/s at the contact point; e.g. 0.15 for a door closer)");
  }
  if (!std::isfinite(params.closing_decel_mps2) || params.closing_decel_mps2 <= 0.0) {
    problem("DoorParams.closing_decel_mps2 = " + std::to_string(params.closing_decel_mps2) +
            " must be finite and > 0 (m/s^2 at the contact point: the closer's latch zone; e.g. 0.5)");
  }
  if (!std::isfinite(params.impact_damping_Ns_per_m) || params.impact_damping_Ns_per_m < 0.0) {
    problem("DoorParams.impact_damping_Ns_per_m = " + std::to_string(params.impact_damping_Ns_per_m) +
            " must be finite and >= 0 (0: no extra damping when the door leaves its frame)");
  }
  if (!std::isfinite(params.impact_damping_time_s) || params.impact_damping_time_s <= 0.0) {
    problem("DoorParams.impact_damping_time_s = " + std::to_string(params.impact_damping_time_s) +
            " must be finite and > 0 (s; e.g. 0.05)");
  }
  if (!std::isfinite(params.max_angle_rad) || params.max_angle_rad <= 0.0 ||
      params.max_angle_rad > geometry::kPi / 2.0) {
    problem("DoorParams.max_angle_rad = " + std::to_string(params.max_angle_rad) +
            " must be in (0, pi/2]: the door opens at most a quarter turn");
  }
  if (points_finite && std::isfinite(params.closed_yaw_rad)) {
    // The same geometry as checkDoorGeometry, every problem listed (it reports the first).
    const DoorGeometryCheck g = checkDoorGeometry(params.p_BaseHinge_m, params.p_BaseContact_m,
                                                  params.closed_yaw_rad, width_ok ? params.width_m : 0.0);
    if (width_ok && g.radius_m > params.width_m) {
      problem("DoorParams.p_BaseContact_m is " + std::to_string(g.radius_m) +
              " m from the hinge axis, beyond width_m = " + std::to_string(params.width_m) +
              ": put the contact on the leaf or widen the door");
    }
    if (g.radius_m < kDoorMinRadius_m) {
      problem("DoorParams.p_BaseContact_m is " + std::to_string(g.radius_m) +
              " m from the hinge axis, closer than " + std::to_string(kDoorMinRadius_m) +
              " m: move the contact away from the hinge");
    }
    if (g.hinge_off_plane_rad > kMaxHingeOffPlane_rad) {
      problem("DoorParams.p_BaseHinge_m is " + std::to_string(geometry::radToDeg(g.hinge_off_plane_rad)) +
              " deg off the closed door's plane (the plane through p_BaseContact_m normal to "
              "closed_yaw_rad; at most " +
              std::to_string(kDoorMaxHingeOffPlane_deg) +
              " deg): put the hinge axis on the leaf");
    }
  }
  std::string text = problems.str();
  if (!text.empty()) {
    text.pop_back();  // no newline after the last line
  }
  return text;
}

DoorModel::DoorModel(const DoorParams& params) : params_(params) {
  const std::string problems = validateDoorParams(params_);
  if (!problems.empty()) {
    throw std::invalid_argument(problems);
  }
  const Eigen::Vector3d r_m = hingeToContact(params_);
  radius_m_ = r_m.norm();
  // Turning by +theta about +z moves the contact along z x r; the door opens away from the
  // user, along -n, so the opening sense is the one that makes that motion point along -n.
  sense_ = Eigen::Vector3d::UnitZ().cross(r_m).dot(closedNormal(params_)) > 0.0 ? -1.0 : 1.0;
  reset();
}

void DoorModel::reset() { state_ = DoorState{}; }

const DoorState& DoorModel::step(double dt_s, double f_perp_N) {
  // A bad tick (no time, or an unknown force) teaches the door nothing: it keeps its state.
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || !std::isfinite(f_perp_N)) {
    return state_;
  }
  const double push_N = std::max(0.0, f_perp_N);
  const double m = params_.virtual_mass_kg;
  const double b = params_.damping_Ns_per_m +
                   params_.impact_damping_Ns_per_m * std::exp(-state_.open_time_s / params_.impact_damping_time_s);
  const double k = params_.stiffness_N_per_m;
  const double x_m = state_.displacement_m;
  const double v_mps = state_.speed_mps;
  // Spring and damper taken at the end of the tick (v' = v + dt (f - b v' - k x') / m,
  // x' = x + dt v'): one division, no stability limit on k, b or dt, and the energy
  // m v^2 / 2 + k x^2 / 2 never grows without a push. Its own damping, about dt sqrt(k / m) / 2
  // of critical, is small against b at 1 kHz.
  double v_next_mps =
      (v_mps + dt_s / m * (push_N - k * x_m)) / (1.0 + dt_s * b / m + dt_s * dt_s * k / m);
  v_next_mps = std::max(v_next_mps, -std::min(params_.max_closing_speed_mps,
                                               std::sqrt(2.0 * params_.closing_decel_mps2 * std::max(0.0, x_m))));
  double x_next_m = x_m + dt_s * v_next_mps;
  const double x_max_m = radius_m_ * params_.max_angle_rad;
  if (x_next_m <= 0.0) {
    x_next_m = 0.0;
    v_next_mps = std::max(0.0, v_next_mps);  // closed: the frame stops it
  } else if (x_next_m >= x_max_m) {
    x_next_m = x_max_m;
    v_next_mps = std::min(0.0, v_next_mps);  // fully open: the stop holds it
  }
  state_.displacement_m = x_next_m;
  state_.speed_mps = v_next_mps;
  state_.angle_rad = x_next_m / radius_m_;
  state_.rate_rad_s = v_next_mps / radius_m_;
  state_.spring_force_N = k * x_next_m;
  state_.open_time_s = x_next_m > 0.0 ? state_.open_time_s + dt_s : 0.0;
  return state_;
}

double DoorModel::angleThrough(const Eigen::Vector3d& p_BasePanel_m) const {
  const Eigen::Vector3d r0_m = hingeToContact(params_);
  Eigen::Vector3d r_m = p_BasePanel_m - params_.p_BaseHinge_m;
  r_m.z() = 0.0;
  return sense_ * std::atan2(r0_m.cross(r_m).z(), r0_m.dot(r_m));
}

double DoorModel::rateThrough(const Eigen::Vector3d& p_BasePanel_m, const Eigen::Vector3d& v_BasePanel_mps) const {
  Eigen::Vector3d r_m = p_BasePanel_m - params_.p_BaseHinge_m;
  r_m.z() = 0.0;
  const double r2 = r_m.squaredNorm();
  if (!(r2 > 0.0)) return 0.0;
  // (r x v)_z / |r|^2: the point's angular rate about the vertical hinge.
  return sense_ * r_m.cross(v_BasePanel_mps).z() / r2;
}

const DoorState& DoorModel::follow(double dt_s, double angle_rad, double rate_rad_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || !std::isfinite(angle_rad) || !std::isfinite(rate_rad_s)) {
    return state_;
  }
  double angle = angle_rad, rate = rate_rad_s;
  if (angle <= 0.0) {
    angle = 0.0;
    rate = std::max(0.0, rate);
  } else if (angle >= params_.max_angle_rad) {
    angle = params_.max_angle_rad;
    rate = std::min(0.0, rate);
  }
  state_.angle_rad = angle;
  state_.rate_rad_s = rate;
  state_.displacement_m = radius_m_ * angle;
  state_.speed_mps = radius_m_ * rate;
  state_.spring_force_N = params_.stiffness_N_per_m * state_.displacement_m;
  state_.open_time_s = angle > 0.0 ? state_.open_time_s + dt_s : 0.0;
  return state_;
}

double DoorModel::lawForce_N() const {
  return params_.stiffness_N_per_m * state_.displacement_m + params_.damping_Ns_per_m * state_.speed_mps;
}

Eigen::Isometry3d DoorModel::X_BasePanelAt(double angle_rad) const {
  const Eigen::Vector3d r_m = hingeToContact(params_);
  const Eigen::Vector3d p_BaseContact_m =
      Eigen::Vector3d(params_.p_BaseHinge_m.x(), params_.p_BaseHinge_m.y(),
                      params_.p_BaseContact_m.z()) +
      Eigen::AngleAxisd(sense_ * angle_rad, Eigen::Vector3d::UnitZ()) * r_m;
  return boardPose(p_BaseContact_m, yawAt(angle_rad));
}

double DoorModel::yawAt(double angle_rad) const {
  return params_.closed_yaw_rad + sense_ * angle_rad;
}

}  // namespace hwall::control
