// Speed and separation monitoring (hwall/control/separation_monitor.hpp): the braking curve
// against its own kinematics, the geometry of hand and board, the reference's time scale,
// and in the closed loop a quick hand that comes before the board: the board's true speed
// toward the hand is at most ssm_contact_speed_mps once contact is possible, and a hand that
// comes late finds the board in place.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/control/separation_monitor.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/controller_config_yaml.hpp"
#include "hwall/sim/rig_world_yaml.hpp"
#include "hwall/sim/user_population.hpp"
#include "hwall/testing/code_rig_loop.hpp"
// Heap allocations are counted while g_count_allocations is set (this file only, in this binary).
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::control::allowedApproachSpeed;
using hwall::control::ControllerConfig;
using hwall::control::Mode;
using hwall::control::separationLimit;
using hwall::control::separationTimeScale;
using hwall::control::UserHand;

// The board at `v` toward the hand reacts after T, brakes at a down to v_c; the hand comes
// at v_h. The gap left when the board has reached v_c (it must not be negative).
double gapWhenSlowed(const ControllerConfig& c, double separation_m, double v, double v_h) {
  const double T = c.ssm_reaction_time_s, a = c.ssm_decel_mps2, vc = c.ssm_contact_speed_mps;
  const double brake_s = std::max(0.0, v - vc) / a;
  const double board_m = v * T + (v * v - vc * vc) / (2.0 * a);
  const double hand_m = v_h * (T + brake_s);
  return separation_m - board_m - hand_m;
}

TEST(SeparationMonitor, TheLimitIsTheFastestSpeedThatStillBrakesInTime) {
  const ControllerConfig c;
  for (double v_h : {0.0, 0.5, 1.0, 2.0}) {
    for (double sep : {0.05, 0.1, 0.2, 0.4, 0.8}) {
      const double v = allowedApproachSpeed(c, sep, v_h);
      SCOPED_TRACE("v_h " + std::to_string(v_h) + " separation " + std::to_string(sep) + " limit " + std::to_string(v));
      EXPECT_GE(v, c.ssm_contact_speed_mps);
      if (v > c.ssm_contact_speed_mps) {
        EXPECT_NEAR(gapWhenSlowed(c, sep, v, v_h), 0.0, 1e-9) << "not the largest speed, or too large";
      } else {
        EXPECT_LE(sep, (c.ssm_reaction_time_s) * (v_h + c.ssm_contact_speed_mps) + 1e-12);
      }
    }
  }
  // Contact possible: the contact speed; the faster the hand, the lower the limit.
  EXPECT_EQ(allowedApproachSpeed(c, 0.0, 0.0), c.ssm_contact_speed_mps);
  EXPECT_EQ(allowedApproachSpeed(c, -0.1, 1.0), c.ssm_contact_speed_mps);
  EXPECT_GT(allowedApproachSpeed(c, 0.3, 0.0), allowedApproachSpeed(c, 0.3, 1.0));
  EXPECT_GT(allowedApproachSpeed(c, 0.6, 1.0), allowedApproachSpeed(c, 0.3, 1.0));
  // A receding hand counts as still.
  EXPECT_EQ(allowedApproachSpeed(c, 0.3, -1.0), allowedApproachSpeed(c, 0.3, 0.0));
}

UserHand handAt(const Eigen::Vector3d& p, const Eigen::Vector3d& v = Eigen::Vector3d::Zero(), double t_s = 1.0) {
  UserHand h;
  h.t_s = t_s;
  h.tracked = true;
  h.p_BaseHand_m = p;
  h.v_BaseHand_mps = v;
  return h;
}

