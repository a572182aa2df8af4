#include "hwall/sim/rig_world.hpp"

#include <dart/collision/CollisionFilter.hpp>
#include <dart/constraint/ConstraintSolver.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/Inertia.hpp>
#include <dart/dynamics/Joint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/WeldJoint.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>

#include "hwall/sim/rig_skeleton.hpp"
#include "hwall/sim/rig_world_fields.hpp"

namespace hwall::sim {
namespace {

constexpr int kArmJoints = 7;
// The brakes of a rigid joint: an implicit spring and damper (DART's joint spring) stiff
// enough that the arm's own weight deflects it by about 1e-4 rad (joint 2, about 60 N m).
constexpr double kBrakeStiffness_Nm_rad = 5e5;
constexpr double kBrakeDamping_Nm_s_rad = 2e3;
// Elastic joints: the largest omega dt of the fastest motor-spring-link mode at q0 the rig
// accepts (the shared explicit spring step goes unstable at 2; the mode moves with the pose).
constexpr double kMaxElasticOmegaDt = 1.0;
// Links lighter than this are frames (rig_skeleton gives them 1e-12 kg): never scaled.
constexpr double kFrameMassBelow_kg = 1e-9;

std::string numberText(double value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

// Checks every field against its range in the field list (rig_world_fields.hpp), so the
// ranges are written once: numbers, vectors element-wise (and one per joint or none), maps
// per value. Each problem names the field as the YAML file and the ROS parameters do.
struct FieldRangeCheck {
  std::vector<std::string>& problems;

  void check(const RigField& f, const std::string& name, double value) {
    if (inRange(f, value)) return;
    const std::string range = rangeText(f);
    problems.push_back(name + " = " + numberText(value) + " is out of range: it must be finite" +
                       (range.empty() ? "" : " and " + range) + " (" + f.doc + ")");
  }
  void operator()(const RigField& f, const double& value) { check(f, f.name, value); }
  void operator()(const RigField& f, const Eigen::VectorXd& values) {
    if (values.size() == 0) return;
    if (values.size() != kArmJoints) {
      problems.push_back(std::string(f.name) + " has " + std::to_string(values.size()) + " values; give " +
                         std::to_string(kArmJoints) + " (one per joint, iiwa_joint_1..7) or none");
      return;
    }
    for (Eigen::Index i = 0; i < values.size(); ++i) check(f, std::string(f.name) + "[" + std::to_string(i) + "]", values[i]);
  }
  void operator()(const RigField& f, const std::map<std::string, double>& values) {
    for (const auto& [key, value] : values) check(f, std::string(f.name) + "[" + key + "]", value);
  }
  // Any value of these is valid (urdf_path's emptiness is checked by hand).
  void operator()(const RigField&, const bool&) {}
  void operator()(const RigField&, const std::uint64_t&) {}
  void operator()(const RigField&, const std::string&) {}
};

RigWorldConfig validated(const RigWorldConfig& config) {
  const std::vector<std::string> problems = validateRigWorldConfig(config);
  if (!problems.empty()) {
    std::ostringstream message;
    message << "RigWorld: bad config:";
    for (const std::string& p : problems) message << "\n  " << p;
    throw std::invalid_argument(message.str());
  }
  return config;
}

Eigen::VectorXd orZeros(const Eigen::VectorXd& values) {
  return values.size() ? values : Eigen::VectorXd::Zero(kArmJoints);
}

void scaleMass(dart::dynamics::BodyNode* body, double factor) {
  dart::dynamics::Inertia inertia = body->getInertia();
  inertia.setMass(inertia.getMass() * factor);
  inertia.setMoment(inertia.getMoment() * factor);  // same shape, denser material
  body->setInertia(inertia);
}

// Floor and walls as boxes on one static body (one body: one collision filter entry).
dart::dynamics::SkeletonPtr makeRoom(const RoomConfig& room) {
  using namespace dart::dynamics;
  SkeletonPtr skeleton = Skeleton::create("room");
  BodyNode* body = skeleton->createJointAndBodyNodePair<WeldJoint>().second;
  body->setName("room");
  const double t = room.wall_thickness_m;
  const double length = room.x_max_m - room.x_min_m, x_mid = 0.5 * (room.x_min_m + room.x_max_m);
  auto add = [&](const char* name, const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
    auto* node = body->createShapeNodeWith<VisualAspect, CollisionAspect, DynamicsAspect>(
        std::make_shared<BoxShape>(size), std::string("room_") + name);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = centre;
    node->setRelativeTransform(X);
    node->getVisualAspect()->setColor(Eigen::Vector3d(0.8, 0.8, 0.75));
  };
  add("floor", {length + 2 * t, 2 * room.y_half_m + 2 * t, t}, {x_mid, 0.0, -0.5 * t});
  add("wall_back", {t, 2 * room.y_half_m, room.height_m}, {room.x_min_m - 0.5 * t, 0.0, 0.5 * room.height_m});
  add("wall_front", {t, 2 * room.y_half_m, room.height_m}, {room.x_max_m + 0.5 * t, 0.0, 0.5 * room.height_m});
  add("wall_left", {length, t, room.height_m}, {x_mid, room.y_half_m + 0.5 * t, 0.5 * room.height_m});
  add("wall_right", {length, t, room.height_m}, {x_mid, -room.y_half_m - 0.5 * t, 0.5 * room.height_m});
  skeleton->setMobile(false);
  return skeleton;
}

}  // namespace

std::vector<std::string> validateRigWorldConfig(const RigWorldConfig& config) {
  std::vector<std::string> problems;
  visitRigWorldFields(config, FieldRangeCheck{problems});
  // What the field list's ranges cannot say: relations, and the parameters it does not list.
  if (config.urdf_path.empty()) problems.push_back("urdf_path is empty; give the rig's URDF (description/hwall_rig.urdf)");
  if (!config.gravity_World_m_s2.allFinite()) problems.push_back("gravity_World_m_s2 must be finite");
  if (config.room.enabled) {
    const RoomConfig& r = config.room;
    if (!(std::isfinite(r.x_min_m) && std::isfinite(r.x_max_m) && r.x_min_m < -0.5 && r.x_max_m > 0.5)) {
      problems.push_back("room: x_min_m must be < -0.5 m and x_max_m > 0.5 m (the robot stands at the origin)");
    }
    if (!(std::isfinite(r.y_half_m) && r.y_half_m > 0.5)) problems.push_back("room.y_half_m must be > 0.5 m");
    if (!(std::isfinite(r.height_m) && r.height_m > 2.0)) problems.push_back("room.height_m must be > 2 m");
    if (!(std::isfinite(r.wall_thickness_m) && r.wall_thickness_m > 0.0)) {
      problems.push_back("room.wall_thickness_m must be > 0");
    }
  }
  // The realism parts: what must be given when a part is on, and relations between fields.
  const ElasticJointsConfig& e = config.elastic_joints;
  if (e.reported_position != "motor" && e.reported_position != "link") {
    problems.push_back("elastic_joints/reported_position = '" + e.reported_position +
                       "' must be 'motor' (the motor encoder over the gear ratio: what the iiwa reports) or 'link'");
  }
  if (e.enabled) {
    if (e.stiffness_Nm_rad.size() != kArmJoints) problems.push_back("elastic_joints/stiffness_Nm_rad: give 7 values when elastic_joints/enabled");
    if (e.motor_inertia_kg_m2.size() != kArmJoints) problems.push_back("elastic_joints/motor_inertia_kg_m2: give 7 values when elastic_joints/enabled");
  }
  if (config.safety.stop_category > 1) {
    problems.push_back("safety/stop_category = " + std::to_string(config.safety.stop_category) +
                       " must be 0 (STOP 0: brakes at once) or 1 (STOP 1: the drives brake, then the brakes)");
  }
  const CommandLinkConfig& l = config.command_link;
  if (l.enabled && !(l.delay_max_s >= l.delay_min_s)) {
    problems.push_back("command_link/delay_max_s must be >= command_link/delay_min_s");
  }
  // The sensor model's own check (what TorqueSensorModel refuses): it repeats the list's
  // torque_sensor/ ranges, so it reports only what the list let through (were the list ever
  // looser than the sensor, the rig would still refuse what the sensor cannot take).
  const bool sensor_reported = std::any_of(problems.begin(), problems.end(), [](const std::string& p) {
    return p.rfind("torque_sensor/", 0) == 0;
  });
  if (!sensor_reported) {
    for (const std::string& p : validateTorqueSensorConfig(config.torque_sensor, kArmJoints)) {
      problems.push_back("torque_sensor/" + p);
    }
  }
  return problems;
}

const char* toString(BrakeReason reason) {
  switch (reason) {
    case BrakeReason::kNone: return "released";
    case BrakeReason::kStartUp: return "start-up or reset: waiting for the first valid command";
    case BrakeReason::kCommandStale: return "no fresh command (the link lost or stopped): waiting for a valid command";
    case BrakeReason::kCommandRejected: return "a malformed command: waiting for a valid command";
    case BrakeReason::kSafetyStop: return "safety stop: waiting for releaseSafetyStop() and a valid command";
  }
  return "unknown";
}

const char* toString(CommandResult result) {
  switch (result) {
    case CommandResult::kAccepted: return "accepted";
    case CommandResult::kWrongSize: return "wrong number of joint torques";
    case CommandResult::kNotFinite: return "a joint torque is NaN or infinite";
  }
  return "unknown";
}

RigWorld::RigWorld(const RigWorldConfig& config)
    : config_(validated(config)),
      world_(dart::simulation::World::create("hwall_rig")),
      skeleton_(loadRigSkeleton(config.urdf_path)),
      link_(config.command_link, config.seed ^ 0x11f4c0ULL),
      sensor_(config.torque_sensor, static_cast<int>(skeleton_->getNumDofs()), config.seed ^ 0x5e9507ULL) {
  if (skeleton_->getNumDofs() != static_cast<std::size_t>(kArmJoints)) {
    throw std::runtime_error("RigWorld: URDF '" + config_.urdf_path + "' has " +
                             std::to_string(skeleton_->getNumDofs()) + " moving joints; the rig has " +
                             std::to_string(kArmJoints) + " (iiwa_joint_1..7)");
  }
  for (std::size_t i = 0; i < skeleton_->getNumDofs(); ++i) {
    const dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(i);
    arm_dofs_.push_back(i);
    joint_names_.push_back(dof->getJoint()->getName());
  }
  effort_limit_Nm_.resize(kArmJoints);
  const Eigen::VectorXd damping = orZeros(config_.joint_damping_Nm_s_rad);
  const Eigen::VectorXd friction = orZeros(config_.joint_coulomb_friction_Nm);
  for (int j = 0; j < kArmJoints; ++j) {
    dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
    effort_limit_Nm_[j] = dof->getForceUpperLimit();
    if (!(std::isfinite(effort_limit_Nm_[j]) && effort_limit_Nm_[j] > 0.0)) {
      throw std::runtime_error("RigWorld: joint " + joint_names_[j] + " of '" + config_.urdf_path +
                               "' has no finite effort limit; the URDF must give <limit effort=...>");
    }
    dof->setDampingCoefficient(damping[j]);
    dof->setCoulombFriction(friction[j]);
  }
  // Elastic joints: the friction acts on the motor (joint_elasticity.hpp); the link gets the
  // spring torque as its joint force, the damper's link-side part -D qdot as DART's implicit
  // joint damping (DART's joint spring stays off: implicit on the link side alone, it would
  // not be the torque the motor gets).
  elastic_ = config_.elastic_joints.enabled;
  report_motor_ = config_.elastic_joints.reported_position == "motor";
  viscous_ = damping;
  coulomb_ = friction;
  if (elastic_) {
    const ElasticJointsConfig& e = config_.elastic_joints;
    K_ = e.stiffness_Nm_rad;
    D_ = orZeros(e.damping_Nm_s_rad);
    B_apparent_ = e.motor_inertia_kg_m2 / (1.0 + e.torque_feedback_gain);
    for (int j = 0; j < kArmJoints; ++j) {
      dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
      dof->setCoulombFriction(0.0);
      dof->setDampingCoefficient(D_[j]);
      dof->setSpringStiffness(0.0);
    }
  }
  q_step_start_ = Eigen::VectorXd::Zero(kArmJoints);
  theta_ = Eigen::VectorXd::Zero(kArmJoints);
  thetadot_ = Eigen::VectorXd::Zero(kArmJoints);
  q_brake_ = Eigen::VectorXd::Zero(kArmJoints);
  tau_previous_Nm_ = Eigen::VectorXd::Zero(kArmJoints);
  tau_drive_Nm_ = Eigen::VectorXd::Zero(kArmJoints);
  // Cartesian velocity monitoring: the elbow, the flange and the tool's points, as a Sunrise
  // safety configuration monitors the flange and the tool's spheres.
  for (const char* name : {"iiwa_link_4", "iiwa_link_ee", "tool_link", "board_link", "panel"}) {
    if (const dart::dynamics::BodyNode* body = skeleton_->getBodyNode(name)) monitored_.push_back(body);
  }
  point_speeds_mps_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(monitored_.size()));

