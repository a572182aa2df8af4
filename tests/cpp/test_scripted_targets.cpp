// The scripted stand-in for the VR side: session files parse (and bad ones are rejected
// naming the file, line and fix); the contact point is predicted from the gaze and by
// extrapolating the palm to the wall (exact for a straight minimum-jerk reach, long before
// the hand arrives), projected otherwise, clamped to the wall's extent or the door's leaf,
// held within a deadband and latched while the hand is on the wall; targets follow the
// scenario's timeline.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "hwall/sim/minimum_jerk.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/scripted_targets.hpp"

namespace {

using hwall::control::HapticTarget;
using hwall::control::TargetKind;
using hwall::sim::FiniteDifferenceVelocity;
using hwall::sim::UserObservation;
using hwall::sim::ScriptedTargetSource;
using hwall::sim::Session;
using hwall::sim::SessionError;
using hwall::sim::SessionTarget;

constexpr double kDeg = M_PI / 180.0;
const std::string kSource = HWALL_SOURCE_DIR;

// A two-action-per-target scenario: stand, reach (wall 1), push, stand, reach (door 2), stand.
const char* kScenario = R"(
start: {x_m: 1.5, y_m: 0.0, yaw_deg: 180}
actions:
  - stand: {duration_s: 1.0}
  - reach: {to: [0.85, 0.1, 1.25], duration_s: 0.8}
  - push: {force_N: 10.0, duration_s: 1.0}
  - stand: {duration_s: 1.0}
  - reach: {to: [0.85, 0.1, 1.2], duration_s: 0.8}
  - stand: {duration_s: 1.0}
)";

const char* kSession = R"(
name: unit
scenario: user.yaml
targets:
  - {id: 7, kind: wall, actions: [1, 2], yaw_deg: 0, point_m: [0.85, 0.1, 1.25],
     width_m: 0.6, height_range_m: [1.0, 1.5]}
  - {id: 9, kind: door, actions: [4], yaw_deg: 0, point_m: [0.85, 0.1, 1.2],
     hinge_m: [0.85, -0.25], width_m: 0.8, stiffness_N_per_m: 150, damping_Ns_per_m: 20}
)";

Session unitSession() { return hwall::sim::parseSessionString(kSession, "unit.yaml", "/some/dir"); }
hwall::sim::Scenario unitScenario() { return hwall::sim::parseScenarioString(kScenario, "user.yaml"); }

// A wall of yaw `yaw_deg` through p (base frame), unbounded.
SessionTarget wall(double yaw_deg, const Eigen::Vector3d& p_Base) {
  SessionTarget t;
  t.yaw_rad = yaw_deg * kDeg;
  t.d_m = Eigen::Vector3d(std::cos(t.yaw_rad), std::sin(t.yaw_rad), 0.0).dot(p_Base);
  return t;
}

// The prediction for a palm at p moving at v, with a gaze when given.
Eigen::Vector3d predict(const SessionTarget& target, const hwall::sim::PredictionParams& params,
                        const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                        const Eigen::Vector3d& head = Eigen::Vector3d::Zero(),
                        const Eigen::Vector3d& gaze = Eigen::Vector3d::Zero()) {
  UserObservation user;
  user.p_BasePalm_m = p;
  user.v_BasePalm_mps = v;
  user.p_BaseHead_m = head;
  user.gaze_Base = gaze;
  return hwall::sim::predictContactPoint(target, params, user).p_BaseContact_m;
}