TEST(SeparationMonitor, SeparationIsTheHandBallsDistanceToTheBoardRectangle) {
  const ControllerConfig c;
  // Board facing +x (panel z = base x) at (0.8, 0, 0.5): panel x = base y, panel y = base z.
  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const double grown = c.ssm_hand_radius_m + c.ssm_tracking_margin_m;
  auto s = separationLimit(c, handAt({1.1, 0.05, 0.55}, {-1.0, 0.0, 0.0}), 1.0, X);
  ASSERT_TRUE(s.hand_known);
  EXPECT_NEAR(s.separation_m, 0.3 - grown, 1e-12);
  EXPECT_NEAR(s.hand_approach_mps, 1.0, 1e-12);
  EXPECT_NEAR(s.u_Base.x(), 1.0, 1e-12);
  EXPECT_NEAR(s.speed_limit_mps, allowedApproachSpeed(c, 0.3 - grown, 1.0), 1e-12);
  // Beside the board, level with it: the distance to its edge.
  s = separationLimit(c, handAt({0.8, 0.2 + 0.4, 0.5}), 1.0, X);
  EXPECT_NEAR(s.separation_m, 0.4 - grown, 1e-12);
  EXPECT_NEAR(s.u_Base.y(), 1.0, 1e-12);
  // The measurement's age moves the hand on.
  s = separationLimit(c, handAt({1.1, 0.0, 0.5}, {-1.0, 0.0, 0.0}, 0.95), 1.0, X);
  EXPECT_NEAR(s.separation_m, 0.25 - grown, 1e-12);
  // Unknown: untracked, too old, or from the future.
  UserHand lost = handAt({1.1, 0.0, 0.5});
  lost.tracked = false;
  EXPECT_FALSE(separationLimit(c, lost, 1.0, X).hand_known);
  EXPECT_FALSE(separationLimit(c, handAt({1.1, 0.0, 0.5}), 1.0 + 2.0 * c.ssm_hand_timeout_s, X).hand_known);
  EXPECT_FALSE(separationLimit(c, handAt({1.1, 0.0, 0.5}, Eigen::Vector3d::Zero(), 5.0), 1.0, X).hand_known);
  EXPECT_TRUE(std::isinf(separationLimit(c, lost, 1.0, X).speed_limit_mps));
}

TEST(SeparationMonitor, TheTimeScaleHoldsOnlyTheSpeedTowardTheHand) {
  const ControllerConfig c;
  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const auto s = separationLimit(c, handAt({1.0, 0.0, 0.5}), 1.0, X);
  ASSERT_LT(s.speed_limit_mps, 1.0);
  Eigen::Matrix<double, 6, 1> V = Eigen::Matrix<double, 6, 1>::Zero();
  V[0] = 1.0;  // straight at the hand
  EXPECT_NEAR(separationTimeScale(s, V, X.translation()), s.speed_limit_mps, 1e-12);
  V[0] = -1.0;  // away
  EXPECT_EQ(separationTimeScale(s, V, X.translation()), 1.0);
  V.setZero();
  V[1] = 1.0;  // across
  EXPECT_EQ(separationTimeScale(s, V, X.translation()), 1.0);
  hwall::control::SeparationLimit unknown;
  V[0] = 5.0;
  EXPECT_EQ(separationTimeScale(unknown, V, X.translation()), 1.0);
}

TEST(SeparationMonitor, ABoardSlidingUnderAPalmThatMayTouchItIsSlowed) {
  // Issue 11's quick users: a board still sliding into place under a palm 5 mm in front of its
  // face met it at 0.053 m/s (realistic rig) with its reference held to 0.04 m/s toward the
  // palm and free at 0.25 m/s across: the elastic board's tilt turned the slide into motion
  // toward the palm. Once contact is possible the whole speed counts.
  const ControllerConfig c;
  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const auto near = separationLimit(c, handAt({0.805, 0.02, 0.5}), 1.0, X);
  ASSERT_LE(near.separation_m, 0.0);
  EXPECT_EQ(near.sin_direction_uncertainty, 1.0);
  Eigen::Matrix<double, 6, 1> V = Eigen::Matrix<double, 6, 1>::Zero();
  V[1] = 0.25;  // across the palm, in the board's plane
  EXPECT_NEAR(separationTimeScale(near, V, X.translation()), c.ssm_contact_speed_mps / 0.25, 1e-12);
  // Far from the hand the direction to it is sure to within the tracker's margin across the
  // gap: a slide counts by that share only, and here the limit leaves it free.
  const auto far = separationLimit(c, handAt({1.3, 0.0, 0.5}), 1.0, X);
  EXPECT_NEAR(far.sin_direction_uncertainty, c.ssm_tracking_margin_m / (far.separation_m + c.ssm_tracking_margin_m), 1e-12);
  EXPECT_EQ(separationTimeScale(far, V, X.translation()), 1.0);
}