  for (const auto& [link, factor] : config_.link_mass_scale) {
    dart::dynamics::BodyNode* body = skeleton_->getBodyNode(link);
    if (body == nullptr) {
      throw std::invalid_argument("RigWorld: link_mass_scale names link '" + link +
                                  "', which the URDF does not have (links are e.g. iiwa_link_1..7, "
                                  "tool_link, board_link)");
    }
    scaleMass(body, factor);
  }
  if (config_.random_link_mass_error > 0.0) {
    std::mt19937_64 rng(config_.seed);
    std::uniform_real_distribution<double> factor(1.0 - config_.random_link_mass_error,
                                                  1.0 + config_.random_link_mass_error);
    for (std::size_t b = 0; b < skeleton_->getNumBodyNodes(); ++b) {
      dart::dynamics::BodyNode* body = skeleton_->getBodyNode(b);
      if (body->getMass() > kFrameMassBelow_kg) scaleMass(body, factor(rng));
    }
  }

  world_->setTimeStep(config_.time_step_s);
  world_->setGravity(config_.gravity_World_m_s2);
  skeleton_->setSelfCollisionCheck(config_.self_collision);
  // Neighbouring links overlap at their joints by construction (docs/robot_description.md).
  skeleton_->setAdjacentBodyCheck(false);
  world_->addSkeleton(skeleton_);
  auto filter = std::dynamic_pointer_cast<dart::collision::BodyNodeCollisionFilter>(
      world_->getConstraintSolver()->getCollisionOption().collisionFilter);
  if (!filter) {
    filter = std::make_shared<dart::collision::BodyNodeCollisionFilter>();
    world_->getConstraintSolver()->getCollisionOption().collisionFilter = filter;
  }
  // Link 7 and the tool touch at the flange but are not adjacent in the tree (the shape-less
  // flange frame iiwa_link_ee lies between them).
  filter->addBodyNodePairToBlackList(skeleton_->getBodyNode("iiwa_link_7"), skeleton_->getBodyNode("tool_link"));
  if (config_.room.enabled) {
    room_ = makeRoom(config_.room);
    world_->addSkeleton(room_);
    // The cart stands on the floor (and is welded to the world): their touching is no contact.
    filter->addBodyNodePairToBlackList(skeleton_->getBodyNode("cart"), room_->getBodyNode(0));
  }