std::string errorOf(const std::string& session_text) {
  try {
    hwall::sim::parseSessionString(session_text, "bad.yaml");
  } catch (const SessionError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SessionFile, ParsesIntoBaseFrameTargets) {
  const Session s = unitSession();
  EXPECT_EQ(s.name, "unit");
  EXPECT_EQ(s.scenario_path, "/some/dir/user.yaml");  // relative to the session file
  EXPECT_TRUE(s.p_WorldBase_m.isApprox(Eigen::Vector3d(0, 0, 0.84)));
  ASSERT_EQ(s.targets.size(), 2u);
  const SessionTarget& w = s.targets[0];
  EXPECT_EQ(w.id, 7u);
  EXPECT_EQ(w.kind, SessionTarget::Kind::kWall);
  EXPECT_EQ(w.actions, (std::vector<int>{1, 2}));
  EXPECT_DOUBLE_EQ(w.d_m, 0.85);
  // Yaw 0: t = (0, 1, 0), so s = y; heights move down by the base's 0.84 m.
  EXPECT_NEAR(w.s_min_m, 0.1 - 0.3, 1e-12);
  EXPECT_NEAR(w.s_max_m, 0.1 + 0.3, 1e-12);
  EXPECT_NEAR(w.z_min_m, 1.0 - 0.84, 1e-12);
  EXPECT_NEAR(w.z_max_m, 1.5 - 0.84, 1e-12);
  EXPECT_EQ(w.line, 5);
  const SessionTarget& d = s.targets[1];
  EXPECT_EQ(d.kind, SessionTarget::Kind::kDoor);
  EXPECT_TRUE(d.p_BaseHinge_m.isApprox(Eigen::Vector3d(0.85, -0.25, 0.0)));
  // The leaf runs from the hinge (s = -0.25) through point_m (s = 0.1): toward +s, inside
  // both ends by the default leaf margin of 0.1 m.
  EXPECT_NEAR(d.s_min_m, -0.25 + 0.1, 1e-12);
  EXPECT_NEAR(d.s_max_m, -0.25 + 0.8 - 0.1, 1e-12);
  EXPECT_TRUE(std::isinf(d.z_min_m) && std::isinf(d.z_max_m));
  EXPECT_DOUBLE_EQ(d.door_stiffness_N_per_m, 150.0);
  EXPECT_DOUBLE_EQ(d.door_damping_Ns_per_m, 20.0);
}

TEST(SessionFile, TurnedWallPlaneAndDistanceForm) {
  const Session s = hwall::sim::parseSessionString(R"(
scenario: /abs/user.yaml
base_in_world_m: [0.1, 0.0, 0.5]
targets:
  - {id: 1, kind: wall, actions: [0], yaw_deg: 30, point_m: [0.85, 0.25, 1.4], width_m: 0.4}
  - {id: 2, kind: wall, actions: [1], yaw_deg: -45, d_m: 0.7}
)",
                                                   "turned.yaml", "/ignored");
  EXPECT_EQ(s.scenario_path, "/abs/user.yaml");  // absolute paths stay
  const double g = 30 * kDeg;
  const Eigen::Vector3d p_Base(0.75, 0.25, 0.9);  // world minus the base's position
  EXPECT_NEAR(s.targets[0].d_m, std::cos(g) * p_Base.x() + std::sin(g) * p_Base.y(), 1e-12);
  const double s_centre = -std::sin(g) * p_Base.x() + std::cos(g) * p_Base.y();
  EXPECT_NEAR(s.targets[0].s_min_m, s_centre - 0.2, 1e-12);
  EXPECT_NEAR(s.targets[1].d_m, 0.7, 1e-12);
  EXPECT_NEAR(s.targets[1].yaw_rad, -45 * kDeg, 1e-12);
}

TEST(SessionFile, ShippedSessionsMatchTheirScenarios) {
  for (const char* name : {"demo", "short"}) {
    const Session s = hwall::sim::parseSessionFile(kSource + "/sessions/" + name + ".yaml");
    EXPECT_EQ(s.scenario_path, kSource + "/scenarios/session_" + name + ".yaml");  // normalised
    const hwall::sim::Scenario scenario = hwall::sim::parseScenarioFile(s.scenario_path);
    const ScriptedTargetSource source(s, scenario);  // action indices in range, no overlap
    EXPECT_GE(s.targets.size(), 2u) << name;
    // Every target lasts through the user's release: the hand leaves before the target goes.
    for (const SessionTarget& t : s.targets) {
      bool released = false;
      for (const int a : t.actions) {
        released = released || scenario.actions[static_cast<std::size_t>(a)].kind == hwall::sim::UserAction::Kind::Release;
      }
      EXPECT_TRUE(released) << name << " target " << t.id;
    }
  }
  const double demo_s = hwall::sim::parseScenarioFile(kSource + "/scenarios/session_demo.yaml").duration_s();
  const double short_s = hwall::sim::parseScenarioFile(kSource + "/scenarios/session_short.yaml").duration_s();
  EXPECT_LT(demo_s, 90.0);
  EXPECT_LT(short_s, 25.0);
}

