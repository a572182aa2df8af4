// The scripted stand-in for the VR side: which virtual wall or door the simulated user is
// going for, and where the hand will land on it, as the haptic target the controller takes
// (hwall::control::HapticTarget, base frame).
//
// A session (sessions/*.yaml) pairs a scenario of the simulated user (scenarios/*.yaml) with
// the virtual walls and doors of the scene. Each session target is active during some of the
// scenario's actions (indices into its action list: the user looks at a wall, reaches for it,
// pushes, lets go); outside them the target is NONE. While a target is active, the predicted
// contact point is computed from the user's palm (position and velocity, base frame) and
// where the user looks (head position and gaze direction):
//   - the palm's extrapolation: when the palm moves toward the target's plane faster than
//     min_approach_speed_mps and would reach it within max_lookahead_s, the straight line
//     along its velocity meets the plane (a human reach is a nearly straight minimum-jerk
//     line, so this hits the reach's goal long before the hand gets there);
//   - the gaze's point: where the gaze ray meets the plane in front of the user, within
//     max_gaze_distance_m (people look at what they are about to touch: the board can set
//     off during the look, before the reach, and the eyes rest on the goal while the hand's
//     extrapolation still wanders by a centimetre as the palm turns);
//   - each counts only when it lies within aim_margin_m of the wall's extent;
//   - both count: the gaze's point, unless the hand is headed more than gaze_agreement_m
//     away from it (the user reaches elsewhere than they look): then the hand's;
//   - neither: the last prediction made for this target (a hand slowing down at the end of
//     its reach, a glance elsewhere), or, when there is none yet, the palm's orthogonal
//     projection onto the plane;
//   - then clamped to the wall's extent (width and height range, when the session gives
//     them; a door's leaf always has one: from near its hinge to near its free edge).
// The aim test keeps a hand that merely moves along with the walking user (or a gaze that
// sweeps across the plane while the head turns) from sending the board somewhere useless.
// A new prediction replaces the current contact point only when it lies more than
// deadband_m away: the board goes to a point and waits there instead of re-planning for
// every millimetre of tracking jitter.
// Once the palm is within latch_distance_m of the plane (or behind it: a door swung open,
// a hand that met empty air) the contact point is latched, so the board does not chase the
// hand while it pushes; the latch opens when the palm is back unlatch_distance_m in front.
//
// Frames: the session file is written in the world frame like the scenario (robot at the
// origin facing +x, user area along +x, floor z = 0); the targets produced are in the robot
// base frame, p_Base = p_World - p_WorldBase (the base sits p_WorldBase above the floor, not
// rotated). Yaws are of the wall's user-facing normal n = (cos yaw, sin yaw, 0).
//
// Session file (example: sessions/demo.yaml):
//   name: demo                                  # optional
//   scenario: ../scenarios/session_demo.yaml    # the simulated user's script, relative to this file
//   base_in_world_m: [0.0, 0.0, 0.84]           # optional; the robot base's origin in the world
//   end_margin_s: 1.0                           # optional; the session ends this long after the scenario
//   prediction: {min_approach_speed_mps: 0.15, max_lookahead_s: 2.0, max_gaze_distance_m: 3.0,
//                gaze_agreement_m: 0.1, aim_margin_m: 0.05, deadband_m: 0.005,
//                latch_distance_m: 0.02, unlatch_distance_m: 0.06, leaf_margin_m: 0.1}  # optional
//   targets:
//     - {id: 1, kind: wall, actions: [2, 3, 4, 5, 6], yaw_deg: 0,
//        point_m: [0.85, 0.1, 1.25],            # a point on the wall (or d_m: n.p in the base frame)
//        width_m: 0.6, height_range_m: [1.0, 1.5]}   # optional extent: width centred on point_m
//     - {id: 5, kind: door, actions: [9, 10, 11], yaw_deg: 0, point_m: [0.85, 0.1, 1.2],
//        hinge_m: [0.85, -0.25], width_m: 0.8, stiffness_N_per_m: 200, damping_Ns_per_m: 20,
//        height_range_m: [0.9, 1.6]}            # door: leaf from the hinge through point_m
// The session file is the one place that names the scenario: session.launch passes only the
// session, and the simulator and the target source both resolve `scenario` with
// parseSessionFile (relative to the session file), so any folder layout works.
// Every problem is a SessionError "FILE:LINE: problem (fix)", a missing `scenario` or one
// that names no file included.
//
// Use (the target source node): parse the session and its scenario once, construct a
// ScriptedTargetSource, then per observation of the user update(...). No allocation after construction.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/sim/scenario.hpp"