  command_Nm_ = Eigen::VectorXd::Zero(kArmJoints);
  state_.q_rad = Eigen::VectorXd::Zero(kArmJoints);
  state_.qdot_rad_s = Eigen::VectorXd::Zero(kArmJoints);
  state_.tau_measured_Nm = Eigen::VectorXd::Zero(kArmJoints);
  state_.tau_transmitted_Nm = Eigen::VectorXd::Zero(kArmJoints);
  state_.tau_applied_Nm = Eigen::VectorXd::Zero(kArmJoints);
  state_.q_link_rad = Eigen::VectorXd::Zero(kArmJoints);
  state_.qdot_link_rad_s = Eigen::VectorXd::Zero(kArmJoints);
  state_.theta_motor_rad = Eigen::VectorXd::Zero(kArmJoints);
  state_.thetadot_motor_rad_s = Eigen::VectorXd::Zero(kArmJoints);
  reset(orZeros(config_.q0_rad));
  if (elastic_) {
    // The shared spring step is explicit in K: stable for omega dt < 2 at the fastest mode,
    // which moves with the pose (the links' mass matrix); keep a factor 2 at the start pose.
    const double omega_dt = fastestElasticMode_rad_s() * config_.time_step_s;
    if (!(omega_dt < kMaxElasticOmegaDt)) {
      throw std::invalid_argument(
          "RigWorld: elastic_joints too stiff for time_step_s = " + std::to_string(config_.time_step_s) +
          " s: the fastest motor-spring-link mode at q0 has omega dt = " + std::to_string(omega_dt) + " (at most " +
          std::to_string(kMaxElasticOmegaDt) +
          "; the step is unstable at 2): lower elastic_joints/stiffness_Nm_rad, raise motor_inertia_kg_m2 or "
          "shorten time_step_s");
    }
  }
}

double RigWorld::fastestElasticMode_rad_s() const {
  if (!elastic_) return 0.0;
  const Eigen::MatrixXd& M_all = skeleton_->getMassMatrix();
  Eigen::MatrixXd M(kArmJoints, kArmJoints);
  for (int a = 0; a < kArmJoints; ++a) {
    for (int b = 0; b < kArmJoints; ++b) {
      M(a, b) = M_all(static_cast<Eigen::Index>(arm_dofs_[a]), static_cast<Eigen::Index>(arm_dofs_[b]));
    }
  }
  return hwall::sim::fastestElasticMode_rad_s(M, K_, B_apparent_);
}

void RigWorld::reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad) {
  if (q_rad.size() != kArmJoints || !q_rad.allFinite()) {
    throw std::invalid_argument("RigWorld::reset: give " + std::to_string(kArmJoints) +
                                " finite joint positions, got " + std::to_string(q_rad.size()));
  }
  for (int j = 0; j < kArmJoints; ++j) {
    const dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
    if (q_rad[j] < dof->getPositionLowerLimit() || q_rad[j] > dof->getPositionUpperLimit()) {
      throw std::invalid_argument("RigWorld::reset: q[" + std::to_string(j) + "] = " + std::to_string(q_rad[j]) +
                                  " rad is outside the limits of " + joint_names_[j] + " [" +
                                  std::to_string(dof->getPositionLowerLimit()) + ", " +
                                  std::to_string(dof->getPositionUpperLimit()) + "]");
    }
  }
  for (int j = 0; j < kArmJoints; ++j) {
    skeleton_->setPosition(arm_dofs_[j], q_rad[j]);
    skeleton_->setVelocity(arm_dofs_[j], 0.0);
    skeleton_->setAcceleration(arm_dofs_[j], 0.0);
  }
  state_.time_s = world_->getTime();
  state_.q_rad = q_rad;
  state_.qdot_rad_s.setZero();
  state_.tau_transmitted_Nm.setZero();
  state_.tau_applied_Nm.setZero();
  state_.q_link_rad = q_rad;
  state_.qdot_link_rad_s.setZero();
  theta_ = q_rad;
  thetadot_.setZero();
  tau_previous_Nm_.setZero();
  if (elastic_) {
    // At rest on the springs: each spring carries the link's gravity torque, so the motors
    // stand deflected by g(q) / K from the links (and the sensors read the gravity torques).
    const Eigen::VectorXd g = skeleton_->getGravityForces();
    for (int j = 0; j < kArmJoints; ++j) {
      theta_[j] = q_rad[j] + g[static_cast<Eigen::Index>(arm_dofs_[j])] / K_[j];
      state_.tau_transmitted_Nm[j] = g[static_cast<Eigen::Index>(arm_dofs_[j])];
    }
    if (report_motor_) state_.q_rad = theta_;
  }
  state_.theta_motor_rad = theta_;
  state_.thetadot_motor_rad_s.setZero();
  state_.safety_stop = false;
  state_.safety_stopping = false;
  state_.safety_violation = SafetyCheck{};
  link_.clear();
  if (state_.brakes_engaged) releaseBrakes();  // re-engaged below, where the arm now is
  if (config_.brakes) {
    engageBrakes(BrakeReason::kStartUp);
  } else {
    state_.brakes_engaged = false;
    state_.brake_reason = BrakeReason::kNone;
  }
  sensor_.measure(state_.tau_transmitted_Nm, state_.tau_measured_Nm);
}

