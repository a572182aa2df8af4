// The stalled goal (hwall/control/goal_monitor.hpp): monitorGoal on scripted boards, then the
// controller in the closed loop with an obstacle across the board's way: reported, cleared
// when the way is free again, and a user's push on the stalled board is still a contact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "hwall/control/goal_monitor.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"

namespace {

using hwall::control::boardPose;
using hwall::control::ControllerConfig;
using hwall::control::Fault;
using hwall::control::GoalMonitor;
using hwall::control::Mode;
using hwall::control::monitorGoal;

const Eigen::Vector4d kGoal(0.8, 0.1, 0.5, 0.0);

TEST(GoalMonitor, ABoardStuckShortOfItsGoalIsStalledAfterTheWindow) {
  const ControllerConfig c;
  GoalMonitor g;
  const Eigen::Isometry3d X = boardPose(Eigen::Vector3d(0.8, 0.09, 0.5), 0.0);  // 1 cm short
  double t = 0.0;
  monitorGoal(c, t, true, kGoal, X, Eigen::Vector3d::Zero(), g);
  while (t < c.stall_window_s - 0.0015) {
    t += 1e-3;
    monitorGoal(c, t, true, kGoal, X, Eigen::Vector3d::Zero(), g);
    ASSERT_FALSE(g.stalled) << "at " << t;
  }
  t += 2e-3;
  monitorGoal(c, t, true, kGoal, X, Eigen::Vector3d::Zero(), g);
  EXPECT_TRUE(g.stalled);
  EXPECT_NEAR(g.error_m, 0.01, 1e-12);
  EXPECT_EQ(g.last_progress_t_s, 0.0);
  // Not watched any more (contact, another mode): no stall.
  monitorGoal(c, t + 1e-3, false, kGoal, X, Eigen::Vector3d::Zero(), g);
  EXPECT_FALSE(g.stalled);
}

TEST(GoalMonitor, ProgressANewGoalArrivalOrSpeedIsNoStall) {
  const ControllerConfig c;
  GoalMonitor g;
  // Creeping on at 5 cm/s... no: at 1 mm per 100 ms (slower than stall_speed_mps, but progress).
  double t = 0.0;
  for (int k = 0; k <= 2000; ++k, t += 1e-3) {
    const double short_m = 0.2 - 1e-5 * k;
    monitorGoal(c, t, true, kGoal, boardPose(Eigen::Vector3d(0.8, 0.1 - short_m, 0.5), 0.0),
                Eigen::Vector3d(0, 0.01, 0), g);
    ASSERT_FALSE(g.stalled) << "progressing board taken as stalled at " << t;
  }
  // Shaking in place faster than stall_speed_mps: not "slow", no stall.
  g = GoalMonitor{};
  const Eigen::Isometry3d X = boardPose(Eigen::Vector3d(0.8, 0.05, 0.5), 0.0);
  for (int k = 0; k < 1000; ++k)
    monitorGoal(c, 1e-3 * k, true, kGoal, X, Eigen::Vector3d(0, 2.0 * c.stall_speed_mps, 0), g);
  EXPECT_FALSE(g.stalled);
  // At the goal (within the arrived_*_leave bounds): no stall.
  g = GoalMonitor{};
  const Eigen::Isometry3d X_at = boardPose(kGoal.head<3>() + Eigen::Vector3d(0, 0.5 * c.arrived_position_leave_m, 0), 0.0);
  for (int k = 0; k < 1000; ++k) monitorGoal(c, 1e-3 * k, true, kGoal, X_at, Eigen::Vector3d::Zero(), g);
  EXPECT_FALSE(g.stalled);
  // A new goal starts the watch again.
  g = GoalMonitor{};
  for (int k = 0; k < 1000; ++k) monitorGoal(c, 1e-3 * k, true, kGoal, X, Eigen::Vector3d::Zero(), g);
  ASSERT_TRUE(g.stalled);
  Eigen::Vector4d other = kGoal;
  other.y() += 0.1;
  monitorGoal(c, 1.0, true, other, X, Eigen::Vector3d::Zero(), g);
  EXPECT_FALSE(g.stalled);
  // The angle counts too: a yaw error that keeps shrinking is progress.
  g = GoalMonitor{};
  for (int k = 0; k < 1000; ++k) {
    const double yaw = 0.3 - 1e-4 * k;
    monitorGoal(c, 1e-3 * k, true, Eigen::Vector4d(0.8, 0.1, 0.5, 0.0), boardPose(Eigen::Vector3d(0.8, 0.1, 0.5), yaw),
                Eigen::Vector3d::Zero(), g);
    ASSERT_FALSE(g.stalled) << k;
  }
}

hwall::sim::ClosedLoopConfig loopConfig() { return hwall::testing::codeRigLoopConfig(); }

// An obstacle across the board's sideways way (+y): a padded plane (5 kN/m, 100 N s/m) at y = kObstacleY_m.
constexpr double kObstacleY_m = 0.10;
void pushBack(hwall::sim::ClosedLoop& loop) {
  const double depth = loop.truth().X_BasePanel.translation().y() - kObstacleY_m;
  if (depth <= 0.0) return;
  const double f_N = std::max(0.0, 5000.0 * depth + 100.0 * loop.truth().v_BasePanel_mps.y());
  loop.applyExternalForce("board_link", Eigen::Vector3d(0.0, -f_N, 0.0), Eigen::Vector3d(0.0, 0.0, 0.0025));
}

TEST(GoalMonitorClosedLoop, ABlockedBoardIsReportedAndAPushOnItIsStillAContact) {
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 4;
  wall.p_BaseContact_m = Eigen::Vector3d(0.80, 0.25, 0.50);
  loop.streamTarget(wall);
  double t_report = -1.0;
  for (int i = 0; i < 3000 && t_report < 0.0; ++i) {
    pushBack(loop);
    loop.tick();
    ASSERT_FALSE(loop.status().in_contact) << "the sideways obstacle was taken for a hand";
    if (loop.status().goal_stalled) t_report = loop.time_s();
  }
  ASSERT_GT(t_report, 0.0) << "never reported; " << loop.status().goal_error_m << " m short";
  EXPECT_EQ(loop.status().fault, Fault::kGoalStalled);
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_NEAR(loop.status().goal_error_m, (wall.p_BaseContact_m - loop.truth().X_BasePanel.translation()).norm(), 1e-3);
  EXPECT_GT(loop.status().goal_error_m, 0.1);
  EXPECT_LE(loop.status().stalled_since_s, t_report - ControllerConfig{}.stall_window_s + 1e-9);
  // A user pushes the stalled board (30 N along -n): contact.
  bool contact = false;
  for (int i = 0; i < 300 && !contact; ++i) {
    pushBack(loop);
    const Eigen::Vector3d n = loop.truth().X_BasePanel.linear().col(2);
    loop.applyExternalForce("board_link", -30.0 * n, Eigen::Vector3d(0.0, 0.0, 0.0025));
    loop.tick();
    contact = loop.status().in_contact;
  }
  EXPECT_TRUE(contact);
}

TEST(GoalMonitorClosedLoop, TheStallClearsWhenTheWayIsFree) {
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 4;
  wall.p_BaseContact_m = Eigen::Vector3d(0.80, 0.25, 0.50);
  loop.streamTarget(wall);
  for (int i = 0; i < 2000 && !loop.status().goal_stalled; ++i) {
    pushBack(loop);
    loop.tick();
  }
  ASSERT_TRUE(loop.status().goal_stalled);
  bool arrived = false;
  for (int i = 0; i < 3000 && !arrived; ++i) {
    loop.tick();
    arrived = loop.status().board_arrived;
  }
  EXPECT_TRUE(arrived);
  EXPECT_FALSE(loop.status().goal_stalled);
  EXPECT_NE(loop.status().fault, Fault::kGoalStalled);
}

}  // namespace

