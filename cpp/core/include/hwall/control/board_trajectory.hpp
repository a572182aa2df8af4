// The board's reference motion: a smooth path to a goal pose, limited in speed,
// acceleration and jerk, that can be re-aimed at any time while moving (the predicted
// contact point moves while the hand approaches).
//
// The board is always vertical (a wall or a door), so its pose is four numbers: the panel
// centre p_BasePanel (m) and the yaw of the board normal (rad; panel z axis =
// (cos yaw, sin yaw, 0), x axis horizontal, y up: the map's roll-fixed wall pose, see
// boardPose()). The path is planned in four path coordinates (BoardPath): either the centre's
// x, y, z, or its distance r from the base's vertical axis, its azimuth a about that axis and
// z (cylindrical: the board goes round the robot on an arc instead of cutting the chord
// through the inner edge of the workspace, where the elbow runs into its limit), and the yaw.
// Each of the four coordinates follows a quintic from the current reference
// state (position, velocity, acceleration) to the goal at rest; the four share one duration,
// the shortest (to 1 ms) for which every coordinate stays within its limits, so the board
// moves along a smooth curve and arrives with zero velocity and acceleration. setGoal()
// re-plans from the current state when the goal moves by more than the replan tolerance;
// velocity and acceleration stay continuous across a re-plan. When the goal jumps while the
// board moves fast, stopping first and going from rest can be the sooner way (see plan()).
// The limits hold at every instant, re-plans included.
//
// Ruckig-like: plain structs in and out, no allocation after construction; only the
// constructor and validate() throw (bad limits).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>

namespace hwall::control {

// Vertical board pose from its centre and normal yaw: columns of the rotation are
// t = (-sin yaw, cos yaw, 0), up = (0, 0, 1), n = (cos yaw, sin yaw, 0).
Eigen::Isometry3d boardPose(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad);

enum class BoardPath : std::uint8_t {
  kCartesian,    // x, y, z: straight lines
  kCylindrical,  // r, azimuth, z about the base's z axis: arcs round the robot
};

struct BoardMotionLimits {
  BoardPath path = BoardPath::kCartesian;
  // Of the panel centre, per path coordinate. Cylindrical: the azimuth's limits are these
  // along the arc at the move's largest radius (at least min_arc_radius_m), so the board goes
  // round no faster than it goes out or up.
  double speed_mps = 1.0;
  double accel_mps2 = 5.0;
  double jerk_mps3 = 50.0;
  double yaw_rate_rad_s = 1.5;
  double yaw_accel_rad_s2 = 8.0;
  double yaw_jerk_rad_s3 = 80.0;
  double replan_tolerance_m = 5e-4;     // goal moves below these are ignored while moving
  double replan_tolerance_rad = 1e-3;
  // Cylindrical: nearer the axis than this the azimuth's limits stay those at this radius
  // (2.5 rad/s for 1 m/s at 0.4 m): the joints' speed limits, not the arc, bound a board
  // that close.
  double min_arc_radius_m = 0.4;
};

// Reference state: coordinates (x, y, z, yaw) and their first and second time derivatives
// (Cartesian whatever the path coordinates).
struct BoardState {
  Eigen::Vector4d pos = Eigen::Vector4d::Zero();  // m, m, m, rad
  Eigen::Vector4d vel = Eigen::Vector4d::Zero();
  Eigen::Vector4d acc = Eigen::Vector4d::Zero();
};

enum class TrajectoryResult { kMoving, kArrived, kInvalidInput };

class BoardTrajectory {
 public:
  explicit BoardTrajectory(const BoardMotionLimits& limits = {});
  // Throws std::invalid_argument naming the limit when one is not finite and positive.
  static void validate(const BoardMotionLimits& limits);