void RigWorld::engageBrakes(BrakeReason reason) {
  state_.brake_reason = reason;
  brake_command_count_ = command_count_;
  if (state_.brakes_engaged) return;
  state_.brakes_engaged = true;
  for (int j = 0; j < kArmJoints; ++j) q_brake_[j] = skeleton_->getPosition(arm_dofs_[j]);
  thetadot_.setZero();
}

void RigWorld::releaseBrakes() {
  state_.brakes_engaged = false;
  state_.brake_reason = BrakeReason::kNone;
  // The drives take over the load the brakes held (so that the rate limit starts from the
  // holding torque rather than from zero, and the arm does not sag at the release).
  tau_previous_Nm_ = state_.tau_transmitted_Nm;
  if (!elastic_) {
    for (int j = 0; j < kArmJoints; ++j) {
      dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
      dof->setSpringStiffness(0.0);
      dof->setDampingCoefficient(viscous_[j]);
    }
  }
}

bool RigWorld::releaseSafetyStop() {
  if (!state_.safety_stop || state_.safety_stopping) return false;
  state_.safety_stop = false;
  state_.safety_violation = SafetyCheck{};
  engageBrakes(BrakeReason::kStartUp);  // the brakes stay until the next valid command
  return true;
}

namespace {
CommandResult checkCommand(const Eigen::Ref<const Eigen::VectorXd>& tau_Nm) {
  if (tau_Nm.size() != kArmJoints) return CommandResult::kWrongSize;
  if (!tau_Nm.allFinite()) return CommandResult::kNotFinite;
  return CommandResult::kAccepted;
}
}  // namespace