namespace hwall::sim {

struct PredictionParams {
  double min_approach_speed_mps = 0.15;  // slower than this toward the plane: project instead
  double max_lookahead_s = 2.0;          // farther ahead in time than this: project instead
  double max_gaze_distance_m = 3.0;      // a gaze that meets the plane farther away is ignored
  double gaze_agreement_m = 0.10;        // hand headed farther from the gaze's point: the hand wins
  double aim_margin_m = 0.05;            // hand or gaze aimed farther outside the extent: ignored
  double deadband_m = 0.005;             // predictions closer than this to the current point: ignored
  double latch_distance_m = 0.02;        // palm this close to the plane (or behind it): latch
  double unlatch_distance_m = 0.06;      // palm back this far in front of the plane: unlatch
  double leaf_margin_m = 0.10;           // a door contact stays this far inside the leaf's ends
};

struct SessionTarget {
  enum class Kind { kWall, kDoor };
  std::uint32_t id = 0;             // > 0, unique in the session: the HapticTarget's target_id
  Kind kind = Kind::kWall;
  std::vector<int> actions;         // scenario action indices (0-based) during which it is active
  double yaw_rad = 0.0;             // of the user-facing normal, base (= world) frame
  double d_m = 0.0;                 // plane n . p = d, base frame
  // Extent on the plane, in plane coordinates (s = t . p_Base, z = p_Base.z), base frame;
  // +-inf where unbounded. A door's s range is its leaf (minus leaf_margin_m at both ends).
  double s_min_m = -std::numeric_limits<double>::infinity();
  double s_max_m = std::numeric_limits<double>::infinity();
  double z_min_m = -std::numeric_limits<double>::infinity();
  double z_max_m = std::numeric_limits<double>::infinity();
  // Door only, base frame:
  Eigen::Vector3d p_BaseHinge_m = Eigen::Vector3d::Zero();  // z = 0 of the base: any point of the axis
  double door_width_m = 0.0;
  double door_stiffness_N_per_m = 0.0;
  double door_damping_Ns_per_m = 0.0;
  int line = 0;                     // 1-based line in the session file, for messages
};

struct Session {
  std::string name;                 // the file's name field, or the file path
  std::string file;                 // where it was read from ("<string>" for text)
  std::string scenario_path;        // resolved against the session file's folder
  Eigen::Vector3d p_WorldBase_m = Eigen::Vector3d(0.0, 0.0, 0.84);
  double end_margin_s = 1.0;
  PredictionParams prediction;
  std::vector<SessionTarget> targets;
};

// Thrown for every problem in a session file; what() reads "FILE:LINE: problem (fix)".
class SessionError : public std::runtime_error {
 public:
  SessionError(const std::string& file, int line, const std::string& problem);
};

// Also checks that the scenario it names is a file (relative paths: against the session's folder).
Session parseSessionFile(const std::string& path);
// `source_name` stands for the file in messages; a relative scenario path is resolved
// against `base_dir` (empty: left as written); the scenario file is not looked for.
Session parseSessionString(const std::string& yaml_text, const std::string& source_name = "<string>",
                           const std::string& base_dir = "");

// The user as the VR side's tracking sees them, base frame.
struct UserObservation {
  double t_s = 0.0;                 // scenario time (the simulator's time)
  Eigen::Vector3d p_BasePalm_m = Eigen::Vector3d::Zero();    // centre of the palm's touching face
  Eigen::Vector3d v_BasePalm_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BaseHead_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d gaze_Base = Eigen::Vector3d::Zero();       // unit gaze direction; zero: unknown
};

// Contact point predicted on a session target's plane from one observation (see the top of
// this file; the source adds the memory of the last prediction and the latch).
struct ContactPrediction {
  enum class From { kPalm, kGaze, kProjection };
  From from = From::kProjection;
  Eigen::Vector3d p_BaseContact_m = Eigen::Vector3d::Zero();  // clamped to the extent
};
ContactPrediction predictContactPoint(const SessionTarget& target, const PredictionParams& params,
                                      const UserObservation& user);

class ScriptedTargetSource {
 public:
  // Checks the session against the scenario (throws SessionError naming the session file,
  // the target's line and the fix): action indices within the scenario, no action claimed
  // by two targets.
  ScriptedTargetSource(Session session, const Scenario& scenario);

  // The target for this observation: kind NONE (target_id 0) while no session target is
  // active. Times must not go backwards (an earlier time restarts the timeline search).
  const control::HapticTarget& update(const UserObservation& user);

  const control::HapticTarget& target() const { return target_; }
  int activeTargetIndex() const { return active_; }  // into session().targets, -1: none
  int actionIndex() const { return action_; }         // scenario action at the last update, -1: none
  bool contactLatched() const { return latched_; }
  const Session& session() const { return session_; }
  double scenarioDuration_s() const { return scenario_duration_s_; }
  // When the session is over: the scenario's end plus the session's end margin.
  double sessionDuration_s() const { return scenario_duration_s_ + session_.end_margin_s; }

 private:
  int actionAt(double t_s) const;

  Session session_;
  std::vector<double> action_start_s_;   // per scenario action
  std::vector<int> target_of_action_;    // per scenario action: session target index or -1
  double scenario_duration_s_ = 0.0;
  control::HapticTarget target_;
  int active_ = -1;
  int action_ = -1;
  bool latched_ = false;
  bool aimed_ = false;  // a palm or gaze prediction was made for the active target
  Eigen::Vector3d p_BaseContact_m_ = Eigen::Vector3d::Zero();  // the current (or latched) point
};

// Palm velocity from positions alone (the simulator's truth carries poses, not velocities):
// backward difference over the newest sample and the newest one at least window_s older,
// from a fixed ring of samples. Zero until two samples are in. No allocation.
class FiniteDifferenceVelocity {
 public:
  static constexpr int kCapacity = 128;
  explicit FiniteDifferenceVelocity(double window_s = 0.02);
  void reset() { count_ = 0; }
  // A sample not later than the last one restarts the history (time went back).
  const Eigen::Vector3d& update(double t_s, const Eigen::Vector3d& p_m);
  const Eigen::Vector3d& velocity() const { return v_mps_; }

 private:
  double window_s_;
  std::array<double, kCapacity> t_s_{};
  std::array<Eigen::Vector3d, kCapacity> p_m_{};
  int newest_ = -1;
  int count_ = 0;
  Eigen::Vector3d v_mps_ = Eigen::Vector3d::Zero();
};

}  // namespace hwall::sim
