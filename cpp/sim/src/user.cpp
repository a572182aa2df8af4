#include "hwall/sim/user.hpp"

#include <dart/collision/CollisionFilter.hpp>
#include <dart/collision/CollisionObject.hpp>
#include <dart/collision/CollisionResult.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/CapsuleShape.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/SphereShape.hpp>
#include <dart/constraint/ConstraintSolver.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "hwall/sim/minimum_jerk.hpp"

namespace hwall::sim {

namespace {

using dart::dynamics::BodyNode;
using dart::dynamics::FreeJoint;
using Iso = Eigen::Isometry3d;
using Kind = UserAction::Kind;

constexpr double kPi = 3.14159265358979323846;
// The forearm's drive pushes with at most this, and so does the palm's while it releases or
// lowers (a relaxed arm that meets something gives way rather than push or pull it harder; a
// palm behind a board that came late pulled it from behind with up to 200 N on its release:
// bench_soak seed 4 at 67.9 s). Reaching and pushing, the palm's drive goes to
// PalmDriveParams::max_force_N.
constexpr double kRelaxedArmMaxForce_N = 40.0;

double wrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Eigen::Matrix3d rotZ(double yaw) { return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

// Pose whose z axis runs from a to b, origin at the midpoint (DART capsules and cylinders are
// along their z).
Iso segmentPose(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Iso X = Iso::Identity();
  X.translation() = 0.5 * (a + b);
  const Eigen::Vector3d d = b - a;
  if (d.norm() > 1e-9) X.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d).toRotationMatrix();
  return X;
}

// Palm orientation for a palm normal n: fingers up (or along `fallback_fingers` if n is vertical).
Eigen::Matrix3d palmRotation(const Eigen::Vector3d& n, const Eigen::Vector3d& fallback_fingers) {
  Eigen::Vector3d y = Eigen::Vector3d::UnitZ() - n * n.z();
  if (y.norm() < 1e-3) y = fallback_fingers - n * n.dot(fallback_fingers);
  y.normalize();
  Eigen::Matrix3d R;
  R.col(1) = y;
  R.col(2) = n;
  R.col(0) = y.cross(n);
  return R;
}

Iso interpolate(const Iso& a, const Iso& b, double s) {
  Iso X = Iso::Identity();
  X.translation() = a.translation() + s * (b.translation() - a.translation());
  X.linear() = Eigen::Quaterniond(a.linear()).slerp(s, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return X;
}

double profileAt(const std::vector<Eigen::Vector2d>& profile, double t) {
  if (profile.empty()) return 0.0;
  if (t <= profile.front().x()) return profile.front().y();
  for (std::size_t i = 1; i < profile.size(); ++i) {
    if (t <= profile[i].x()) {
      const double w = (t - profile[i - 1].x()) / (profile[i].x() - profile[i - 1].x());
      return profile[i - 1].y() + w * (profile[i].y() - profile[i - 1].y());
    }
  }
  return profile.back().y();
}

// Elbow of a two-link arm (shoulder S, wrist W, lengths l1, l2), swung toward `swivel`.
Eigen::Vector3d elbowPosition(const Eigen::Vector3d& S, const Eigen::Vector3d& W, double l1, double l2,
                              const Eigen::Vector3d& swivel) {
  Eigen::Vector3d u = W - S;
  const double d_raw = u.norm();
  u = d_raw > 1e-9 ? Eigen::Vector3d(u / d_raw) : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
  const double d = std::clamp(d_raw, std::abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  const double a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
  const double r = std::sqrt(std::max(0.0, l1 * l1 - a * a));
  Eigen::Vector3d w = swivel - u * u.dot(swivel);
  if (w.norm() < 1e-6) w = u.unitOrthogonal();
  return S + a * u + r * w.normalized();
}

enum BodyPart { kTorso, kHead, kLegL, kLegR, kUpperArmL, kUpperArmR, kForearmL, kForearmR, kPalmL, kNumParts };
const char* const kPartNames[kNumParts] = {"torso",     "head",      "leg_l",      "leg_r",      "upper_arm_l",
                                           "upper_arm_r", "forearm_l", "forearm_r", "palm_l"};

}  // namespace

SimulatedUser::SimulatedUser(Scenario scenario, std::string name_prefix)
    : scenario_(std::move(scenario)), prefix_(std::move(name_prefix)) {
  const UserBodyParams& b = scenario_.body;
  const double hip_z = 0.53 * b.height_m;
  const double shoulder_z = 0.82 * b.height_m;

  body_ = dart::dynamics::Skeleton::create(prefix_ + "_body");
  for (int part = 0; part < kNumParts; ++part) {
    auto pair = body_->createJointAndBodyNodePair<FreeJoint>(nullptr);
    pair.first->setName(prefix_ + "_" + kPartNames[part] + "_joint");
    BodyNode* body = pair.second;
    body->setName(prefix_ + "_" + kPartNames[part]);
    std::shared_ptr<dart::dynamics::Shape> shape;
    switch (part) {
      case kTorso:
        shape = std::make_shared<dart::dynamics::BoxShape>(
            Eigen::Vector3d(b.torso_depth_m, b.shoulder_width_m, shoulder_z - hip_z + 0.06));
        break;
      case kHead: shape = std::make_shared<dart::dynamics::SphereShape>(b.head_radius_m); break;
      case kLegL:
      case kLegR: shape = std::make_shared<dart::dynamics::CapsuleShape>(b.leg_radius_m, hip_z - b.leg_radius_m); break;
      case kUpperArmL:
      case kUpperArmR:
        shape = std::make_shared<dart::dynamics::CapsuleShape>(b.arm_radius_m, b.upper_arm_length_m);
        break;
      case kForearmL:
      case kForearmR:
        // Its cylinder from the elbow to a radius short of the wrist: the cap ends at the wrist
        // (poseBodyShapes sets the length each step).
        shape = std::make_shared<dart::dynamics::CapsuleShape>(0.8 * b.arm_radius_m,
                                                               std::max(b.forearm_length_m - 0.8 * b.arm_radius_m, 0.01));
        break;
      case kPalmL:
        shape = std::make_shared<dart::dynamics::BoxShape>(
            Eigen::Vector3d(b.palm_width_m, b.palm_length_m, b.palm_thickness_m));
        break;
    }
    // Visual only: the camera sees the body; nothing collides with it.
    body->createShapeNodeWith<dart::dynamics::VisualAspect>(shape, body->getName() + "_shape");
  }
  body_->setMobile(false);

  palm_ = dart::dynamics::Skeleton::create(prefix_ + "_palm");
  auto pair = palm_->createJointAndBodyNodePair<FreeJoint>(nullptr);
  pair.first->setName(prefix_ + "_palm_r_joint");
  palm_body_ = pair.second;
  palm_body_->setName(prefix_ + "_palm_r");
  auto box = std::make_shared<dart::dynamics::BoxShape>(
      Eigen::Vector3d(b.palm_width_m, b.palm_length_m, b.palm_thickness_m));
  palm_body_->createShapeNodeWith<dart::dynamics::VisualAspect, dart::dynamics::CollisionAspect,
                                  dart::dynamics::DynamicsAspect>(box, palm_body_->getName() + "_shape");
  dart::dynamics::Inertia inertia;
  inertia.setMass(b.palm_mass_kg);
  inertia.setMoment(box->computeInertia(b.palm_mass_kg));
  palm_body_->setInertia(inertia);
  palm_body_->setGravityMode(false);  // the arm carries the hand's weight

  // The active forearm's collision body (the header): from forearm_wrist_gap_m past the wrist
  // to the elbow, a row of overlapping spheres along the body's z (DART's FCL detector has no
  // capsule: it put a 0.1 m sphere in its place), their radius growing from the wrist's (half
  // the arm's radius: a 4 to 5 cm thick wrist) to the elbow's (the forearm's 0.8 of it), each
  // at most 0.8 of its radius from the last (the outline dips by under 0.1 radius between two).
  forearm_ = dart::dynamics::Skeleton::create(prefix_ + "_forearm");
  auto forearm_pair = forearm_->createJointAndBodyNodePair<FreeJoint>(nullptr);
  forearm_pair.first->setName(prefix_ + "_forearm_r_joint");
  forearm_body_ = forearm_pair.second;
  forearm_body_->setName(prefix_ + "_forearm_r");
  const double wrist_radius_m = 0.5 * b.arm_radius_m;
  const double elbow_radius_m = 0.8 * b.arm_radius_m;
  forearm_capsule_length_m_ = b.forearm_length_m - b.forearm_wrist_gap_m;
  // s: from the capsule's wrist end along the forearm; the body's origin is the capsule's middle.
  const double s_first = wrist_radius_m;
  const double s_last = std::max(s_first, forearm_capsule_length_m_ - elbow_radius_m);
  const auto radiusAt = [&](double s) {
    return s_last > s_first ? wrist_radius_m + (elbow_radius_m - wrist_radius_m) * (s - s_first) / (s_last - s_first)
                            : elbow_radius_m;
  };
  int sphere_count = 0;
  for (double s_m = s_first;; s_m += 0.8 * radiusAt(s_m)) {
    const bool last = s_m >= s_last;
    const double at_m = last ? s_last : s_m;
    auto sphere = std::make_shared<dart::dynamics::SphereShape>(radiusAt(at_m));
    auto* node = forearm_body_->createShapeNodeWith<dart::dynamics::CollisionAspect, dart::dynamics::DynamicsAspect>(
        sphere, forearm_body_->getName() + "_shape_" + std::to_string(sphere_count++));
    Iso X = Iso::Identity();
    X.translation().z() = at_m - 0.5 * forearm_capsule_length_m_;
    node->setRelativeTransform(X);
    if (last) break;
  }
  dart::dynamics::Inertia forearm_inertia;
  forearm_inertia.setMass(b.forearm_mass_kg);
  // A rod of the capsule's length about its middle (and a solid cylinder about its axis).
  const double r2 = elbow_radius_m * elbow_radius_m;
  const double l2 = forearm_capsule_length_m_ * forearm_capsule_length_m_;
  forearm_inertia.setMoment(b.forearm_mass_kg * (3.0 * r2 + l2) / 12.0, b.forearm_mass_kg * (3.0 * r2 + l2) / 12.0,
                            0.5 * b.forearm_mass_kg * r2, 0.0, 0.0, 0.0);
  forearm_body_->setInertia(forearm_inertia);
  forearm_body_->setGravityMode(false);  // the upper arm carries it

  pelvis_xy_ = Eigen::Vector2d(scenario_.start.x_m, scenario_.start.y_m);
  pelvis_yaw_rad_ = scenario_.start.yaw_rad;
  truth_.X_WorldPelvis.linear() = rotZ(pelvis_yaw_rad_);
  truth_.X_WorldPelvis.translation() << pelvis_xy_, 0.0;
}

Iso SimulatedUser::X_PelvisRestPalm(bool right) const {
  const UserBodyParams& b = scenario_.body;
  const double side = right ? -1.0 : 1.0;  // pelvis y is to the left
  Iso X = Iso::Identity();
  // Arm hanging, slightly bent, palm against the outer thigh: normal toward the thigh,
  // fingers down.
  X.translation() << 0.02, side * (0.5 * b.shoulder_width_m + 0.5 * b.palm_thickness_m),
      0.82 * b.height_m - 0.95 * (b.upper_arm_length_m + b.forearm_length_m) - 0.5 * b.palm_length_m;
  X.linear().col(1) = -Eigen::Vector3d::UnitZ();
  X.linear().col(2) = Eigen::Vector3d(0.0, -side, 0.0);
  X.linear().col(0) = X.linear().col(1).cross(X.linear().col(2));
  return X;
}

Iso SimulatedUser::X_WorldPalm() const {
  // The body's frame is the palm box's centre; the palm frame sits on its touching face.
  Iso X = palm_body_->getWorldTransform();
  X.translation() += X.linear().col(2) * (0.5 * scenario_.body.palm_thickness_m);
  return X;
}

void SimulatedUser::addTo(dart::simulation::World& world) {
  time_step_s_ = world.getTimeStep();
  if (time_step_s_ > 2e-3) {
    throw std::invalid_argument("SimulatedUser::addTo: world time step " + std::to_string(time_step_s_) +
                                " s is above 2 ms; the palm's spring-damper is explicit and would ring "
                                "(use a 1 ms step)");
  }
  if (world.getSkeleton(body_->getName()) || world.getSkeleton(palm_->getName())) {
    throw std::invalid_argument("SimulatedUser::addTo: the world already has a skeleton named '" + body_->getName() +
                                "' or '" + palm_->getName() + "' (give each user its own name prefix)");
  }
  if (world.getSkeleton(forearm_->getName())) {
    throw std::invalid_argument("SimulatedUser::addTo: the world already has a skeleton named '" + forearm_->getName() +
                                "' (give each user its own name prefix)");
  }
  world.addSkeleton(body_);
  world.addSkeleton(palm_);
  world.addSkeleton(forearm_);
  // The palm and its own forearm meet at the wrist: no contact between them.
  auto& option = world.getConstraintSolver()->getCollisionOption();
  auto filter = std::dynamic_pointer_cast<dart::collision::BodyNodeCollisionFilter>(option.collisionFilter);
  if (!filter) {
    filter = std::make_shared<dart::collision::BodyNodeCollisionFilter>();
    option.collisionFilter = filter;
  }
  filter->addBodyNodePairToBlackList(palm_body_, forearm_body_);
  // Start with the palm at rest, still.
  const Iso X_WorldPalm0 = truth_.X_WorldPelvis * X_PelvisRestPalm(true);
  Iso X_body = X_WorldPalm0;
  X_body.translation() -= X_WorldPalm0.linear().col(2) * (0.5 * scenario_.body.palm_thickness_m);
  palm_->getJoint(0)->setPositions(FreeJoint::convertToPositions(X_body));
  palm_->getJoint(0)->setVelocities(Eigen::Vector6d::Zero());
  palm_hold_ = X_WorldPalm0;
  preStep(world.getTime());
}

void SimulatedUser::beginAction(int index) {
  // Finish the previous action: its end state becomes the new baseline.
  if (current_ >= 0 && current_ < static_cast<int>(scenario_.actions.size())) {
    const UserAction& prev = scenario_.actions[current_];
    switch (prev.kind) {
      case Kind::Walk: pelvis_xy_ = prev.to_m.head<2>(); break;
      case Kind::Turn: pelvis_yaw_rad_ = prev.yaw_rad; break;
      case Kind::Look: head_yaw_pitch_ = look_target_head_; break;
      case Kind::Reach:
        palm_hold_ = palm_goal_;
        palm_at_rest_ = false;
        break;
      case Kind::Release:
        palm_hold_ = palm_goal_;
        palm_at_rest_ = false;
        pushing_ = false;
        push_force_N_ = 0.0;
        door_extra_.setZero();
        break;
      case Kind::Push: push_force_N_ = prev.force_profile.back().y(); break;
      case Kind::PushDoor: {
        // Stay at the end of the swing, still pressing.
        const Eigen::Matrix3d R = rotZ(prev.sweep_rad);
        Eigen::Vector3d hinge = prev.hinge_m;
        hinge.z() = palm_start_.translation().z();
        palm_hold_.translation() = hinge + R * (palm_start_.translation() - hinge);
        palm_hold_.linear() = R * palm_start_.linear();
        door_extra_ = prev.force_N * Eigen::Vector3d(palm_hold_.linear().col(2));
        palm_at_rest_ = false;
        break;
      }
      case Kind::Lower: palm_at_rest_ = true; break;
      case Kind::Stand:
      case Kind::Hold: break;
    }
  }
  current_ = index;
  if (index >= static_cast<int>(scenario_.actions.size())) return;
  const UserAction& a = scenario_.actions[index];
  action_start_xy_ = pelvis_xy_;
  action_start_yaw_ = pelvis_yaw_rad_;
  action_start_head_ = head_yaw_pitch_;
  const Iso X_actual = X_WorldPalm();
  switch (a.kind) {
    case Kind::Look: {
      const Eigen::Vector3d head(pelvis_xy_.x(), pelvis_xy_.y(), scenario_.body.height_m - scenario_.body.head_radius_m);
      const Eigen::Vector3d d = rotZ(pelvis_yaw_rad_).transpose() * (a.to_m - head);
      const double yaw = std::clamp(std::atan2(d.y(), d.x()), -80.0 * kPi / 180.0, 80.0 * kPi / 180.0);
      const double pitch = std::clamp(std::atan2(-d.z(), d.head<2>().norm()), -60.0 * kPi / 180.0, 60.0 * kPi / 180.0);
      look_target_head_ = Eigen::Vector2d(yaw, pitch);
      break;
    }
    case Kind::Reach: {
      pushing_ = false;
      door_extra_.setZero();
      palm_start_ = X_actual;
      palm_goal_ = Iso::Identity();
      palm_goal_.translation() = a.to_m;
      palm_goal_.linear() = palmRotation(a.palm_normal, rotZ(pelvis_yaw_rad_).col(0));
      break;
    }
    case Kind::Push:
      pushing_ = true;
      door_extra_.setZero();
      push_dir_ = a.direction;
      push_anchor_ = palm_at_rest_ ? Iso(truth_.X_WorldPelvis * X_PelvisRestPalm(true)).translation()
                                   : palm_hold_.translation();
      if (palm_at_rest_) palm_hold_ = truth_.X_WorldPelvis * X_PelvisRestPalm(true);
      palm_at_rest_ = false;
      max_travel_m_ = a.max_travel_m;
      push_force_N_ = a.force_profile.front().y();
      break;
    case Kind::Release: {
      palm_start_ = X_actual;
      palm_goal_ = X_actual;
      const Eigen::Vector3d back = pushing_ ? push_dir_ : Eigen::Vector3d(X_actual.linear().col(2));
      palm_goal_.translation() -= back * a.distance_m;
      break;
    }
    case Kind::PushDoor:
      pushing_ = false;
      palm_start_ = X_actual;
      palm_at_rest_ = false;
      break;
    case Kind::Lower:
      pushing_ = false;
      door_extra_.setZero();
      palm_start_ = X_actual;
      break;
    case Kind::Stand:
    case Kind::Walk:
    case Kind::Turn:
    case Kind::Hold: break;
  }
}

void SimulatedUser::updateBody(double t_s) {
  Eigen::Vector2d xy = pelvis_xy_;
  double yaw = pelvis_yaw_rad_;
  Eigen::Vector2d head = head_yaw_pitch_;
  if (current_ >= 0 && current_ < static_cast<int>(scenario_.actions.size())) {
    const UserAction& a = scenario_.actions[current_];
    const double tau = t_s - a.start_s;
    if (a.kind == Kind::Walk) {
      xy = minimumJerk<2>(action_start_xy_, a.to_m.head<2>(), tau, a.duration_s).p;
    } else if (a.kind == Kind::Turn) {
      yaw = action_start_yaw_ + minimumJerk(tau, a.duration_s).s * wrapAngle(a.yaw_rad - action_start_yaw_);
    } else if (a.kind == Kind::Look) {
      head = minimumJerk<2>(action_start_head_, look_target_head_, tau, a.duration_s).p;
    }
  }
  truth_.X_WorldPelvis = Iso::Identity();
  truth_.X_WorldPelvis.linear() = rotZ(yaw);
  truth_.X_WorldPelvis.translation() << xy, 0.0;
  head_now_ = head;
  truth_.X_WorldHead = Iso::Identity();
  truth_.X_WorldHead.linear() =
      rotZ(yaw + head.x()) * Eigen::AngleAxisd(head.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
  truth_.X_WorldHead.translation() << xy, scenario_.body.height_m - scenario_.body.head_radius_m;
}

SimulatedUser::PalmCommand SimulatedUser::palmCommand(double t_s) const {
  PalmCommand cmd;
  const Iso X_rest = truth_.X_WorldPelvis * X_PelvisRestPalm(true);
  cmd.X_target = palm_at_rest_ ? X_rest : palm_hold_;
  auto pushLike = [&](double force_N) {
    cmd.force_mode = true;
    cmd.push_dir = push_dir_;
    cmd.push_force_N = force_N;
    cmd.push_anchor = push_anchor_;
    cmd.max_travel_m = max_travel_m_;
  };
  if (pushing_) pushLike(push_force_N_);
  cmd.extra_force_N = door_extra_;
  if (current_ < 0 || current_ >= static_cast<int>(scenario_.actions.size())) return cmd;

  const UserAction& a = scenario_.actions[current_];
  const double tau = t_s - a.start_s;
  switch (a.kind) {
    case Kind::Reach: {
      const MinimumJerkSample m = minimumJerk(tau, a.duration_s);
      cmd.X_target = interpolate(palm_start_, palm_goal_, m.s);
      cmd.v_target = m.ds_dt * (palm_goal_.translation() - palm_start_.translation());
      break;
    }
    case Kind::Push: pushLike(profileAt(a.force_profile, tau)); break;
    case Kind::Release: {
      const MinimumJerkSample m = minimumJerk(tau, a.duration_s);
      cmd.force_mode = false;
      cmd.X_target = interpolate(palm_start_, palm_goal_, m.s);
      cmd.v_target = m.ds_dt * (palm_goal_.translation() - palm_start_.translation());
      // The push fades over 0.2 s instead of stopping in one step.
      const double fade = std::max(0.0, 1.0 - tau / std::min(0.2, a.duration_s));
      cmd.extra_force_N = fade * (pushing_ ? Eigen::Vector3d(push_force_N_ * push_dir_) : door_extra_);
      break;
    }
    case Kind::PushDoor: {
      const MinimumJerkSample m = minimumJerk(tau, a.duration_s);
      const double theta = a.sweep_rad * m.s;
      const Eigen::Matrix3d R = rotZ(theta);
      Eigen::Vector3d hinge = a.hinge_m;
      hinge.z() = palm_start_.translation().z();
      const Eigen::Vector3d r = R * (palm_start_.translation() - hinge);
      cmd.force_mode = false;
      cmd.X_target.translation() = hinge + r;
      cmd.X_target.linear() = R * palm_start_.linear();
      cmd.v_target = Eigen::Vector3d::UnitZ().cross(r) * (a.sweep_rad * m.ds_dt);
      cmd.w_target = Eigen::Vector3d::UnitZ() * (a.sweep_rad * m.ds_dt);
      // The press ramps in over 0.3 s: a hand settles on a door before it swings it.
      const double ramp = std::min(1.0, tau / std::min(0.3, a.duration_s));
      cmd.extra_force_N = ramp * a.force_N * Eigen::Vector3d(cmd.X_target.linear().col(2));
      break;
    }
    case Kind::Lower: {
      const MinimumJerkSample m = minimumJerk(tau, a.duration_s);
      cmd.X_target = interpolate(palm_start_, X_rest, m.s);
      cmd.v_target = m.ds_dt * (X_rest.translation() - palm_start_.translation());
      break;
    }
    case Kind::Stand:
    case Kind::Walk:
    case Kind::Turn:
    case Kind::Look:
    case Kind::Hold: break;
  }
  return cmd;
}

void SimulatedUser::applyPalmDrive(const PalmCommand& cmd) {
  const PalmDriveParams& g = scenario_.palm;
  const double half_t = 0.5 * scenario_.body.palm_thickness_m;
  // The spring acts on the box centre (the centre of mass); targets are for the palm face.
  const Iso X_body = palm_body_->getWorldTransform();
  const Eigen::Vector3d p = X_body.translation();
  const Eigen::Vector3d p_target = cmd.X_target.translation() - cmd.X_target.linear().col(2) * half_t;
  const Eigen::Vector3d v = palm_body_->getLinearVelocity();
  const Eigen::Vector3d w = palm_body_->getAngularVelocity();

  Eigen::Vector3d f = g.stiffness_N_per_m * (p_target - p) + g.damping_Ns_per_m * (cmd.v_target - v);
  if (cmd.force_mode) {
    const Eigen::Vector3d& d = cmd.push_dir;
    f -= d * d.dot(f);  // no spring along the push direction: the force is commanded
    double f_d = cmd.push_force_N - g.damping_Ns_per_m * d.dot(v);
    const double travel = d.dot(p + X_body.linear().col(2) * half_t - cmd.push_anchor);
    if (travel > cmd.max_travel_m) f_d -= g.stiffness_N_per_m * (travel - cmd.max_travel_m);  // arm outstretched
    f += d * f_d;
  }
  f += cmd.extra_force_N;
  const bool relaxed = current_ >= 0 && current_ < static_cast<int>(scenario_.actions.size()) &&
                       (scenario_.actions[current_].kind == Kind::Release || scenario_.actions[current_].kind == Kind::Lower);
  const double max_force_N = relaxed ? std::min(g.max_force_N, kRelaxedArmMaxForce_N) : g.max_force_N;
  if (f.norm() > max_force_N) f *= max_force_N / f.norm();

  const Eigen::AngleAxisd err(cmd.X_target.linear() * X_body.linear().transpose());
  const Eigen::Vector3d tau =
      g.rot_stiffness_Nm_per_rad * err.angle() * err.axis() + g.rot_damping_Nms_per_rad * (cmd.w_target - w);
  palm_body_->setExtForce(f, Eigen::Vector3d::Zero(), false, true);
  palm_body_->setExtTorque(tau, false);
  truth_.X_WorldPalmTarget = cmd.X_target;
  truth_.push_force_command_N = cmd.force_mode ? cmd.push_force_N : cmd.extra_force_N.norm();
}

void SimulatedUser::poseBodyShapes() {
  const UserBodyParams& b = scenario_.body;
  const Iso& X_P = truth_.X_WorldPelvis;
  const double hip_z = 0.53 * b.height_m;
  const double shoulder_z = 0.82 * b.height_m;
  auto set = [&](int part, const Iso& X_World) {
    body_->getJoint(part)->setPositions(FreeJoint::convertToPositions(X_World));
  };
  Iso X_torso = Iso::Identity();
  X_torso.translation() << 0.0, 0.0, 0.5 * (hip_z + shoulder_z) + 0.03;
  set(kTorso, X_P * X_torso);
  set(kHead, truth_.X_WorldHead);
  const double leg_y = 0.5 * b.hip_width_m - b.leg_radius_m;
  for (const double side : {1.0, -1.0}) {
    const Eigen::Vector3d foot = X_P * Eigen::Vector3d(0.0, side * leg_y, b.leg_radius_m);
    const Eigen::Vector3d hip = X_P * Eigen::Vector3d(0.0, side * leg_y, hip_z);
    set(side > 0 ? kLegL : kLegR, segmentPose(foot, hip));
  }
  const Iso X_palm_r = X_WorldPalm();
  const Iso X_palm_l = X_P * X_PelvisRestPalm(false);
  Iso X_palm_l_box = X_palm_l;
  X_palm_l_box.translation() -= X_palm_l.linear().col(2) * (0.5 * b.palm_thickness_m);
  set(kPalmL, X_palm_l_box);
  for (const double side : {1.0, -1.0}) {
    const Iso& X_palm = side > 0 ? X_palm_l : X_palm_r;
    const Eigen::Vector3d S = X_P * Eigen::Vector3d(0.0, side * 0.5 * b.shoulder_width_m, shoulder_z);
    const Eigen::Vector3d W = X_palm.translation() - X_palm.linear().col(2) * (0.5 * b.palm_thickness_m) -
                              X_palm.linear().col(1) * (0.5 * b.palm_length_m);
    // Elbows point down and out, as a reaching person's do.
    const Eigen::Vector3d swivel = X_P.linear() * Eigen::Vector3d(-0.3, side * 0.6, -1.0);
    const Eigen::Vector3d E = elbowPosition(S, W, b.upper_arm_length_m, b.forearm_length_m, swivel);
    set(side > 0 ? kUpperArmL : kUpperArmR, segmentPose(S, E));
    BodyNode* forearm = body_->getBodyNode(side > 0 ? kForearmL : kForearmR);
    // Beyond arm's length (the user leans in) the forearm stretches to the wrist. A capsule's
    // cap reaches its radius past its cylinder's ends: the cylinder runs from the elbow (where
    // the upper arm's ends) to a radius short of the wrist, so the forearm's surface ends at the
    // wrist. (Its cylinder once ran to the wrist, and the cap, 36 mm at the average user's
    // radius, stuck through the palm box: the depth camera saw forearm where the palm is.)
    auto* capsule = static_cast<dart::dynamics::CapsuleShape*>(forearm->getShapeNode(0)->getShape().get());
    const double r = capsule->getRadius();
    const Eigen::Vector3d EW = W - E;
    const Eigen::Vector3d u = EW.norm() > 1e-9 ? Eigen::Vector3d(EW.normalized()) : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
    const double length = std::max(EW.norm() - r, 0.01);
    if (std::abs(capsule->getHeight() - length) > 1e-4) capsule->setHeight(length);
    set(side > 0 ? kForearmL : kForearmR, segmentPose(E, E + length * u));
    if (side < 0) {
      elbow_r_ = E;
      wrist_r_ = W;
    }
  }
}

Iso SimulatedUser::forearmPose(const Eigen::Vector3d& E, const Eigen::Vector3d& W) const {
  const Eigen::Vector3d d = E - W;
  const Eigen::Vector3d u = d.norm() > 1e-9 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
  Iso X = Iso::Identity();
  X.translation() = W + u * (scenario_.body.forearm_wrist_gap_m + 0.5 * forearm_capsule_length_m_);
  X.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), u).toRotationMatrix();
  return X;
}

void SimulatedUser::applyForearmDrive(const Eigen::Vector3d& E, const Eigen::Vector3d& W) {
  const Iso X_target = forearmPose(E, W);
  // Collidable while the arm is up (reach, push, hold, release, a door's push) and the palm is
  // not on the board: the arm that went through the wall is then in the way of a board that
  // comes late. Hanging, walking or lowering, it is like the rest of the body (which passes
  // through the arm: a human gets out of the way), and with the palm on the board the board is
  // where the hand is (the body's straight wrist would put the forearm into it).
  bool raised = false;
  if (current_ >= 0 && current_ < static_cast<int>(scenario_.actions.size())) {
    const Kind k = scenario_.actions[current_].kind;
    raised = k == Kind::Reach || k == Kind::Push || k == Kind::Hold || k == Kind::Release || k == Kind::PushDoor;
  }
  const bool collidable = raised && !truth_.in_contact;
  // The body node's flag, not its shapes' CollisionAspect: DART 6.12's constraint solver drops a
  // contact only for a body node that is not collidable (BodyNodeCollisionFilter); with the
  // shapes' flag alone the forearm collided all the time, and the robot sweeping past an arm
  // that was not raised at 0.7 m/s struck it (bench_haptic_controller's touch 22: a false
  // contact at speed).
  forearm_body_->setCollidable(collidable);
  if (!forearm_target_known_) {
    // The first step: the forearm starts where the body is posed, at rest.
    forearm_->getJoint(0)->setPositions(FreeJoint::convertToPositions(X_target));
    forearm_->getJoint(0)->setVelocities(Eigen::Vector6d::Zero());
    forearm_target_previous_ = X_target.translation();
    forearm_target_known_ = true;
  }
  const Eigen::Vector3d v_target = (X_target.translation() - forearm_target_previous_) / time_step_s_;
  forearm_target_previous_ = X_target.translation();
  const PalmDriveParams& g = scenario_.palm;
  const UserBodyParams& b = scenario_.body;
  // The palm's stiffness, and its damping ratio for the forearm's mass; the rotation gives the
  // capsule's ends the same stiffness (k (L / 2)^2).
  const double damping_Ns_per_m = g.damping_Ns_per_m * std::sqrt(b.forearm_mass_kg / b.palm_mass_kg);
  const double arm_m2 = 0.25 * forearm_capsule_length_m_ * forearm_capsule_length_m_;
  const Iso X = forearm_body_->getWorldTransform();
  Eigen::Vector3d f = g.stiffness_N_per_m * (X_target.translation() - X.translation()) +
                      damping_Ns_per_m * (v_target - forearm_body_->getLinearVelocity());
  if (f.norm() > kRelaxedArmMaxForce_N) f *= kRelaxedArmMaxForce_N / f.norm();
  const Eigen::Vector3d axis = X.linear().col(2);
  const Eigen::AngleAxisd err(Eigen::Quaterniond::FromTwoVectors(axis, X_target.linear().col(2)));
  // About the capsule's own axis it is symmetric: only the axis is driven (and damped).
  Eigen::Vector3d w = forearm_body_->getAngularVelocity();
  w -= axis * axis.dot(w);
  const Eigen::Vector3d tau =
      g.stiffness_N_per_m * arm_m2 * err.angle() * err.axis() - damping_Ns_per_m * arm_m2 * w;
  forearm_body_->setExtForce(f, Eigen::Vector3d::Zero(), false, true);
  forearm_body_->setExtTorque(tau, false);
}

void SimulatedUser::catchUp(double t_s) {
  int index = -1;
  const int n = static_cast<int>(scenario_.actions.size());
  if (t_s >= scenario_.duration_s()) {
    index = n;
  } else {
    for (int i = 0; i < n; ++i) {
      if (t_s >= scenario_.actions[i].start_s) index = i;
    }
  }
  while (current_ < index) beginAction(current_ + 1);
}

void SimulatedUser::command(UserAction action, double t_s) {
  const double end_s = scenario_.duration_s();
  if (action.kind == Kind::Walk) {
    throw std::invalid_argument("SimulatedUser::command: a walk cannot be commanded live (its duration follows from "
                                "where the pelvis starts in the file's timeline); turn, look, reach, push, hold, "
                                "release, push_door, lower and stand can");
  }
  if (!(std::isfinite(t_s) && t_s < end_s)) {
    throw std::invalid_argument("SimulatedUser::command: t = " + std::to_string(t_s) + " s is at or past the "
                                "scenario's end (" + std::to_string(end_s) + " s); lengthen its last stand");
  }
  const int n = static_cast<int>(scenario_.actions.size());
  if (current_ >= 0 && current_ < n && t_s < scenario_.actions[current_].start_s) {
    throw std::invalid_argument("SimulatedUser::command: t = " + std::to_string(t_s) +
                                " s is before the running action's start; commands go forward in time");
  }
  catchUp(t_s);
  if (current_ >= 0 && current_ < static_cast<int>(scenario_.actions.size())) {
    // Cut the running action at t_s: its end state (what beginAction carries over) becomes the
    // state now. updateBody and palmCommand of the last step hold the values at about t_s.
    UserAction& cur = scenario_.actions[current_];
    const double tau = t_s - cur.start_s;
    switch (cur.kind) {
      case Kind::Walk: cur.to_m.head<2>() = truth_.X_WorldPelvis.translation().head<2>(); break;
      case Kind::Turn: {
        const Eigen::Vector3d x = truth_.X_WorldPelvis.linear().col(0);
        cur.yaw_rad = std::atan2(x.y(), x.x());
        break;
      }
      case Kind::Look: look_target_head_ = head_now_; break;
      case Kind::Reach:
      case Kind::Release: palm_goal_ = truth_.X_WorldPalmTarget; break;
      case Kind::Push: cur.force_profile = {Eigen::Vector2d(0.0, profileAt(cur.force_profile, tau))}; break;
      case Kind::PushDoor: cur.sweep_rad *= minimumJerk(tau, cur.duration_s).s; break;
      case Kind::Lower:
        // Half-way down: the hand stays where it is (a hold there), not at the hip.
        palm_hold_ = truth_.X_WorldPalmTarget;
        palm_at_rest_ = false;
        cur.kind = Kind::Hold;
        break;
      case Kind::Stand:
      case Kind::Hold: break;
    }
    cur.duration_s = tau;
    scenario_.actions.resize(static_cast<std::size_t>(current_) + 1);
  } else {
    scenario_.actions.clear();  // before the first action: the file's timeline is replaced
    current_ = -1;
  }
  action.start_s = t_s;
  const double action_end_s = t_s + action.duration_s;
  scenario_.actions.push_back(action);
  if (action_end_s < end_s) {
    UserAction stand;
    stand.kind = Kind::Stand;
    stand.start_s = action_end_s;
    stand.duration_s = end_s - action_end_s;
    stand.line = action.line;
    scenario_.actions.push_back(stand);
  }
}

void SimulatedUser::preStep(double t_s) {
  const int n = static_cast<int>(scenario_.actions.size());
  catchUp(t_s);
  const int index = current_;
  updateBody(t_s);
  applyPalmDrive(palmCommand(t_s));
  poseBodyShapes();
  applyForearmDrive(elbow_r_, wrist_r_);
  truth_.t_s = t_s;
  truth_.action_index = index < n ? index : -1;
  if (index >= 0 && index < n) truth_.action = scenario_.actions[index].kind;
}

void SimulatedUser::postStep(const dart::simulation::World& world) {
  truth_.X_WorldPalm = X_WorldPalm();
  truth_.v_WorldPalm = palm_body_->getLinearVelocity();
  truth_.in_contact = false;
  truth_.f_World_onBoard.setZero();
  truth_.tau_World_onBoard.setZero();
  truth_.p_World_contact.setZero();
  truth_.f_World_onPalm_all.setZero();
  truth_.forearm_on_board = false;
  truth_.f_World_forearmOnBoard.setZero();
  // DART fills Contact::force (on bodyNode1, world frame) when it applies the contact impulses.
  const auto& contacts = world.getLastCollisionResult().getContacts();
  double weight = 0.0;
  Eigen::Vector3d p_sum = Eigen::Vector3d::Zero();
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> board_contacts;
  for (const auto& c : contacts) {
    const auto* s1 = c.collisionObject1->getShapeFrame()->asShapeNode();
    const auto* s2 = c.collisionObject2->getShapeFrame()->asShapeNode();
    if (!s1 || !s2) continue;
    const BodyNode* b1 = s1->getBodyNodePtr().get();
    const BodyNode* b2 = s2->getBodyNodePtr().get();
    if (b1 == forearm_body_ || b2 == forearm_body_) {
      const BodyNode* other = b1 == forearm_body_ ? b2 : b1;
      if (board_names_.count(other->getName())) {
        truth_.forearm_on_board = true;
        truth_.f_World_forearmOnBoard -= b1 == forearm_body_ ? c.force : Eigen::Vector3d(-c.force);
      }
      continue;
    }
    if (b1 != palm_body_ && b2 != palm_body_) continue;
    const Eigen::Vector3d f_onPalm = b1 == palm_body_ ? c.force : Eigen::Vector3d(-c.force);
    const BodyNode* other = b1 == palm_body_ ? b2 : b1;
    truth_.f_World_onPalm_all += f_onPalm;
    if (!board_names_.count(other->getName())) continue;
    truth_.in_contact = true;
    truth_.f_World_onBoard -= f_onPalm;
    const double w = f_onPalm.norm();
    p_sum += w * c.point;
    weight += w;
    board_contacts.emplace_back(c.point, -f_onPalm);
  }
  if (truth_.in_contact) {
    truth_.p_World_contact = weight > 0 ? Eigen::Vector3d(p_sum / weight) : board_contacts.front().first;
    for (const auto& [point, force] : board_contacts) {
      truth_.tau_World_onBoard += (point - truth_.p_World_contact).cross(force);
    }
  }
}

}  // namespace hwall::sim