CommandResult RigWorld::setJointTorqueCommand(const Eigen::Ref<const Eigen::VectorXd>& tau_Nm) {
  const CommandResult result = checkCommand(tau_Nm);
  if (config_.command_link.enabled) {
    link_.send(world_->getTime(), tau_Nm);
    return result;
  }
  command_time_s_ = world_->getTime();
  has_command_ = true;
  ++command_count_;
  command_valid_ = result == CommandResult::kAccepted;
  if (command_valid_) {
    command_Nm_ = tau_Nm;
  } else {
    command_Nm_.setZero();
  }
  return result;
}

void RigWorld::receiveCommands() {
  if (!config_.command_link.enabled) return;
  // The robot's servo reads its command half a cycle into the step: a packet delayed 1 to
  // 1.5 ms is used one step after it was sent, one delayed 1.5 to 2 ms two steps after.
  CommandPacket packet;
  if (!link_.receive(world_->getTime() + 0.5 * tick_s(), packet)) return;
  command_time_s_ = packet.sent_s;
  has_command_ = true;
  ++command_count_;
  command_valid_ = checkCommand(packet.tau_Nm) == CommandResult::kAccepted;
  if (command_valid_) {
    command_Nm_ = packet.tau_Nm;
  } else {
    command_Nm_.setZero();
  }
}

