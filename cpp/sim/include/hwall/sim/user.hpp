// The simulated user: a body of primitives moved by a scenario (hwall/sim/scenario.hpp), with
// one palm that is a real dynamic body in the DART world.
//
// Three skeletons are added to the world:
// - "<prefix>_body": torso, head, legs, upper arms, forearms and the idle (left) palm. Not
//   mobile, visual shapes only (no collision, no dynamics): the camera sees them; the arm
//   passes through them (a human gets out of the way; the evaluation reads the truth instead).
//   Each forearm is a capsule from the elbow whose cap ends at the wrist (the middle of the
//   palm box's wrist-side face): nothing of it is inside the palm.
// - "<prefix>_forearm": the active (right) forearm's collision body, a free-floating tapered
//   capsule (a row of overlapping spheres, half the arm's radius at the wrist, 0.8 of it at the
//   elbow: DART's FCL detector has no capsule) with collision and dynamics, no visual shape (the body's forearm is the one seen), gravity
//   off, from forearm_wrist_gap_m past the wrist to the elbow. Each step a spring-damper with
//   the palm's drive stiffness (and its damping ratio for the forearm's mass) pulls it toward
//   the posed forearm, so a board that comes late and slides toward a palm that went through
//   the wall meets the arm in its way (before, it slid through the forearm and in front of
//   the hand, and the release pulled it from behind: the soak's SAFE_STOPs). Its drive pushes
//   with at most 40 N (a relaxed arm gives way). It collides only while the arm is up (reach,
//   push, hold, release, a door's push) and the palm is not on the board: hanging, walking or
//   lowering it passes through things as the rest of the body does, and with the palm on the
//   board the body's straight wrist would put it into the board. It does not collide with the
//   palm (a filter pair); the truth reports its contacts with the board apart.
// - "<prefix>_palm": the active (right) palm, a free-floating box with collision and
//   dynamics, gravity off (the arm carries the hand's weight). Each step a spring-damper
//   pulls it toward its scripted target (and, while pushing, a commanded force pushes it
//   along the push direction), so the force on the board comes from DART's contact solver
//   and from how the board moves; if the board is not where the hand goes, the hand meets
//   empty air and stops at the push's travel limit.
//
// Palm frame ("palm"): origin at the centre of the touching surface, z = palm normal (out of
// the palm, toward what it pushes), y = along the fingers, x = y cross z.
// Pelvis frame: on the floor between the feet, x = facing direction, z up.
//
// Use (G's world loop), at a physics step dt:
//   SimulatedUser user(parseScenarioFile(path));
//   user.addTo(world);
//   loop: user.preStep(world.getTime()); world.step(); user.postStep(world);
#pragma once

#include <dart/dynamics/Skeleton.hpp>
#include <dart/simulation/World.hpp>

#include <Eigen/Geometry>

#include <set>
#include <string>

#include "hwall/sim/scenario.hpp"

namespace hwall::sim {

// Ground truth of the user, world frame (for /hwall/sim/truth; evaluation only).
struct UserTruth {
  double t_s = 0.0;
  int action_index = -1;  // -1 before the first action starts or after the last ends
  UserAction::Kind action = UserAction::Kind::Stand;
  Eigen::Isometry3d X_WorldPelvis = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_WorldHead = Eigen::Isometry3d::Identity();  // x = gaze direction
  Eigen::Isometry3d X_WorldPalm = Eigen::Isometry3d::Identity();  // actual palm (see above)
  Eigen::Vector3d v_WorldPalm = Eigen::Vector3d::Zero();
  Eigen::Isometry3d X_WorldPalmTarget = Eigen::Isometry3d::Identity();  // what the script asks
  double push_force_command_N = 0.0;  // commanded force along the push direction
  // Contact between the palm and the board bodies (board_body_names), from the last step:
  bool in_contact = false;
  Eigen::Vector3d f_World_onBoard = Eigen::Vector3d::Zero();  // N, force the palm exerts on the board
  Eigen::Vector3d p_World_contact = Eigen::Vector3d::Zero();  // centre of pressure (valid if in_contact)
  Eigen::Vector3d tau_World_onBoard = Eigen::Vector3d::Zero();  // Nm, about p_World_contact
  // Total force of any contact on the palm (board, arm links, floor...), world frame.
  Eigen::Vector3d f_World_onPalm_all = Eigen::Vector3d::Zero();
  // Contact between the forearm's collision body and the board bodies, from the last step.
  bool forearm_on_board = false;
  Eigen::Vector3d f_World_forearmOnBoard = Eigen::Vector3d::Zero();  // N, force the forearm exerts on the board
};

class SimulatedUser {
 public:
  explicit SimulatedUser(Scenario scenario, std::string name_prefix = "user");
  // One user owns its two skeletons: a copy would drive the same palm twice.
  SimulatedUser(const SimulatedUser&) = delete;
  SimulatedUser& operator=(const SimulatedUser&) = delete;
  SimulatedUser(SimulatedUser&&) = default;
  SimulatedUser& operator=(SimulatedUser&&) = default;

  // Bodies whose contact with the palm counts as "the board" in the truth (default: the
  // rig's board_link). Other contacts still push the palm; they show in f_World_onPalm_all.
  void setBoardBodyNames(std::set<std::string> names) { board_names_ = std::move(names); }

  // Adds the two skeletons to the world and puts the user at the start pose. The world's
  // time step must be <= 2 ms (the palm's explicit spring-damper; throws otherwise).
  void addTo(dart::simulation::World& world);