TEST(SessionFile, BadFilesNameTheProblem) {
  const std::string ok = "scenario: u.yaml\ntargets:\n";
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wal, actions: [0], yaw_deg: 0, d_m: 0.8}").find(
                "bad.yaml:3: target 1: unknown kind 'wal' (known: wall, door)"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8, colour: red}")
                .find("unknown field 'colour'"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0}").find("missing the wall plane"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 1, point_m: [1, 0, 1]}")
                .find("either by 'point_m' or by 'd_m'"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8, width_m: 0.5}")
                .find("give 'point_m' too"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 0, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8}").find("'id' must be"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8}\n"
                         "  - {id: 1, kind: wall, actions: [1], yaw_deg: 0, d_m: 0.8}")
                .find("bad.yaml:4: target id 1 is used twice"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [], yaw_deg: 0, d_m: 0.8}").find("non-empty list"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [-1], yaw_deg: 0, d_m: 0.8}").find("whole numbers >= 0"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: .nan, d_m: 0.8}").find("finite number"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8, height_range_m: [1.5, 1.0]}")
                .find("top > bottom"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 1, kind: wall, actions: [0], yaw_deg: 0, d_m: 0.8, hinge_m: [0, 0]}")
                .find("'hinge_m' is for doors"),
            std::string::npos);
  const std::string door = "  - {id: 2, kind: door, actions: [0], yaw_deg: 0, point_m: [0.85, 0.1, 1.2], "
                           "stiffness_N_per_m: 100, damping_Ns_per_m: 10, ";
  EXPECT_NE(errorOf(ok + door + "hinge_m: [0.9, -0.25], width_m: 0.8}").find("the hinge is 0.05 m off"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + door + "hinge_m: [0.85, -0.25], width_m: 0.15}").find("leaves no room"),
            std::string::npos);
  EXPECT_NE(errorOf(ok + "  - {id: 2, kind: door, actions: [0], yaw_deg: 0, d_m: 0.85, hinge_m: [0.85, 0], "
                         "width_m: 0.8, stiffness_N_per_m: 100, damping_Ns_per_m: 10}")
                .find("a door needs 'point_m'"),
            std::string::npos);
  const std::string soft_door = "  - {id: 2, kind: door, actions: [0], yaw_deg: 0, point_m: [0.85, 0.1, 1.2], "
                                "hinge_m: [0.85, -0.25], width_m: 0.8, damping_Ns_per_m: 10, stiffness_N_per_m: ";
  EXPECT_NE(errorOf(ok + soft_door + "-1}").find("'stiffness_N_per_m' must be > 0 (got -1)"), std::string::npos);
  EXPECT_NE(errorOf(ok + soft_door + "stiff}").find("must be a number (got 'stiff')"), std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml\nprediction: {latch_distance_m: 0.05, unlatch_distance_m: 0.03}\ntargets: []")
                .find("must be larger than 'latch_distance_m'"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml\nprediction: {deadband_m: -0.01}\ntargets: []").find("'deadband_m' must be >= 0"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml\nprediction: {deadband: 0.01}\ntargets: []").find("unknown field 'deadband'"),
            std::string::npos);
  EXPECT_NE(errorOf("targets: []").find("missing 'scenario'"), std::string::npos);
  EXPECT_NE(errorOf("targets: []").find("relative to this file"), std::string::npos);  // the fix
  EXPECT_NE(errorOf("scenario: [a, b]\ntargets: []").find("'scenario' must be the path of a scenario file"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml").find("missing 'targets'"), std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml\ntargets: [").find("bad.yaml:"), std::string::npos);
  EXPECT_NE(errorOf("scenario: u.yaml\ntargets: [").find("not valid YAML"), std::string::npos);
  try {
    hwall::sim::parseSessionFile("/nonexistent/session.yaml");
    FAIL() << "a missing file must throw";
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/session.yaml:0: cannot open the session file"),
              std::string::npos);
  }
}