void RigWorld::applyExternalForce(const std::string& body_name, const Eigen::Vector3d& f_World_N,
                                  const Eigen::Vector3d& p_Body_m) {
  dart::dynamics::BodyNode* body = skeleton_->getBodyNode(body_name);
  if (body == nullptr) {
    throw std::invalid_argument("RigWorld::applyExternalForce: the rig has no link '" + body_name +
                                "' (e.g. board_link, panel, iiwa_link_1..7)");
  }
  body->addExtForce(f_World_N, p_Body_m, /*isForceLocal=*/false, /*isOffsetLocal=*/true);
}

const RigState& RigWorld::step() {
  receiveCommands();
  // The command is stale once its age reaches the timeout; a small epsilon keeps "age ==
  // timeout" from flipping with rounding of the accumulated sim time.
  const double age_s = world_->getTime() - command_time_s_;
  state_.command_stale = !has_command_ || age_s > config_.command_timeout_s + 1e-9;
  state_.command_age_s = has_command_ ? age_s : -1.0;
  state_.command_held = has_command_ && command_time_s_ == last_applied_command_time_s_;
  if (state_.command_held) ++state_.held_steps;
  last_applied_command_time_s_ = command_time_s_;
  if (!state_.safety_stop) {
    if (state_.brakes_engaged) {
      // Released by a valid, fresh command that arrived after the brakes engaged.
      if (command_count_ > brake_command_count_ && command_valid_ && !state_.command_stale) releaseBrakes();
    } else if (config_.brakes && state_.command_stale) {
      engageBrakes(BrakeReason::kCommandStale);
    } else if (config_.brakes && !command_valid_) {
      engageBrakes(BrakeReason::kCommandRejected);
    }
  }
  applyMotorTorques();
  world_->step(/*resetCommand=*/true);
  computeTransmittedTorques();
  updateMotorsAfterStep();
  sensor_.measure(state_.tau_transmitted_Nm, state_.tau_measured_Nm);
  state_.time_s = world_->getTime();
  for (int j = 0; j < kArmJoints; ++j) {
    state_.q_link_rad[j] = skeleton_->getPosition(arm_dofs_[j]);
    state_.qdot_link_rad_s[j] = skeleton_->getVelocity(arm_dofs_[j]);
  }
  if (elastic_) {
    state_.theta_motor_rad = theta_;
    state_.thetadot_motor_rad_s = thetadot_;
  } else {
    state_.theta_motor_rad = state_.q_link_rad;
    state_.thetadot_motor_rad_s = state_.qdot_link_rad_s;
  }
  const bool motor_side = elastic_ && report_motor_;
  state_.q_rad = motor_side ? state_.theta_motor_rad : state_.q_link_rad;
  state_.qdot_rad_s = motor_side ? state_.thetadot_motor_rad_s : state_.qdot_link_rad_s;
  const CommandLinkCounters& counters = link_.counters();
  state_.commands_sent = config_.command_link.enabled ? counters.sent : command_count_;
  state_.commands_delivered = config_.command_link.enabled ? counters.delivered : command_count_;
  state_.commands_lost = counters.lost;
  state_.commands_superseded = counters.superseded;
  monitorSafety();
  return state_;
}

