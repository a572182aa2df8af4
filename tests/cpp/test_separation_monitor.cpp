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
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"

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

}  // namespace