// A board held where it met something (HOLD short of its goal) rings against it while its
// reference stands still: no speed condition then, only no progress for the window.
TEST(GoalMonitor, ABoardHeldShortIsStalledAfterTheWindowWhateverItsSpeed) {
  const ControllerConfig c;
  GoalMonitor g;
  const Eigen::Isometry3d X = boardPose(Eigen::Vector3d(0.8, 0.05, 0.5), 0.0);  // 5 cm short
  const Eigen::Vector3d ringing(0.0, 3.0 * c.stall_speed_mps, 0.0);
  double t = 0.0;
  for (; t < c.stall_window_s + 0.01; t += 1e-3) monitorGoal(c, t, true, kGoal, X, ringing, g, false);
  EXPECT_FALSE(g.stalled) << "a free board faster than stall_speed_mps is not stalled";
  g = GoalMonitor{};
  for (t = 0.0; t < c.stall_window_s - 0.0015; t += 1e-3) {
    monitorGoal(c, t, true, kGoal, X, ringing, g, true);
    ASSERT_FALSE(g.stalled) << "at " << t;
  }
  monitorGoal(c, c.stall_window_s + 1e-3, true, kGoal, X, ringing, g, true);
  EXPECT_TRUE(g.stalled);
  // Ringing centimetres closer while held is no progress either (free, it would be).
  g = GoalMonitor{};
  const Eigen::Isometry3d X_closer = boardPose(Eigen::Vector3d(0.8, 0.08, 0.5), 0.0);  // 2 cm short
  for (t = 0.0; t < c.stall_window_s + 0.0015; t += 1e-3)
    monitorGoal(c, t, true, kGoal, std::lround(t * 1e3) % 20 < 10 ? X : X_closer, ringing, g, true);
  EXPECT_TRUE(g.stalled);
  EXPECT_EQ(g.last_progress_t_s, 0.0);
}

