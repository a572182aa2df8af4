// Scenario files: the examples parse into the expected timeline; bad files are rejected with
// errors that name the file, the line and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "hwall/sim/scenario.hpp"

namespace {

using hwall::sim::ScenarioError;
using hwall::sim::UserAction;

TEST(Scenario, ExampleWallScenarioParsesIntoATimeline) {
  const std::string path = std::string(HWALL_SOURCE_DIR) + "/scenarios/reach_and_push_wall.yaml";
  const hwall::sim::Scenario s = hwall::sim::parseScenarioFile(path);
  EXPECT_EQ(s.name, "reach_and_push_wall");
  ASSERT_EQ(s.actions.size(), 9u);
  EXPECT_EQ(s.actions[1].kind, UserAction::Kind::Walk);
  EXPECT_NEAR(s.actions[1].duration_s, (2.6 - 1.35) / 1.0, 1e-12);  // distance / speed
  EXPECT_EQ(s.actions[3].kind, UserAction::Kind::Reach);
  EXPECT_TRUE(s.actions[3].palm_normal.isApprox(Eigen::Vector3d(-1, 0, 0)));
  const UserAction& push = s.actions[4];
  EXPECT_EQ(push.kind, UserAction::Kind::Push);
  EXPECT_TRUE(push.direction.isApprox(Eigen::Vector3d(-1, 0, 0)));  // from the reach's palm normal
  EXPECT_DOUBLE_EQ(push.duration_s, 1.5);
  EXPECT_DOUBLE_EQ(push.force_N, 15.0);
  EXPECT_NEAR(s.start.yaw_rad, M_PI, 1e-12);
  // Start times add up.
  double t = 0;
  for (const UserAction& a : s.actions) {
    EXPECT_NEAR(a.start_s, t, 1e-12);
    t += a.duration_s;
  }
  EXPECT_NEAR(s.duration_s(), t, 1e-12);
  EXPECT_EQ(s.actions[3].line, 13);
}

TEST(Scenario, DoorScenarioAndDefaults) {
  const hwall::sim::Scenario s =
      hwall::sim::parseScenarioFile(std::string(HWALL_SOURCE_DIR) + "/scenarios/push_door.yaml");
  bool found = false;
  for (const UserAction& a : s.actions) {
    if (a.kind != UserAction::Kind::PushDoor) continue;
    found = true;
    EXPECT_NEAR(a.sweep_rad, 30.0 * M_PI / 180.0, 1e-12);
    EXPECT_TRUE(a.hinge_m.isApprox(Eigen::Vector3d(0.85, -0.25, 0.0)));
  }
  EXPECT_TRUE(found);
  EXPECT_DOUBLE_EQ(s.body.height_m, hwall::sim::UserBodyParams{}.height_m);
  // A constant push ramps in.
  const hwall::sim::Scenario c = hwall::sim::parseScenarioString(
      "actions:\n  - push: {force_N: 10, duration_s: 1.0, direction: [0, 2, 0]}\n");
  ASSERT_EQ(c.actions[0].force_profile.size(), 3u);
  EXPECT_DOUBLE_EQ(c.actions[0].force_profile[1].x(), 0.2);
  EXPECT_DOUBLE_EQ(c.actions[0].force_profile[1].y(), 10.0);
  EXPECT_TRUE(c.actions[0].direction.isApprox(Eigen::Vector3d(0, 1, 0)));
}

// Expects parsing `yaml` to throw a ScenarioError at `line` whose message contains `needle`.
void expectRejected(const std::string& yaml, int line, const std::string& needle) {
  try {
    hwall::sim::parseScenarioString(yaml, "bad.yaml");
    ADD_FAILURE() << "accepted:\n" << yaml;
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "bad.yaml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("bad.yaml:" + std::to_string(line) + ": ", 0), 0u) << e.what();
  }
}

TEST(Scenario, RejectsBadFilesNamingFileLineAndProblem) {
  expectRejected("actions:\n  - stand: {duration_s: 1}\n  - jump: {height_m: 1}\n", 3, "unknown action 'jump'");
  expectRejected("actions:\n  - stand: {}\n", 2, "missing field 'duration_s'");
  expectRejected("actions:\n  - stand: {duration_s: 1}\n  - hold: {duration_s: -0.5}\n", 3, "must be > 0");
  expectRejected("actions:\n  - reach: {to: [1, 0, 1], duration_s: 1.5}\n", 2, "outside a human reach's 0.4-1.0 s");
  expectRejected("actions:\n  - reach: {to: [1, 0, 1], duration_s: 0.2}\n", 2, "allow_any_duration");
  expectRejected("actions:\n  - reach: {to: [1, .nan, 1], duration_s: 0.5}\n", 2, "finite");
  expectRejected("actions:\n  - turn: {yaw_deg: .inf, duration_s: 0.5}\n", 2, "finite");
  expectRejected("actions:\n  - reach: {to: [1, 0], duration_s: 0.5}\n", 2, "list of 3 numbers");
  expectRejected("actions:\n  - stand: {duration_s: 1, durations: 2}\n", 2, "unknown field 'durations'");
  expectRejected("actions:\n  - stand: {duration_s: one}\n", 2, "must be a number");
  expectRejected("body: {height_m: 1.7}\n", 1, "missing 'actions'");
  expectRejected("palm: {stiffness_N_per_m: 0}\nactions:\n  - stand: {duration_s: 1}\n", 1, "must be > 0");
  expectRejected("actions:\n  - push: {force_N: 10, duration_s: 1}\n", 2, "no 'direction'");
  expectRejected("actions:\n  - push: {force_N: [[0, 0], [0.5, 10], [0.4, 5]], direction: [-1, 0, 0]}\n", 2,
                 "times must increase");
  expectRejected("actions:\n  - push: {force_N: -5, duration_s: 1, direction: [-1, 0, 0]}\n", 2, ">= 0 N");
  expectRejected("actions:\n  - walk: {to: [1, 0], speed_mps: 5}\n", 2, "running");
  expectRejected("actions:\n  - stand: {duration_s: 1}\n   bad: [\n", 3, "not valid YAML");
  expectRejected("actions:\n  - {stand: {duration_s: 1}, hold: {duration_s: 1}}\n", 2, "exactly one key");
  // An override makes the unusual reach legal.
  const auto s = hwall::sim::parseScenarioString(
      "actions:\n  - reach: {to: [1, 0, 1], duration_s: 2.0, allow_any_duration: true}\n");
  EXPECT_DOUBLE_EQ(s.actions[0].duration_s, 2.0);
}

TEST(Scenario, MissingFileIsAClearError) {
  try {
    hwall::sim::parseScenarioFile("/nonexistent/scenario.yaml");
    ADD_FAILURE() << "accepted a missing file";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scenario.yaml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