// A new user's layout: a session and its scenario side by side in a folder of their own, the
// scenario under a name of its own. The session file alone names it (session.launch passes
// nothing else), so the parser must resolve it from there, and refuse a bad one clearly.
class SessionInItsOwnFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("hwall_session_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::filesystem::path path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }
  std::string errorOf(const std::string& session_path) const {
    try {
      hwall::sim::parseSessionFile(session_path);
    } catch (const SessionError& e) {
      return e.what();
    }
    return "";
  }
  std::filesystem::path dir_;
};

TEST_F(SessionInItsOwnFolder, ScenarioResolvedBesideTheSessionFile) {
  const std::string scenario_path = write("my_user_walks.yaml", kScenario);
  std::string text = kSession;
  text.replace(text.find("user.yaml"), 9, "my_user_walks.yaml");
  const std::string session_path = write("my_session.yaml", text);
  const Session s = hwall::sim::parseSessionFile(session_path);
  EXPECT_EQ(s.scenario_path, scenario_path);
  const hwall::sim::Scenario scenario = hwall::sim::parseScenarioFile(s.scenario_path);
  const ScriptedTargetSource source(s, scenario);
  EXPECT_EQ(source.session().targets.size(), 2u);
  // From a subfolder, and through "..": normalised, still beside the session's folder.
  std::filesystem::create_directories(dir_ / "sessions");
  text = kSession;
  text.replace(text.find("user.yaml"), 9, "../my_user_walks.yaml");
  EXPECT_EQ(hwall::sim::parseSessionFile(write("sessions/nested.yaml", text)).scenario_path, scenario_path);
}

TEST_F(SessionInItsOwnFolder, SessionInTheWorkingDirectory) {
  write("here_user.yaml", kScenario);
  std::string text = kSession;
  text.replace(text.find("user.yaml"), 9, "here_user.yaml");
  write("here.yaml", text);
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir_);
  const Session s = hwall::sim::parseSessionFile("here.yaml");  // no folder in the path
  std::filesystem::current_path(cwd);
  EXPECT_EQ(s.scenario_path, "here_user.yaml");
  EXPECT_TRUE(std::filesystem::exists(dir_ / s.scenario_path));
}

TEST_F(SessionInItsOwnFolder, MissingOrBadScenarioNamesTheFileAndTheFix) {
  std::string text = kSession;
  text.replace(text.find("user.yaml"), 9, "absent.yaml");
  const std::string absent = write("absent_scenario.yaml", text);
  const std::string error = errorOf(absent);
  EXPECT_NE(error.find(absent + ":3: scenario 'absent.yaml' (" + (dir_ / "absent.yaml").string() + ") is not a file"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("relative to this session file"), std::string::npos) << error;
  const std::string none = write("no_scenario.yaml", "name: x\ntargets: []\n");
  EXPECT_NE(errorOf(none).find(none + ":1: missing 'scenario'"), std::string::npos) << errorOf(none);
  const std::string folder = write("folder_scenario.yaml", "scenario: .\ntargets: []\n");
  EXPECT_NE(errorOf(folder).find("is not a file"), std::string::npos) << errorOf(folder);
}

TEST(SessionFile, TargetsMustFitTheScenario) {
  const hwall::sim::Scenario scenario = unitScenario();  // 6 actions
  Session s = unitSession();
  s.targets[1].actions = {4, 6};
  try {
    ScriptedTargetSource source(s, scenario);
    FAIL() << "an action past the scenario's end must throw";
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("unit.yaml:7: target 9: action index 6 is past the end of scenario"),
              std::string::npos)
        << e.what();
  }
  s.targets[1].actions = {2, 4};
  try {
    ScriptedTargetSource source(s, scenario);
    FAIL() << "an action of two targets must throw";
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("action 2 (push) already belongs to target 7"), std::string::npos) << e.what();
  }
}