void RigWorld::applyMotorTorques() {
  state_.command_clamped = false;
  state_.command_rate_limited = false;
  const double dt = tick_s();
  if (state_.safety_stopping) {
    // STOP 1: the drives brake the arm (gravity compensation and joint damping) to rest.
    const Eigen::VectorXd& g = skeleton_->getGravityForces();
    for (int j = 0; j < kArmJoints; ++j) {
      tau_drive_Nm_[j] = g[static_cast<Eigen::Index>(arm_dofs_[j])] -
                         config_.safety.stop1_damping_Nm_s_rad * skeleton_->getVelocity(arm_dofs_[j]);
    }
  } else {
    for (int j = 0; j < kArmJoints; ++j) {
      tau_drive_Nm_[j] = (state_.command_stale || state_.brakes_engaged) ? 0.0 : command_Nm_[j];
    }
  }
  const bool rate_limit = config_.torque_rate_limit_Nm_s.size() == kArmJoints;
  for (int j = 0; j < kArmJoints; ++j) {
    double tau = tau_drive_Nm_[j];
    if (std::abs(tau) > effort_limit_Nm_[j]) {
      tau = std::copysign(effort_limit_Nm_[j], tau);
      state_.command_clamped = true;
    }
    if (rate_limit && !state_.brakes_engaged) {
      const double max_change = config_.torque_rate_limit_Nm_s[j] * dt;
      const double change = tau - tau_previous_Nm_[j];
      if (std::abs(change) > max_change) {
        tau = tau_previous_Nm_[j] + std::copysign(max_change, change);
        state_.command_rate_limited = true;
      }
    }
    if (state_.brakes_engaged) tau = 0.0;  // the drives are off; the brakes hold
    tau_previous_Nm_[j] = tau;
    tau_drive_Nm_[j] = tau;
    state_.tau_applied_Nm[j] = tau;
    dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
    if (elastic_) {
      // The link feels the spring at the step's start and the damper's motor-side part (the
      // link-side part -D q-dot is DART's implicit joint damping); updateMotorsAfterStep gives
      // the motor the same torque.
      q_step_start_[j] = skeleton_->getPosition(arm_dofs_[j]);
      skeleton_->setForce(arm_dofs_[j], K_[j] * (theta_[j] - q_step_start_[j]) + D_[j] * thetadot_[j]);
    } else {
      if (state_.brakes_engaged) {
        // Rigid joints have no motor side: the brake is a stiff, damped implicit spring
        // holding the link where it engaged.
        dof->setRestPosition(q_brake_[j]);
        dof->setSpringStiffness(kBrakeStiffness_Nm_rad);
        dof->setDampingCoefficient(kBrakeDamping_Nm_s_rad);
      }
      skeleton_->setForce(arm_dofs_[j], tau);
    }
  }
}

