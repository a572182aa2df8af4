// A virtual revolving door that the board renders: a vertical hinge axis, a spring that
// closes it and a damper. The board sits on the door at the contact point; when the hand
// pushes, the door turns so that the contact point's arc displacement dx obeys
//   m * ddx + b * dx' + k * dx = f_perp        (the paper's equation 2 is the static part,
//                                               f = k * dx)
// integrated once per tick (implicit Euler: stable for any k, b >= 0 and tick, and it never
// adds energy).
// m is a small virtual mass (the door leaf as felt at the contact point): the admittance
// needs one (without, the board would have to jump with every change of the force), and the
// hand feels m ddx beside k dx, so it is kept small (the controller's 0.2 kg: 0.1 N at
// 0.5 m/s^2). The door never opens toward the user (dx >= 0) nor past max_angle_rad.
//
// Geometry, base frame: hinge axis through p_BaseHinge (vertical), closed pose of the board
// X_BasePanel_closed = boardPose(p_BaseContact, closed_yaw_rad). The door turns about the
// hinge by angle theta in the sense that moves the contact point away from the user (along
// -n of the closed door); radius r = horizontal distance hinge -> contact; dx = r * theta.
// The board turns with the leaf: yaw = closed_yaw_rad +- theta, same sense.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>

namespace hwall::control {

struct DoorParams {
  Eigen::Vector3d p_BaseHinge_m = Eigen::Vector3d::Zero();  // any point of the hinge axis
  Eigen::Vector3d p_BaseContact_m = Eigen::Vector3d::Zero(); // panel centre, door closed
  double closed_yaw_rad = 0.0;          // board normal (toward the user) of the closed door
  double width_m = 0.8;                 // leaf width (the contact must lie within it)
  double stiffness_N_per_m = 200.0;     // k at the contact point
  double damping_Ns_per_m = 20.0;       // b at the contact point
  double virtual_mass_kg = 1.0;         // m at the contact point
  // Like a door closer's regulating valve: the spring never closes the leaf faster than this
  // at the contact point (the board follows the leaf, and an unregulated spring slams it
  // shut at release faster than the arm's joints may move).
  double max_closing_speed_mps = 0.15;
  // ... and, like a closer's latch zone, slows the leaf as it nears the frame: the closing speed
  // is at most sqrt(2 a dx), so the leaf arrives at the frame at rest instead of stopping there
  // from max_closing_speed_mps within a tick. The board follows the leaf, and that stop from
  // 0.15 m/s read 12 to 26 N in the arm's observer, each a false collision in the soak (bench_soak
  // seed 4, five doors in 120 s). 0.5 m/s^2: the arm's 4 kg at the board feel 2 N of it; from
  // 0.15 m/s the zone is the last 22.5 mm.
  double closing_decel_mps2 = 0.5;
  double max_angle_rad = 1.2;
  // Impact damping: when the door leaves its frame, its damping is b + b_i exp(-t / t_i),
  // t the time since it left. A hand that taps the closed door and stops at its surface would
  // send the light leaf away; the spring swings it back into the still hand, which then meets
  // the arm's own inertia (about 4 kg at the board), not the leaf's: a knock (on the bench 2.3
  // N above k dx + b dx' at 0.2 kg, 3.4 N at 1 kg). The extra damping takes up the tap's
  // momentum within a few t_i; after that the door is the plain m, b, k door. The price: a
  // push that opens the door feels b_i exp(-t / t_i) dx' more at its start. 0 turns it off.
  double impact_damping_Ns_per_m = 0.0;
  double impact_damping_time_s = 0.05;
};

// Empty when valid; otherwise one line per problem (non-finite values, width <= 0, k, b or
// b_i negative, m <= 0, t_i <= 0, contact farther from the hinge than width_m or closer than 5 cm, hinge
// more than 15 deg off the closed board's plane as seen from the contact, max angle outside
// (0, pi/2]).
std::string validateDoorParams(const DoorParams& params);

// The door's geometry alone (the part of validateDoorParams a door target's fields decide):
// the contact within width_m of the hinge axis and at least 5 cm from it, the hinge at most
// 15 deg off the closed board's plane (normal closed_yaw_rad) as seen from the contact. No
// allocation, no throw (validateTarget calls it on the control thread's behalf).
enum class DoorGeometryProblem { kNone, kNotFinite, kBeyondWidth, kTooNearTheHinge, kHingeOffPlane };
struct DoorGeometryCheck {
  DoorGeometryProblem problem = DoorGeometryProblem::kNone;
  double radius_m = 0.0;             // horizontal distance hinge axis -> contact
  double hinge_off_plane_rad = 0.0;  // the hinge's angle off the closed board's plane
};
DoorGeometryCheck checkDoorGeometry(const Eigen::Vector3d& p_BaseHinge_m, const Eigen::Vector3d& p_BaseContact_m,
                                    double closed_yaw_rad, double width_m) noexcept;
inline constexpr double kDoorMinRadius_m = 0.05;
inline constexpr double kDoorMaxHingeOffPlane_deg = 15.0;

struct DoorState {
  double angle_rad = 0.0;
  double rate_rad_s = 0.0;
  double displacement_m = 0.0;  // dx = r * angle
  double speed_mps = 0.0;
  double spring_force_N = 0.0;  // k * dx
  double open_time_s = 0.0;     // since the door last left its frame (0 while closed)
};

class DoorModel {
 public:
  // Throws std::invalid_argument with validateDoorParams' text.
  explicit DoorModel(const DoorParams& params);
  void reset();  // closed, at rest
  // One tick: the hand's push f_perp (N, positive into the board; negative pushes are
  // taken as 0: a door cannot be pulled by a flat palm). A tick with a non-finite push or a
  // dt_s that is not finite and positive leaves the door as it is.
  const DoorState& step(double dt_s, double f_perp_N);
  const DoorState& state() const { return state_; }
  // The leaf as the board's measured motion says it is (the impedance rendering, issue 11):
  // the angle of the leaf through the point p (its horizontal projection about the hinge; 0
  // closed, positive open) and the leaf's rate for a point there moving at v.
  double angleThrough(const Eigen::Vector3d& p_BasePanel_m) const;
  double rateThrough(const Eigen::Vector3d& p_BasePanel_m, const Eigen::Vector3d& v_BasePanel_mps) const;
  // The door takes a measured leaf state over a tick of dt_s: angle clamped to [0,
  // max_angle_rad] (the frame and the stop; there the rate into them is 0). A non-finite
  // input or dt_s not finite and > 0 leaves the door as it is.
  const DoorState& follow(double dt_s, double angle_rad, double rate_rad_s);
  // The door law's force at the contact for the current state, k dx + b dx' (equation 2 and
  // its damper; b without the impact damping, which is the admittance's: its light leaf's).
  double lawForce_N() const;
  // Where the board must be for the current angle (or any angle), and its normal yaw.
  Eigen::Isometry3d X_BasePanel() const { return X_BasePanelAt(state_.angle_rad); }
  Eigen::Isometry3d X_BasePanelAt(double angle_rad) const;
  double yawAt(double angle_rad) const;
  double radius_m() const { return radius_m_; }
  const DoorParams& params() const { return params_; }

 private:
  DoorParams params_;
  double radius_m_ = 0.0;
  double sense_ = 1.0;  // +1 or -1: the sign of the rotation about +z that opens the door
  DoorState state_;
};

}  // namespace hwall::control