TEST(Prediction, ExtrapolationHitsAStraightMinimumJerkReachEarly) {
  // A reach from beside the hip to a goal on a wall turned 30 deg (base frame).
  const Eigen::Vector3d goal(0.75, 0.2, 0.5);
  const Eigen::Vector3d start(1.3, 0.45, 0.0);
  const SessionTarget t = wall(30.0, goal);
  const hwall::sim::PredictionParams params;
  const double T = 0.8;
  for (int i = 1; i < 80; ++i) {
    const double time = i * 0.01;
    const auto m = hwall::sim::minimumJerk<3>(start, goal, time, T);
    const Eigen::Vector3d p = predict(t, params, m.p, m.v);
    if (time >= 0.2 * T - 1e-9 && time <= 0.9 * T + 1e-9) {
      // From the first fifth of the reach (the palm has covered 6 % of the way: the approach
      // speed is past 0.15 m/s and the plane within the 2 s look-ahead) until the hand
      // slows down at the end, the straight line extrapolates onto the goal.
      EXPECT_LT((p - goal).norm(), 1e-9) << "t = " << time;
    } else {
      // Otherwise the projection: never farther from the goal than the hand itself.
      EXPECT_LE((p - goal).norm(), (m.p - goal).norm() + 1e-12) << "t = " << time;
    }
  }
  // At the start, the projection of the hand, not the goal.
  const auto early = hwall::sim::minimumJerk<3>(start, goal, 0.05 * T, T);
  EXPECT_GT((predict(t, params, early.p, early.v) - goal).norm(), 0.1);
}

TEST(Prediction, ProjectsWhenSlowAwayOrFarAhead) {
  const SessionTarget t = wall(0.0, Eigen::Vector3d(0.85, 0, 0));
  const hwall::sim::PredictionParams params;  // 0.15 m/s, 2 s
  const Eigen::Vector3d p(1.35, 0.2, 0.1);
  const Eigen::Vector3d projection(0.85, 0.2, 0.1);
  const Eigen::Vector3d lateral(0.0, 0.3, 0.2);
  // At rest, slow, moving away: the projection.
  EXPECT_TRUE(predict(t, params, p, Eigen::Vector3d::Zero()).isApprox(projection));
  EXPECT_TRUE(predict(t, params, p, Eigen::Vector3d(-0.1, 0, 0) + lateral).isApprox(projection));
  EXPECT_TRUE(predict(t, params, p, Eigen::Vector3d(0.5, 0, 0) + lateral).isApprox(projection));
  // Toward it at 0.2 m/s, 0.5 m away: 2.5 s ahead, beyond the 2 s look-ahead.
  EXPECT_TRUE(predict(t, params, p, Eigen::Vector3d(-0.2, 0, 0) + lateral).isApprox(projection));
  // At 1 m/s: 0.5 s ahead, extrapolated.
  const Eigen::Vector3d ahead = predict(t, params, p, Eigen::Vector3d(-1.0, 0, 0) + lateral);
  EXPECT_TRUE(ahead.isApprox(projection + 0.5 * lateral)) << ahead.transpose();
  // Behind the plane (a hand through an open door or into empty air): the projection.
  const Eigen::Vector3d behind(0.7, 0.1, 0.3);
  EXPECT_TRUE(predict(t, params, behind, Eigen::Vector3d(-1, 0, 0))
                  .isApprox(Eigen::Vector3d(0.85, 0.1, 0.3)));
}

