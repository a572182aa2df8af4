// Scenario files of the simulated user: plain structs and the YAML parser.
//
// A scenario is a body (sizes), a palm drive (spring-damper gains), a start pose on the floor
// and a list of actions run one after the other. Every action has a fixed duration known when
// the file is parsed (a walk's follows from its distance and speed), so the timeline is
// deterministic; what the palm actually does (meets the board, meets empty air) is physics.
// Format and semantics: docs/simulated_user_and_camera.md. Example: scenarios/*.yaml.
#pragma once

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace hwall::sim {

// Sizes of the user's body of primitives (metres, kilograms). Defaults: a 1.75 m adult.
struct UserBodyParams {
  double height_m = 1.75;           // floor to top of head
  double shoulder_width_m = 0.40;   // between the shoulder joints
  double torso_depth_m = 0.22;      // front to back
  double hip_width_m = 0.32;
  double head_radius_m = 0.10;
  double upper_arm_length_m = 0.30;
  double forearm_length_m = 0.27;   // elbow to wrist
  double arm_radius_m = 0.045;      // upper arm; the forearm is 0.8 of it
  double leg_radius_m = 0.07;
  double palm_length_m = 0.10;      // wrist to fingertips of the flat palm box
  double palm_width_m = 0.085;
  double palm_thickness_m = 0.025;
  double palm_mass_kg = 0.45;       // hand mass that the spring-damper moves
  // The active forearm's collision body (user.hpp): its mass (a forearm is about 1.6 % of the
  // body's mass, 1.1 kg at 70 kg) and how far from the wrist it begins (the heel of the hand:
  // the wrist sits behind the palm box's mid-plane, which the body's wrist point does not).
  double forearm_mass_kg = 1.1;
  double forearm_wrist_gap_m = 0.01;
};

// Spring-damper that drives the palm toward its scripted target (translation and rotation).
// Quasi-static contact force = stiffness * (target - palm); during a push the force along the
// push direction is commanded directly (see UserAction::Kind::Push).
struct PalmDriveParams {
  double stiffness_N_per_m = 600.0;
  double damping_Ns_per_m = 40.0;
  double rot_stiffness_Nm_per_rad = 8.0;
  double rot_damping_Nms_per_rad = 0.15;
  double max_force_N = 300.0;  // a human arm does not push harder than this (ISO/TS 15066 transient: 280 N)
};

struct UserStartPose {
  double x_m = 2.0;  // pelvis on the floor, world frame
  double y_m = 0.0;
  double yaw_rad = 3.14159265358979323846;  // facing -x: toward the robot
};

// One action of the timeline. Which fields matter depends on `kind`; all are in the world
// frame unless said otherwise.
struct UserAction {
  enum class Kind {
    Stand,     // duration_s: nothing moves
    Walk,      // to_m (x, y; z ignored), speed_mps -> duration_s; minimum-jerk along the line
    Turn,      // yaw_rad (absolute heading), duration_s
    Look,      // to_m: a point the head turns to look at, duration_s
    Reach,     // to_m: palm centre target, palm_normal (unit, out of the palm), duration_s
    Push,      // force_profile (t_s, N) along direction (unit); max_travel_m; duration_s = last t
    Hold,      // duration_s: keep the palm where it is and the last push force
    Release,   // distance_m back along the palm normal, duration_s; push force drops to zero
    PushDoor,  // hinge_m (a point on the door's vertical hinge), sweep_rad, force_N, duration_s
    Lower,     // duration_s: the palm returns to its resting pose beside the hip
  };
  Kind kind = Kind::Stand;
  double start_s = 0.0;     // filled by the parser: sum of the previous durations
  double duration_s = 0.0;
  Eigen::Vector3d to_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d palm_normal = Eigen::Vector3d::UnitX();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  Eigen::Vector3d hinge_m = Eigen::Vector3d::Zero();
  double speed_mps = 1.4;
  double yaw_rad = 0.0;
  double sweep_rad = 0.0;
  double force_N = 0.0;
  double distance_m = 0.15;
  double max_travel_m = 0.10;
  std::vector<Eigen::Vector2d> force_profile;  // (t_s from the push start, force N), t increasing
  int line = 0;  // 1-based line in the file, for messages
};

const char* toString(UserAction::Kind kind);

struct Scenario {
  std::string name;  // file name or "<string>"
  UserBodyParams body;
  PalmDriveParams palm;
  UserStartPose start;
  std::vector<UserAction> actions;
  double duration_s() const {
    return actions.empty() ? 0.0 : actions.back().start_s + actions.back().duration_s;
  }
};

// Thrown for every problem in a scenario file; what() reads "FILE:LINE: problem (fix)".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(const std::string& file, int line, const std::string& problem);
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

// Human reaches last 0.4-1.0 s (reference/iiwa7_r800.md); a reach outside that range is
// rejected unless the action says `allow_any_duration: true`.
constexpr double kHumanReachMin_s = 0.4;
constexpr double kHumanReachMax_s = 1.0;

Scenario parseScenarioFile(const std::string& path);
// `source_name` stands for the file in error messages.
Scenario parseScenarioString(const std::string& yaml_text, const std::string& source_name = "<string>");

}  // namespace hwall::sim