// An obstacle across the board's way ahead (+x, the way its face looks): the board presses on
// it with its face, the observer takes that for a hand (HOLD), and the goal is still blocked:
// reported within stall_window_s (plus the ticks the board needs to stop) of its last progress.
TEST(GoalMonitorClosedLoop, ABoardBlockedOnItsFaceIsReportedInHold) {
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const double x0 = loop.truth().X_BasePanel.translation().x();
  const double obstacle_x = x0 + 0.03;
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 5;
  wall.p_BaseContact_m = loop.truth().X_BasePanel.translation() + Eigen::Vector3d(0.12, 0.0, 0.0);
  loop.streamTarget(wall);
  bool held = false;
  double t_report = -1.0;
  for (int i = 0; i < 3000 && t_report < 0.0; ++i) {
    const double depth = loop.truth().X_BasePanel.translation().x() - obstacle_x;
    if (depth > 0.0) {
      const double f_N = std::max(0.0, 5000.0 * depth + 100.0 * loop.truth().v_BasePanel_mps.x());
      loop.applyExternalForce("board_link", Eigen::Vector3d(-f_N, 0.0, 0.0), Eigen::Vector3d(0.0, 0.0, 0.0025));
    }
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop);
    held = held || loop.status().mode == Mode::kHold;
    if (loop.status().goal_stalled) t_report = loop.time_s();
  }
  ASSERT_TRUE(loop.status().reachable);
  ASSERT_TRUE(held) << "the face-on obstacle should read as a contact (else this is the sideways test)";
  ASSERT_GT(t_report, 0.0) << "never reported; " << loop.status().goal_error_m << " m short, mode "
                           << hwall::control::toString(loop.status().mode);
  EXPECT_EQ(loop.status().mode, Mode::kHold);
  EXPECT_EQ(loop.status().fault, Fault::kGoalStalled);
  EXPECT_GT(loop.status().goal_error_m, 0.05);
  EXPECT_NEAR(loop.status().stalled_since_s, t_report - ControllerConfig{}.stall_window_s, 2e-3);
}

// A touch at the goal (the wall the user came for) is no stall, however long it is held.
TEST(GoalMonitorClosedLoop, AHoldAtTheGoalIsNoStall) {
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 6;
  wall.p_BaseContact_m = loop.truth().X_BasePanel.translation() + Eigen::Vector3d(0.0, 0.05, 0.0);
  loop.streamTarget(wall);
  bool arrived = false;
  for (int i = 0; i < 3000 && !arrived; ++i) {
    loop.tick();
    arrived = loop.status().board_arrived;
  }
  ASSERT_TRUE(arrived);
  bool held = false;
  for (int i = 0; i < 1500; ++i) {
    const Eigen::Vector3d n = loop.truth().X_BasePanel.linear().col(2);
    loop.applyExternalForce("board_link", -20.0 * n, Eigen::Vector3d(0.0, 0.0, 0.0025));
    loop.tick();
    held = held || loop.status().mode == Mode::kHold;
    ASSERT_FALSE(loop.status().goal_stalled) << "at " << loop.time_s();
  }
  EXPECT_TRUE(held);
}