TEST(Prediction, GazeBeforeTheHandMoves) {
  const Eigen::Vector3d goal(0.85, 0.1, 0.41);
  const SessionTarget t = wall(0.0, goal);
  const hwall::sim::PredictionParams params;  // gaze up to 3 m
  const Eigen::Vector3d rest(1.35, 0.3, 0.0);  // the hand resting beside the hip
  const Eigen::Vector3d head(1.35, 0.0, 0.81);
  const Eigen::Vector3d at_goal = (goal - head).normalized();
  // The user looks at the goal, the hand still at rest: the gaze's point.
  EXPECT_TRUE(predict(t, params, rest, Eigen::Vector3d::Zero(), head, at_goal).isApprox(goal));
  // Looking away from the wall, along it, or with no gaze: the hand's projection.
  const Eigen::Vector3d projection(0.85, 0.3, 0.0);
  EXPECT_TRUE(predict(t, params, rest, Eigen::Vector3d::Zero(), head, -at_goal).isApprox(projection));
  EXPECT_TRUE(predict(t, params, rest, Eigen::Vector3d::Zero(), head, Eigen::Vector3d::UnitY()).isApprox(projection));
  EXPECT_TRUE(predict(t, params, rest, Eigen::Vector3d::Zero(), head).isApprox(projection));
  // A gaze that grazes the wall 4 m away: ignored.
  const Eigen::Vector3d grazing = Eigen::Vector3d(-0.5, std::sqrt(16.0 - 0.25), 0.0).normalized();
  EXPECT_TRUE(predict(t, params, rest, Eigen::Vector3d::Zero(), head, grazing).isApprox(projection));
  // A hand headed for another spot than the eyes (more than 10 cm away): the hand wins.
  const Eigen::Vector3d elsewhere(0.85, -0.2, 0.3);
  const Eigen::Vector3d v = (elsewhere - rest) / 0.5;
  EXPECT_TRUE(predict(t, params, rest, v, head, at_goal).isApprox(elsewhere));
  // Headed for a point 3 cm off the gaze's (the extrapolation's drift): the gaze stays.
  const Eigen::Vector3d near_goal = goal + Eigen::Vector3d(0.0, 0.03, 0.0);
  EXPECT_TRUE(predict(t, params, rest, (near_goal - rest) / 0.5, head, at_goal).isApprox(goal));
  // No gaze on the wall: the hand.
  EXPECT_TRUE(predict(t, params, rest, (near_goal - rest) / 0.5, head, -at_goal).isApprox(near_goal));
}

TEST(Prediction, AHandOrGazeAimedOffTheWallIsNotFollowed) {
  const Session s = unitSession();
  const SessionTarget& w = s.targets[0];  // s in [-0.2, 0.4], z in [0.16, 0.66] (base)
  const Eigen::Vector3d rest(1.35, 0.3, 0.0);
  const Eigen::Vector3d projection(0.85, 0.3, 0.16);  // clamped to the bottom edge
  // The resting hand carried toward the wall by a walk: aimed 16 cm below the wall.
  EXPECT_TRUE(predict(w, s.prediction, rest, Eigen::Vector3d(-0.8, 0, 0)).isApprox(projection));
  // A gaze over the top of the wall (at head height, 15 cm above it).
  const Eigen::Vector3d head(1.35, 0.0, 0.81);
  EXPECT_TRUE(predict(w, s.prediction, rest, Eigen::Vector3d::Zero(), head, -Eigen::Vector3d::UnitX())
                  .isApprox(projection));
  // Within the 5 cm margin: followed, then clamped onto the wall.
  const Eigen::Vector3d just_above(0.85, 0.0, 0.69);
  EXPECT_TRUE(predict(w, s.prediction, rest, Eigen::Vector3d::Zero(), head, (just_above - head).normalized())
                  .isApprox(Eigen::Vector3d(0.85, 0.0, 0.66)));
  const hwall::sim::UserObservation walking{0.0, rest, Eigen::Vector3d(-0.8, 0, 0), head, Eigen::Vector3d::Zero()};
  EXPECT_EQ(hwall::sim::predictContactPoint(w, s.prediction, walking).from,
            hwall::sim::ContactPrediction::From::kProjection);
}

