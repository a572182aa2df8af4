#include "hwall/control/collision_reaction.hpp"

#include <cmath>

#include "hwall/control/controller_stages.hpp"
#include "hwall/geometry/angles.hpp"

namespace hwall::control {

double collisionThreshold(const ControllerConfig& c, double reference_speed_mps) noexcept {
  return reference_speed_mps > c.contact_moving_speed_mps ? c.collision_threshold_moving_N : c.collision_threshold_N;
}

bool yieldReference(const ControllerConfig& c, const Eigen::Vector3d& p, double yaw, Eigen::Vector3d& p_ref,
                    double& yaw_ref) noexcept {
  bool moved = false;
  const double bound_m = c.collision_yield_N / c.approach_stiffness_N_per_m;
  const Eigen::Vector3d e = p_ref - p;
  const double e_m = e.norm();
  if (e_m > bound_m) {
    p_ref = p + e * (bound_m / e_m);
    moved = true;
  }
  const double bound_rad = c.collision_yield_Nm / c.approach_rot_stiffness_Nm_per_rad;
  const double e_rad = geometry::wrapToPi(yaw_ref - yaw);
  if (std::abs(e_rad) > bound_rad) {
    yaw_ref = yaw + std::copysign(bound_rad, e_rad);
    moved = true;
  }
  return moved;
}

namespace stages {

namespace {
double boardYaw(const Eigen::Isometry3d& X) {
  const Eigen::Vector3d n_Base = X.linear().col(2);
  return std::atan2(n_Base.y(), n_Base.x());
}
}  // namespace

void endCollision(ControllerData& d) noexcept {
  d.collision = CollisionState{};
  d.status.collision = false;
  d.status.collision_force_N = 0.0;
  if (d.fault == Fault::kBoardCollision) d.fault = Fault::kNone;
}

void holdAtBoard(ControllerData& d) noexcept {
  const Eigen::Isometry3d& X = d.kin.X_BasePanel;
  d.trajectory.reset(X.translation(), boardYaw(X));
  d.following = false;
}

void reactToCollision(const ControllerConfig& c, double t_s, ControllerData& d) noexcept {
  CollisionState& k = d.collision;
  // A contact (a hand on the face: HOLD, or a door the hand swings) is the touch's, not a
  // collision: the contact logic owns the board then.
  const bool watched = !d.in_contact && d.mode != Mode::kHold && d.mode != Mode::kSafeStop &&
                       !(d.mode == Mode::kDoor && d.door_engaged);
  if (!watched) {
    if (k.active) endCollision(d);
    return;
  }
  const WrenchEstimate& w = d.status.wrench;
  const double f_N = w.valid ? w.F_Base.head<3>().norm() : 0.0;
  const Eigen::Isometry3d& X = d.kin.X_BasePanel;
  if (!k.active) {
    const double reference_speed_mps = d.trajectory.state().vel.head<3>().norm();
    if (!(f_N > collisionThreshold(c, reference_speed_mps))) return;
    k.active = true;
    k.since_s = t_s;
    k.quiet_s = 0.0;
    k.onset_force_N = f_N;
    // Stop where the board is: its reference at rest at the measured pose.
    holdAtBoard(d);
  } else {
    k.quiet_s = f_N < c.collision_release_N ? k.quiet_s + d.dt_s : 0.0;
    // 1e-9 s: a sum of measured periods lands a rounding error short of the time it reaches.
    if (k.quiet_s >= c.collision_resume_s - 1e-9) {
      endCollision(d);
      const bool going = d.mode == Mode::kApproach || (d.mode == Mode::kDoor && !d.door_engaged);
      if (going && d.target_active && d.status.reachable) {
        d.following = true;
        d.trajectory.setGoal(d.target.p_BaseContact_m, d.target_sample_yaw_rad);
      }
      return;
    }
    // Compliant: pushed or pulled farther than the yield bound, the reference follows.
    const BoardState& st = d.trajectory.state();
    Eigen::Vector3d p_ref = st.pos.head<3>();
    double yaw_ref = st.pos[3];
    if (yieldReference(c, X.translation(), boardYaw(X), p_ref, yaw_ref)) d.trajectory.reset(p_ref, yaw_ref);
  }
  d.status.collision = true;
  d.status.collision_force_N = k.onset_force_N;
  if (d.fault == Fault::kNone || d.fault == Fault::kTorqueClamped) d.fault = Fault::kBoardCollision;
}

}  // namespace stages
}  // namespace hwall::control