void RigWorld::updateMotorsAfterStep() {
  if (!elastic_) return;
  const double dt = tick_s();
  for (int j = 0; j < kArmJoints; ++j) {
    const double q = skeleton_->getPosition(arm_dofs_[j]);
    const double qdot = skeleton_->getVelocity(arm_dofs_[j]);
    if (state_.brakes_engaged) {
      thetadot_[j] = 0.0;  // the brake sits on the motor shaft
    } else {
      // What the link got during the step (applyMotorTorques' joint force and DART's implicit
      // damping at the link's new velocity): the motor's reaction, the same torque.
      const double tau_step_Nm = springTorque_Nm(K_[j], D_[j], theta_[j], thetadot_[j], q_step_start_[j], qdot);
      MotorStep m{};
      m.thetadot_rad_s = thetadot_[j];
      m.tau_spring_Nm = tau_step_Nm;
      m.tau_drive_Nm = tau_drive_Nm_[j];
      m.inertia_kg_m2 = B_apparent_[j];
      m.viscous_Nm_s_rad = viscous_[j];
      m.coulomb_Nm = coulomb_[j];
      m.dt_s = dt;
      thetadot_[j] = motorVelocityAfterStep(m);
      theta_[j] += dt * thetadot_[j];
    }
    // The sensor reads the spring and damper at the sample (the state reported with it).
    state_.tau_transmitted_Nm[j] = springTorque_Nm(K_[j], D_[j], theta_[j], thetadot_[j], q, qdot);
  }
}

void RigWorld::monitorSafety() {
  if (!config_.safety.enabled) return;
  if (state_.safety_stopping) {
    double fastest = 0.0;
    for (int j = 0; j < kArmJoints; ++j) fastest = std::max(fastest, std::abs(state_.qdot_link_rad_s[j]));
    if (fastest < config_.safety.stop1_rest_speed_rad_s ||
        state_.time_s - stop_started_s_ >= config_.safety.stop1_max_duration_s - 1e-9) {
      state_.safety_stopping = false;
      engageBrakes(BrakeReason::kSafetyStop);
    }
    return;
  }
  if (state_.safety_stop) return;
  for (std::size_t p = 0; p < monitored_.size(); ++p) {
    point_speeds_mps_[static_cast<Eigen::Index>(p)] = monitored_[p]->getLinearVelocity().norm();
  }
  const SafetyCheck check = checkSafety(config_.safety, state_.tau_measured_Nm, point_speeds_mps_);
  if (check.reason == SafetyStopReason::kNone) return;
  state_.safety_stop = true;
  state_.safety_violation = check;
  stop_started_s_ = state_.time_s;
  if (config_.safety.stop_category == 0) {
    engageBrakes(BrakeReason::kSafetyStop);
  } else {
    state_.safety_stopping = true;
  }
}

void RigWorld::computeTransmittedTorques() {
  // Joint i's sensor sits between link i-1 and link i and measures the wrench the joint
  // transmits to link i, projected on the joint axis. DART keeps exactly that wrench per body
  // node (getBodyForce(): the spatial force from the parent through the parent joint, in the
  // child's frame), updated during the step by the forward dynamics and then by the
  // constraint impulses (contacts, joint limits, Coulomb friction). Projecting it on the
  // joint's motion subspace (the relative Jacobian, in the same child frame) gives the
  // torque about the axis: the motor torque minus damping and friction, plus any limit
  // reaction. tests/cpp/test_rig_world.cpp checks it against M qdd + c + g - J^T f.
  for (int j = 0; j < kArmJoints; ++j) {
    const dart::dynamics::DegreeOfFreedom* dof = skeleton_->getDof(arm_dofs_[j]);
    const dart::dynamics::Joint* joint = dof->getJoint();
    const dart::dynamics::BodyNode* child = joint->getChildBodyNode();
    const Eigen::Vector6d axis = joint->getRelativeJacobian().col(static_cast<Eigen::Index>(dof->getIndexInJoint()));
    state_.tau_transmitted_Nm[j] = axis.dot(child->getBodyForce());
  }
}

}  // namespace hwall::sim