TEST(Prediction, ClampedToTheWallAndTheDoorLeaf) {
  const Session s = unitSession();
  const SessionTarget& w = s.targets[0];  // s in [-0.2, 0.4], z in [0.16, 0.66] (base)
  const hwall::sim::PredictionParams& params = s.prediction;
  const Eigen::Vector3d rest(1.35, 0.55, 0.0);  // a hand resting beside the hip, right of the wall
  const Eigen::Vector3d p = predict(w, params, rest, Eigen::Vector3d::Zero());
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.85, 0.4, 1.0 - 0.84))) << p.transpose();
  const SessionTarget& d = s.targets[1];  // leaf s in [-0.15, 0.45], no height limit
  EXPECT_TRUE(predict(d, params, Eigen::Vector3d(1.2, -0.4, 0.3), Eigen::Vector3d::Zero())
                  .isApprox(Eigen::Vector3d(0.85, -0.15, 0.3)));
  EXPECT_TRUE(predict(d, params, Eigen::Vector3d(1.2, 0.9, 0.3), Eigen::Vector3d::Zero())
                  .isApprox(Eigen::Vector3d(0.85, 0.45, 0.3)));
  // A leaf on the other side of its hinge clamps the other way.
  const Session mirrored = hwall::sim::parseSessionString(R"(
scenario: u.yaml
targets:
  - {id: 1, kind: door, actions: [0], yaw_deg: 0, point_m: [0.85, -0.1, 1.2], hinge_m: [0.85, 0.3],
     width_m: 0.6, stiffness_N_per_m: 100, damping_Ns_per_m: 10}
)");
  EXPECT_NEAR(mirrored.targets[0].s_min_m, 0.3 - 0.6 + 0.1, 1e-12);
  EXPECT_NEAR(mirrored.targets[0].s_max_m, 0.3 - 0.1, 1e-12);
}

TEST(TargetSource, FollowsTheTimelineAndLatchesOnContact) {
  const hwall::sim::Scenario scenario = unitScenario();  // starts 0, 1, 1.8, 2.8, 3.8, 4.6; ends 5.6
  ScriptedTargetSource source(unitSession(), scenario);
  EXPECT_DOUBLE_EQ(source.scenarioDuration_s(), 5.6);
  EXPECT_DOUBLE_EQ(source.sessionDuration_s(), 5.6 + 1.0);
  UserObservation user;
  user.p_BasePalm_m = Eigen::Vector3d(1.35, 0.1, 0.2);

  user.t_s = 0.5;  // stand: no target
  const HapticTarget& none = source.update(user);
  EXPECT_EQ(none.kind, TargetKind::kNone);
  EXPECT_EQ(none.target_id, 0u);
  EXPECT_EQ(source.actionIndex(), 0);
  EXPECT_EQ(source.activeTargetIndex(), -1);

  user.t_s = 1.2;  // reach: wall 7, the palm moving toward it at 1 m/s, 0.5 m away
  user.v_BasePalm_mps = Eigen::Vector3d(-1.0, 0.0, 0.4);
  HapticTarget t = source.update(user);
  EXPECT_EQ(t.kind, TargetKind::kStaticWall);
  EXPECT_EQ(t.target_id, 7u);
  EXPECT_EQ(t.sample_index, -1);
  EXPECT_DOUBLE_EQ(t.wall_yaw_rad, 0.0);
  EXPECT_TRUE(t.p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.4)));
  EXPECT_FALSE(source.contactLatched());

  // The hand arrives (1 cm in front, slowing down): latched at the last prediction.
  user.t_s = 1.7;
  user.p_BasePalm_m = Eigen::Vector3d(0.86, 0.1, 0.41);
  user.v_BasePalm_mps = Eigen::Vector3d(-0.05, 0.0, 0.0);
  t = source.update(user);
  EXPECT_TRUE(source.contactLatched());
  EXPECT_TRUE(t.p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.4)));
  // Pushing into the board (behind the plane, sliding sideways): the point stays.
  user.t_s = 2.0;
  EXPECT_EQ(source.actionIndex(), 1);
  user.p_BasePalm_m = Eigen::Vector3d(0.84, 0.13, 0.42);
  t = source.update(user);
  EXPECT_EQ(source.actionIndex(), 2);  // push: still wall 7
  EXPECT_TRUE(t.p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.4)));
  // Back 4 cm: still latched (hysteresis); back 7 cm: unlatched, but a hand at rest says
  // nothing new (its projection does not replace what the hand aimed at)...
  user.t_s = 2.5;
  user.p_BasePalm_m = Eigen::Vector3d(0.89, 0.2, 0.3);
  user.v_BasePalm_mps.setZero();
  EXPECT_TRUE(source.update(user).p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.4)));
  user.p_BasePalm_m = Eigen::Vector3d(0.92, 0.2, 0.3);
  EXPECT_TRUE(source.update(user).p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.4)));
  EXPECT_FALSE(source.contactLatched());
  // ... until the user looks at another spot of the wall.
  user.p_BaseHead_m = Eigen::Vector3d(1.35, 0.0, 0.8);
  user.gaze_Base = (Eigen::Vector3d(0.85, -0.1, 0.5) - user.p_BaseHead_m).normalized();
  EXPECT_TRUE(source.update(user).p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, -0.1, 0.5)));
  user.gaze_Base.setZero();

  // A prediction within the 5 mm deadband of the current point does not replace it.
  user.gaze_Base = (Eigen::Vector3d(0.85, -0.1 + 0.004, 0.5) - user.p_BaseHead_m).normalized();
  EXPECT_TRUE(source.update(user).p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, -0.1, 0.5)));
  user.gaze_Base = (Eigen::Vector3d(0.85, -0.1 + 0.006, 0.5) - user.p_BaseHead_m).normalized();
  EXPECT_TRUE(source.update(user).p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, -0.094, 0.5)));
  user.gaze_Base.setZero();

  user.t_s = 3.0;  // stand: none again
  EXPECT_EQ(source.update(user).kind, TargetKind::kNone);

  user.t_s = 4.0;  // the door, its hinge at the contact's height
  user.p_BasePalm_m = Eigen::Vector3d(1.2, 0.1, 0.36);
  t = source.update(user);
  EXPECT_EQ(t.kind, TargetKind::kDoor);
  EXPECT_EQ(t.target_id, 9u);
  EXPECT_TRUE(t.p_BaseContact_m.isApprox(Eigen::Vector3d(0.85, 0.1, 0.36)));
  EXPECT_TRUE(t.p_BaseHinge_m.isApprox(Eigen::Vector3d(0.85, -0.25, 0.36)));
  EXPECT_DOUBLE_EQ(t.door_width_m, 0.8);
  EXPECT_DOUBLE_EQ(t.door_stiffness_N_per_m, 150.0);
  EXPECT_DOUBLE_EQ(t.door_damping_Ns_per_m, 20.0);

  user.t_s = 5.6;  // the scenario is over
  EXPECT_EQ(source.update(user).kind, TargetKind::kNone);
  EXPECT_EQ(source.actionIndex(), -1);
}