  // At rest at this pose; the goal becomes this pose. A non-finite pose is rejected
  // (kInvalidInput, nothing changes): the control loop calls this, so it does not throw.
  TrajectoryResult reset(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) noexcept;
  // New goal (yaw is taken to the nearest equivalent angle of the current reference yaw, so
  // the board never turns the long way round). Non-finite input is rejected
  // (kInvalidInput, nothing changes).
  TrajectoryResult setGoal(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) noexcept;
  // Stop as soon as the limits allow: a new goal at rest where a jerk-limited stop from the
  // current state ends (used by the safety logic). The stop is the minimum-jerk brake with a
  // free end (v0 T / 2 + a0 T^2 / 12 ahead) of the shortest duration that keeps the limits, or
  // the rest of the current quintic when that ends sooner.
  void stop() noexcept;
  // The reference has been run slower than planned, `scale` (in [0, 1)) reference seconds per
  // second (the controller's time scale: joint speeds, the hand, a lagging board): its actual
  // state is then (p, scale v, scale^2 a). retime() takes that state as its own and re-plans
  // from it to the goal, so that the way back to full speed is a quintic within the limits
  // (stepping the time scale back up would step the speed: a jerk far past jerk_mps3). At
  // rest, or with a scale outside [0, 1), nothing changes.
  void retime(double scale) noexcept;
  // Advance the reference by dt_s (> 0; otherwise kInvalidInput and nothing changes).
  TrajectoryResult step(double dt_s) noexcept;

  const BoardState& state() const { return state_; }
  Eigen::Isometry3d pose() const { return boardPose(state_.pos.head<3>(), state_.pos[3]); }
  // Linear (0-2) and angular (3-5) velocity and acceleration of the reference, base frame.
  Eigen::Matrix<double, 6, 1> twist() const;
  Eigen::Matrix<double, 6, 1> accel() const;
  const Eigen::Vector4d& goal() const { return goal_cartesian_; }  // x, y, z, yaw
  bool arrived() const { return !moving_; }
  // The board first comes to rest (see plan()), then goes to goal() from there.
  bool goalPending() const { return goal_pending_; }
  // Of the quintic being followed (while a goal is pending, of the stop).
  double remainingTime_s() const { return moving_ ? duration_s_ - elapsed_s_ : 0.0; }
  const BoardMotionLimits& limits() const { return limits_; }

 private:
  // Follows the shortest quintic from state_ to goal_ that keeps the limits. From motion such a
  // quintic may not exist (a quintic is not time-optimal: say the goal jumped behind a fast
  // board), or may be slow (it swings out and back); if stopping first (a minimum-jerk brake,
  // or the rest of the current quintic) and going from rest arrives sooner, the board does
  // that and goal_ is pending until it is at rest.
  void plan();
  // From now on the reference is this quintic per coordinate, ending at rest at `end`.
  void follow(const Eigen::Matrix<double, 4, 6>& coeff, double duration_s,
              const Eigen::Vector4d& end);
  int remainingWholeMs() const;  // of the current quintic
  // Path coordinates of a pose (azimuth next to near_azimuth_rad), and the Cartesian view of
  // the path state (state_, goal_cartesian_) after every change of it.
  Eigen::Vector4d toPath(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad, double near_azimuth_rad) const;
  void updateCartesian();
  BoardMotionLimits limits_;
  BoardState path_;   // in path coordinates: what the quintics move
  BoardState state_;  // Cartesian
  Eigen::Vector4d goal_ = Eigen::Vector4d::Zero();  // path coordinates, like plan_end_
  Eigen::Vector4d goal_cartesian_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d plan_end_ = Eigen::Vector4d::Zero();  // where coeff_ ends (goal_ unless pending)
  Eigen::Matrix<double, 4, 6> coeff_ = Eigen::Matrix<double, 4, 6>::Zero();  // quintic per axis,
                                                                              // in t - start (s)
  double duration_s_ = 0.0;
  double elapsed_s_ = 0.0;
  bool moving_ = false;
  bool goal_pending_ = false;
};

}  // namespace hwall::control