TEST(SeparationMonitor, TheForearmRunsFromThePalmTowardTheUser) {
  // Issue 11's hip-height walls: the board came late, the palm had pushed through the wall's
  // plane, and the board slid in between hand and user (the palm 0.1 m behind its face, the
  // ball 30 mm clear of it): the retracting hand met its back at 0.5 to 4 m/s and the arm
  // went to SAFE_STOP. The forearm, swept toward the user, crosses the board.
  const ControllerConfig c;
  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const UserHand behind = handAt({0.7, 0.05, 0.5});
  const double grown = c.ssm_hand_radius_m + c.ssm_tracking_margin_m;
  const auto ball = separationLimit(c, behind, 1.0, X);
  EXPECT_NEAR(ball.separation_m, 0.1 - grown, 1e-12);
  const Eigen::Vector3d toward_user(1.0, 0.0, 0.0);
  const auto arm = separationLimit(c, behind, 1.0, X, toward_user);
  EXPECT_NEAR(arm.separation_m, -grown, 1e-6);  // the axis passes through the board
  EXPECT_EQ(arm.speed_limit_mps, c.ssm_contact_speed_mps);
  // In front of the board the arm points away from it: the palm is the nearest part.
  const UserHand front = handAt({1.1, 0.05, 0.5});
  EXPECT_NEAR(separationLimit(c, front, 1.0, X, toward_user).separation_m, 0.3 - grown, 1e-9);
  // Beside the board, an arm along the board's plane: the distance from the nearest point of
  // the axis (its near end, 0.1 m off the edge at panel x 0.2) to the rectangle.
  const auto side = separationLimit(c, handAt({0.9, 0.3, 0.5}), 1.0, X, Eigen::Vector3d(-1.0, 0.0, 0.0));
  EXPECT_NEAR(side.separation_m, 0.1 - grown, 1e-6);
  EXPECT_NEAR(side.u_Base.y(), 1.0, 1e-6);
  // A reach length of 0 is the ball.
  ControllerConfig no_arm = c;
  no_arm.ssm_forearm_length_m = 0.0;
  EXPECT_NEAR(separationLimit(no_arm, behind, 1.0, X, toward_user).separation_m, 0.1 - grown, 1e-12);
}

// The closed loop with a kinematic hand (no body in the simulation: it never touches the
// board) reaching for the wall's contact point in a bell-shaped (minimum-jerk) reach.
struct Reach {
  Eigen::Vector3d start_m, end_m;
  double t0_s, duration_s;
  Eigen::Vector3d position(double t) const {
    const double s = std::clamp((t - t0_s) / duration_s, 0.0, 1.0);
    return start_m + (end_m - start_m) * (10 * s * s * s - 15 * s * s * s * s + 6 * s * s * s * s * s);
  }
  Eigen::Vector3d velocity(double t) const {
    const double s = std::clamp((t - t0_s) / duration_s, 0.0, 1.0);
    return (end_m - start_m) * (30 * s * s - 60 * s * s * s + 30 * s * s * s * s) / duration_s;
  }
};

hwall::sim::ClosedLoopConfig loopConfig() { return hwall::testing::codeRigLoopConfig(); }

// Issue 11: the board's speed toward the hand once contact is possible.
constexpr double kIssueContactSpeed_mps = 0.05;