  // Before each world.step(): poses the body for time t_s (the world's time) and sets the
  // palm's drive force and torque (external force, cleared by world.step()).
  void preStep(double t_s);
  // After each world.step(): reads the palm's contacts for the truth.
  void postStep(const dart::simulation::World& world);

  // Live goals (a virtual user that follows the VR side, hwall_py/vr/virtual_user.py): starts
  // `action` at t_s, cutting the running action short where the body is at t_s (the pelvis,
  // the head and the palm's target keep their values there; a push keeps its force) and
  // dropping the actions scheduled after it. The timeline's end stays where it was (a stand
  // fills the time up to it) unless the action runs past it. `action.start_s` is ignored.
  // Throws std::invalid_argument for a walk (its timeline state, where the pelvis starts, is
  // the file's) and for t_s before the running action's start or at or past the end.
  void command(UserAction action, double t_s);

  bool finished(double t_s) const { return t_s >= scenario_.duration_s(); }
  const Scenario& scenario() const { return scenario_; }
  const UserTruth& truth() const { return truth_; }
  const dart::dynamics::SkeletonPtr& bodySkeleton() const { return body_; }
  const dart::dynamics::SkeletonPtr& palmSkeleton() const { return palm_; }
  dart::dynamics::BodyNode* palmBody() const { return palm_body_; }
  const dart::dynamics::SkeletonPtr& forearmSkeleton() const { return forearm_; }
  dart::dynamics::BodyNode* forearmBody() const { return forearm_body_; }

  // Rest pose of the active palm beside the right hip, in the pelvis frame.
  Eigen::Isometry3d X_PelvisRestPalm(bool right = true) const;

 private:
  struct PalmCommand {
    Eigen::Isometry3d X_target = Eigen::Isometry3d::Identity();
    Eigen::Vector3d v_target = Eigen::Vector3d::Zero();
    Eigen::Vector3d w_target = Eigen::Vector3d::Zero();
    bool force_mode = false;  // push: force along push_dir instead of the spring
    Eigen::Vector3d push_dir = Eigen::Vector3d::UnitX();
    double push_force_N = 0.0;
    Eigen::Vector3d push_anchor = Eigen::Vector3d::Zero();  // travel measured from here along push_dir
    double max_travel_m = 0.1;
    Eigen::Vector3d extra_force_N = Eigen::Vector3d::Zero();  // feed-forward (door push)
  };

  void beginAction(int index);
  void catchUp(double t_s);
  void updateBody(double t_s);
  PalmCommand palmCommand(double t_s) const;
  void applyPalmDrive(const PalmCommand& cmd);
  void poseBodyShapes();
  // The forearm's collision body toward the posed forearm (poseBodyShapes' right elbow and
  // wrist): its drive force and torque for the coming step.
  void applyForearmDrive(const Eigen::Vector3d& p_WorldElbow, const Eigen::Vector3d& p_WorldWrist);
  // The pose of the forearm's collision capsule (z along the forearm) for that elbow and wrist.
  Eigen::Isometry3d forearmPose(const Eigen::Vector3d& p_WorldElbow, const Eigen::Vector3d& p_WorldWrist) const;
  Eigen::Isometry3d X_WorldPalm() const;

  Scenario scenario_;
  std::string prefix_;
  std::set<std::string> board_names_{"board_link"};
  dart::dynamics::SkeletonPtr body_;
  dart::dynamics::SkeletonPtr palm_;
  dart::dynamics::BodyNode* palm_body_ = nullptr;
  dart::dynamics::SkeletonPtr forearm_;
  dart::dynamics::BodyNode* forearm_body_ = nullptr;
  double forearm_capsule_length_m_ = 0.0;
  Eigen::Vector3d forearm_target_previous_ = Eigen::Vector3d::Zero();
  bool forearm_target_known_ = false;
  Eigen::Vector3d elbow_r_ = Eigen::Vector3d::Zero();  // the posed right elbow and wrist (poseBodyShapes)
  Eigen::Vector3d wrist_r_ = Eigen::Vector3d::Zero();
  double time_step_s_ = 1e-3;

  // Timeline state, captured at the start of each action.
  int current_ = -1;
  double pelvis_yaw_rad_ = 0.0;
  Eigen::Vector2d pelvis_xy_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d action_start_xy_ = Eigen::Vector2d::Zero();
  double action_start_yaw_ = 0.0;
  Eigen::Vector2d head_yaw_pitch_ = Eigen::Vector2d::Zero();  // relative to the torso
  Eigen::Vector2d head_now_ = Eigen::Vector2d::Zero();        // this step's, mid-look too
  Eigen::Vector2d action_start_head_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d look_target_head_ = Eigen::Vector2d::Zero();
  bool palm_at_rest_ = true;                                      // target follows the pelvis
  Eigen::Isometry3d palm_start_ = Eigen::Isometry3d::Identity();  // world, at action start
  Eigen::Isometry3d palm_goal_ = Eigen::Isometry3d::Identity();   // world
  Eigen::Isometry3d palm_hold_ = Eigen::Isometry3d::Identity();   // world target when idle
  // Push state carried into hold and release.
  bool pushing_ = false;
  Eigen::Vector3d push_dir_ = Eigen::Vector3d::UnitX();
  Eigen::Vector3d push_anchor_ = Eigen::Vector3d::Zero();
  double push_force_N_ = 0.0;
  double max_travel_m_ = 0.1;
  Eigen::Vector3d door_extra_ = Eigen::Vector3d::Zero();

  UserTruth truth_;
};

}  // namespace hwall::sim