TEST(FiniteDifferenceVelocity, ExactOnALineAndRestartsWhenTimeGoesBack) {
  FiniteDifferenceVelocity v(0.02);
  const Eigen::Vector3d v_true(0.3, -1.2, 0.5);
  EXPECT_TRUE(v.update(1.0, Eigen::Vector3d::Zero()).isZero());  // one sample: no velocity yet
  for (int i = 1; i <= 300; ++i) {  // 1 kHz, longer than the ring
    const double t = 1.0 + 1e-3 * i;
    EXPECT_LT((v.update(t, v_true * (t - 1.0)) - v_true).norm(), 1e-9) << i;
  }
  // Time goes back: the history restarts.
  EXPECT_TRUE(v.update(0.5, Eigen::Vector3d(5, 5, 5)).isZero());
  EXPECT_TRUE(v.update(0.51, Eigen::Vector3d(5, 5, 5.01)).isApprox(Eigen::Vector3d(0, 0, 1)));
  EXPECT_THROW(FiniteDifferenceVelocity(0.0), std::invalid_argument);
}

TEST(FiniteDifferenceVelocity, AveragesOverTheWindow) {
  // Position jitter of +-1 mm at 1 kHz: a 20 ms window keeps the velocity error within
  // 2 mm / 20 ms = 0.1 m/s, not the 2 m/s of a one-step difference.
  FiniteDifferenceVelocity v(0.02);
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double jitter = (i % 2 == 0 ? 1e-3 : -1e-3);
    const Eigen::Vector3d& vel = v.update(1e-3 * i, Eigen::Vector3d(jitter, 0, 0));
    if (i > 25) worst = std::max(worst, vel.norm());
  }
  EXPECT_LE(worst, 2e-3 / 0.02 + 1e-9);
}

}  // namespace