struct ReachOutcome {
  double max_speed_toward_hand_when_possible_mps = 0.0;  // true board speed along u, separation <= 0
  bool contact_became_possible = false;
  bool arrived_before_possible = false;
};

ReachOutcome runReach(const Eigen::Vector3d& goal_m, double target_lead_s, double reach_s) {
  hwall::sim::ClosedLoop loop(loopConfig());
  const ControllerConfig& c = loop.controller().config();
  for (int i = 0; i < 50; ++i) loop.tick();
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = goal_m;
  loop.streamTarget(wall);
  const double t_target = loop.time_s();
  // The hand comes from 0.6 m in front of the wall and stops on its surface (palm centre a
  // hand radius in front of it), target_lead_s after the target.
  const Reach reach{goal_m + Eigen::Vector3d(0.6, 0.15, 0.1), goal_m + Eigen::Vector3d(c.ssm_hand_radius_m, 0, 0),
                    t_target + target_lead_s - reach_s, reach_s};
  ReachOutcome out;
  for (int i = 0; i < static_cast<int>((target_lead_s + 2.0) / 1e-3); ++i) {
    const double t_next = loop.time_s() + 1e-3;
    UserHand hand;
    hand.t_s = t_next;
    hand.tracked = true;
    hand.p_BaseHand_m = reach.position(t_next);
    hand.v_BaseHand_mps = reach.velocity(t_next);
    loop.controller().setUserHand(hand);
    loop.tick();
    const auto s = separationLimit(c, hand, hand.t_s, loop.truth().X_BasePanel);
    if (s.separation_m <= 0.0) {
      if (!out.contact_became_possible) out.arrived_before_possible = loop.status().board_arrived;
      out.contact_became_possible = true;
      out.max_speed_toward_hand_when_possible_mps =
          std::max(out.max_speed_toward_hand_when_possible_mps, loop.truth().v_BasePanel_mps.dot(s.u_Base));
    }
  }
  return out;
}

TEST(SeparationMonitorClosedLoop, AQuickHandThatComesFirstMeetsASlowBoard) {
  // The wall 0.12 m in front of the board (toward the user), the hand on it 0.2 s after the
  // target: the board, still on its way toward the hand, would meet it at speed (without the
  // monitor at 0.28 m/s; with a 50 ms reaction time in the braking curve at 0.057 m/s); it
  // must come on at ssm_contact_speed_mps at most once contact is possible.
  const ReachOutcome out = runReach(Eigen::Vector3d(0.92, 0.0, 0.50), 0.2, 0.2);
  ASSERT_TRUE(out.contact_became_possible);
  EXPECT_FALSE(out.arrived_before_possible);
  EXPECT_LE(out.max_speed_toward_hand_when_possible_mps, kIssueContactSpeed_mps);
}

TEST(SeparationMonitorClosedLoop, AHandThatComesLateFindsTheBoardInPlace) {
  // Issue 11's case: the target 1.5 s before contact, a quick reach (0.6 s).
  const ReachOutcome out = runReach(Eigen::Vector3d(0.75, 0.25, 0.65), 1.5, 0.6);
  ASSERT_TRUE(out.contact_became_possible);
  EXPECT_TRUE(out.arrived_before_possible);
  EXPECT_LE(out.max_speed_toward_hand_when_possible_mps, kIssueContactSpeed_mps);
}

// The benchmark's quick users (hwall::sim::drawQuickUsers, seed 11) on the realistic rig
// (sim.yaml, controller.yaml, the shipped map), each after its predecessor as in
// bench_quick_users: the board's true speed toward the palm at the first touch, and whether
// the arm went to SAFE_STOP. Before the forearm and the sideways share: user 0 met the palm at
// 0.053 m/s (a slide under it), user 5 (hip-height wall, board late) at 0.123 m/s along the
// board's normal and SAFE_STOPped, user 16 SAFE_STOPped (the same board-in-front-of-the-hand).
struct QuickOutcome {
  bool touched = false;
  double toward_palm_mps = 0.0;
  bool safe_stop = false;
};

QuickOutcome runQuickUser(int id) {
  hwall::sim::ClosedLoopConfig config;
  hwall::sim::RigWorldConfig base;
  base.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  config.rig = hwall::sim::loadRigWorldConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim.yaml", base);
  config.controller =
      hwall::sim::loadControllerConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/controller.yaml");
  config.map_path = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
  const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  const hwall::sim::PopulationParams params;  // the benchmark's: 20 users, seed 11
  const std::vector<hwall::sim::QuickUser> users = hwall::sim::drawQuickUsers(params, *map);
  const hwall::sim::QuickUser& u = users.at(static_cast<std::size_t>(id));
  const hwall::sim::QuickUser& previous = users[(static_cast<std::size_t>(id) + users.size() - 1) % users.size()];
  hwall::sim::QuickUserScript script = hwall::sim::quickUserScenario(u, 2.5);
  hwall::sim::ClosedLoop loop(config, model, map, std::move(script.scenario));
  loop.streamTarget(hwall::sim::wallTargetOf(previous));
  QuickOutcome out;
  bool sent = false;
  hwall::sim::LoopTruth prev = loop.truth();
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= script.target_s - 1e-9) {
      loop.streamTarget(hwall::sim::wallTargetOf(u));
      sent = true;
    }
    loop.tick();
    const hwall::sim::LoopTruth& truth = loop.truth();
    out.safe_stop = out.safe_stop || loop.status().mode == Mode::kSafeStop;
    if (!out.touched && truth.palm_on_board && truth.t_s >= script.reach_s) {
      out.touched = true;
      out.toward_palm_mps = hwall::sim::boardSpeedTowardPalm(prev.X_BasePanel, prev.v_BasePanel_mps, truth.p_BasePalm_m);
    }
    prev = truth;
  }
  return out;
}

TEST(SeparationMonitorQuickUsers, ABoardSlidingIntoPlaceMeetsThePalmSlowly) {
  const QuickOutcome out = runQuickUser(0);
  ASSERT_TRUE(out.touched);
  EXPECT_LE(out.toward_palm_mps, kIssueContactSpeed_mps);
  EXPECT_FALSE(out.safe_stop);
}

TEST(SeparationMonitorQuickUsers, ALateBoardDoesNotComeBetweenHandAndUser) {
  for (int id : {5, 16}) {
    SCOPED_TRACE("quick user " + std::to_string(id));
    const QuickOutcome out = runQuickUser(id);
    if (out.touched) {
      EXPECT_LE(out.toward_palm_mps, kIssueContactSpeed_mps);
    }
    EXPECT_FALSE(out.safe_stop);
  }
}

// The real-time contract with the monitor at work: update() with a tracked hand whose forearm
// crosses the board's approach allocates nothing (the capsule's search is on the stack).
TEST(SeparationMonitorClosedLoop, UpdateWithAHandNearTheBoardAllocatesNothing) {
  hwall::sim::ClosedLoop loop(loopConfig());
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = Eigen::Vector3d(0.75, 0.1, 0.5);
  loop.streamTarget(wall);
  for (int i = 0; i < 100; ++i) loop.tick();
  ASSERT_EQ(loop.status().mode, Mode::kApproach);
  hwall::control::RobotState s = loop.state();
  UserHand hand = handAt(Eigen::Vector3d(0.8, 0.1, 0.5), Eigen::Vector3d(-0.5, 0.0, 0.0), s.t_s);
  bool limited = true;
  g_allocations = 0;
  g_count_allocations = true;
  for (int k = 0; k < 200; ++k) {
    s.t_s += 1e-3;
    hand.t_s = s.t_s;
    loop.controller().setUserHand(hand);
    loop.controller().update(s);
    limited = limited && std::isfinite(loop.controller().status().approach_speed_limit_mps);
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(limited);
}

}  // namespace
