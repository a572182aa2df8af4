// Hand-aware braking (hwall/control/hand_braking.hpp): the hand's arrival time at the wall's
// plane, and in the closed loop (the code rig, a kinematic hand handed to the controller every
// tick, as /hwall/user) a hand that comes before the board stops the board jerk-limited with
// status.hand_first_brake until the hand has stopped, a hand that comes late does not, a stale
// hand decides nothing, and a hand lost while the board was slowed for it holds the board
// (status.hand_lost_hold) until it is back or hand_lost_hold_s has passed.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/hand_braking.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::handArrivalTime_s;
using hwall::control::Mode;
using hwall::control::UserHand;

UserHand handAt(const Eigen::Vector3d& p, const Eigen::Vector3d& v, double t_s, bool tracked = true) {
  UserHand h;
  h.t_s = t_s;
  h.tracked = tracked;
  h.p_BaseHand_m = p;
  h.v_BaseHand_mps = v;
  return h;
}

TEST(HandBraking, TheArrivalTimeIsTheHandsAtTheWallsPlaneWithinTheBoard) {
  const ControllerConfig c;
  // The wall at x 0.8 facing +x (the user's side).
  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const Eigen::Vector3d toward(-1.0, 0.0, 0.0);
  EXPECT_NEAR(handArrivalTime_s(c, handAt({1.1, 0.05, 0.5}, toward, 2.0), 2.0, X), 0.3, 1e-12);
  // Measured 20 ms ago: extrapolated by its age.
  EXPECT_NEAR(handArrivalTime_s(c, handAt({1.1, 0.05, 0.5}, toward, 1.98), 2.0, X), 0.28, 1e-12);
  // Obliquely: the crossing point moves along the board, the time is along the normal.
  EXPECT_NEAR(handArrivalTime_s(c, handAt({1.1, 0.0, 0.5}, {-1.0, 0.5, 0.0}, 2.0), 2.0, X), 0.3, 1e-12);
  constexpr double kNever = std::numeric_limits<double>::infinity();
  // Going away, too slow, behind the plane, crossing beside the board, untracked, stale.
  EXPECT_EQ(handArrivalTime_s(c, handAt({1.1, 0.0, 0.5}, -toward, 2.0), 2.0, X), kNever);
  EXPECT_EQ(handArrivalTime_s(c, handAt({1.1, 0.0, 0.5}, 0.5 * c.hand_first_min_speed_mps * toward, 2.0), 2.0, X), kNever);
  EXPECT_EQ(handArrivalTime_s(c, handAt({0.7, 0.0, 0.5}, toward, 2.0), 2.0, X), kNever);
  const double beside_m = c.ssm_board_half_width_m + c.ssm_hand_radius_m + c.ssm_tracking_margin_m + 0.01;
  EXPECT_EQ(handArrivalTime_s(c, handAt({1.1, beside_m, 0.5}, toward, 2.0), 2.0, X), kNever);
  EXPECT_LT(handArrivalTime_s(c, handAt({1.1, beside_m - 0.02, 0.5}, toward, 2.0), 2.0, X), kNever);
  EXPECT_EQ(handArrivalTime_s(c, handAt({1.1, 0.0, 0.5}, toward, 2.0, false), 2.0, X), kNever);
  EXPECT_EQ(handArrivalTime_s(c, handAt({1.1, 0.0, 0.5}, toward, 2.0 - 2.0 * c.ssm_hand_timeout_s), 2.0, X), kNever);
}

// The closed loop of the code rig with a kinematic hand; the wall reachable from the home pose
// (the separation monitor's tests' "late hand" wall).
const Eigen::Vector3d kWall_m(0.75, 0.25, 0.65);

struct Trace {
  bool hand_first = false, lost_hold = false;
  double hand_first_onset_s = -1.0;       // after the target
  bool arrived_at_onset = false;
  double ref_speed_after_stop_mps = 1e9;  // the reference's speed hand_first_stop_s after the onset
  double ref_accel_max_mps2 = 0.0;        // the reference's acceleration (second differences) over the run
  bool board_arrived_end = false;
  double goal_error_end_m = 1e9;
  bool board_arrived_while_holding = false;
  double lost_hold_onset_s = -1.0, lost_hold_end_s = -1.0;
  double hand_first_end_s = -1.0;        // the brake let go (after the target)
  double goal_error_at_release_m = -1.0; // the board's distance to its goal then
};

// The hand of `hand(t_after_target, status)` every tick (its t_s after the target too).
using HandScript = std::function<UserHand(double, const hwall::control::ControllerStatus&)>;
Trace run(const ControllerConfig* config, const HandScript& hand, double duration_s) {
  hwall::sim::ClosedLoopConfig lc = hwall::testing::codeRigLoopConfig();
  if (config) lc.controller = *config;
  hwall::sim::ClosedLoop loop(lc);
  for (int i = 0; i < 50; ++i) loop.tick();
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = kWall_m;
  loop.streamTarget(wall);
  const double t0 = loop.time_s();
  Trace out;
  Eigen::Vector3d p_prev = loop.status().X_BasePanelRef.translation(), v_prev = Eigen::Vector3d::Zero();
  const double dt = loop.controller().config().tick_s;
  while (loop.time_s() < t0 + duration_s) {
    const double t_next = loop.time_s() + dt;
    UserHand h = hand(t_next - t0, loop.status());
    h.t_s += t0;
    loop.controller().setUserHand(h);
    loop.tick();
    const auto& st = loop.status();
    const double t = loop.time_s() - t0;
    if (st.hand_first_brake && !out.hand_first) {
      out.hand_first_onset_s = t;
      out.arrived_at_onset = st.board_arrived;
    }
    if (out.hand_first && !st.hand_first_brake && out.hand_first_end_s < 0.0) {
      out.hand_first_end_s = t;
      out.goal_error_at_release_m = (st.X_BasePanel.translation() - kWall_m).norm();
    }
    out.hand_first = out.hand_first || st.hand_first_brake;
    if (st.hand_lost_hold && !out.lost_hold) out.lost_hold_onset_s = t;
    if (!st.hand_lost_hold && out.lost_hold && out.lost_hold_end_s < 0.0) out.lost_hold_end_s = t;
    out.lost_hold = out.lost_hold || st.hand_lost_hold;
    out.board_arrived_while_holding =
        out.board_arrived_while_holding || ((st.hand_first_brake || st.hand_lost_hold) && st.board_arrived);
    const Eigen::Vector3d p = st.X_BasePanelRef.translation();
    const Eigen::Vector3d v = (p - p_prev) / dt;
    if (t > 2.0 * dt) out.ref_accel_max_mps2 = std::max(out.ref_accel_max_mps2, (v - v_prev).norm() / dt);
    if (out.hand_first && t >= out.hand_first_onset_s + 0.3 && out.ref_speed_after_stop_mps > 1e8)
      out.ref_speed_after_stop_mps = v.norm();
    p_prev = p;
    v_prev = v;
  }
  out.board_arrived_end = loop.status().board_arrived;
  out.goal_error_end_m = (loop.status().X_BasePanel.translation() - kWall_m).norm();
  return out;
}

// A hand 0.5 m in front of the wall coming at 1.5 m/s from 0.05 s after the target: a hand's
// radius from the wall's plane 0.3 s later, long before the board (it needs most of a second
// from home), then still there, on the virtual wall.
UserHand quickHand(double t, const hwall::control::ControllerStatus& = {}) {
  const Eigen::Vector3d start = kWall_m + Eigen::Vector3d(0.5, 0.05, 0.0), v(-1.5, 0.0, 0.0);
  const double t_start = 0.05, t_end = t_start + 0.3;
  const double s = std::clamp(t, t_start, t_end) - t_start;
  const bool moving = t > t_start && t < t_end;
  return handAt(start + v * s, moving ? v : Eigen::Vector3d::Zero(), t);
}

TEST(HandBrakingClosedLoop, AHandThatComesFirstStopsTheBoardUntilItHasStopped) {
  const Trace out = run(nullptr, quickHand, 4.0);
  ASSERT_TRUE(out.hand_first);
  EXPECT_FALSE(out.arrived_at_onset);
  EXPECT_LT(out.hand_first_onset_s, 0.35);  // decided while the hand still comes
  // The stop: at rest within 0.3 s, within the motion limits (jerk-limited, no step in speed).
  EXPECT_LT(out.ref_speed_after_stop_mps, 1e-3);
  const ControllerConfig c;
  EXPECT_LE(out.ref_accel_max_mps2, 2.0 * c.motion.accel_mps2 * std::sqrt(3.0));
  EXPECT_FALSE(out.board_arrived_while_holding);
  // The hand stopped on the wall: the brake lets go once it has, and the board goes on toward
  // its goal (at the separation monitoring's contact speed: the palm is on the goal's face).
  EXPECT_GT(out.hand_first_end_s, 0.35);
  EXPECT_LT(out.hand_first_end_s, 0.4);
  EXPECT_LT(out.goal_error_end_m, out.goal_error_at_release_m - 0.05);
  EXPECT_FALSE(out.lost_hold);
}

TEST(HandBrakingClosedLoop, SwitchedOffTheBoardDoesNotStop) {
  ControllerConfig c;
  c.hand_first_brake = 0;
  const Trace out = run(&c, quickHand, 2.0);
  EXPECT_FALSE(out.hand_first);
}

TEST(HandBrakingClosedLoop, AHandThatComesLateDoesNotStopTheBoard) {
  // The same reach 1.5 s after the target: the board is there first.
  const Trace out = run(nullptr, [](double t, const auto& st) {
    UserHand h = quickHand(t - 1.5, st);
    h.t_s = t;  // measured now
    return h;
  }, 3.0);
  EXPECT_FALSE(out.hand_first);
  EXPECT_FALSE(out.lost_hold);
  EXPECT_TRUE(out.board_arrived_end);
}

TEST(HandBrakingClosedLoop, AStaleHandDecidesNothing) {
  // The quick hand, but every message 0.2 s old (beyond ssm_hand_timeout_s): no decision.
  const Trace out = run(nullptr, [](double t, const auto& st) {
    UserHand h = quickHand(t - 0.2, st);
    h.t_s = t - 0.2;
    return h;
  }, 2.0);
  EXPECT_FALSE(out.hand_first);
  EXPECT_FALSE(out.lost_hold);  // never fresh, so never near
  EXPECT_TRUE(out.board_arrived_end);
}

// A hand still 0.15 m in front of the wall, tracked until the board is on its way (0.2 s) and the
// separation monitoring slows it clearly for the hand (its limit below half the board's top
// speed), then lost (confidence 0); tracked again back_after_s later if that is > 0.
struct NearHand {
  double back_after_s = -1.0;
  double lost_s = -1.0;  // when it was lost (after the target)
  UserHand operator()(double t, const hwall::control::ControllerStatus& st) {
    const ControllerConfig c;
    if (lost_s < 0.0 && t > 0.2 && st.approach_speed_limit_mps < 0.5 * c.motion.speed_mps) lost_s = t;
    const bool lost = lost_s >= 0.0 && (back_after_s <= 0.0 || t < lost_s + back_after_s);
    return handAt(kWall_m + Eigen::Vector3d(0.15, 0.0, 0.0), Eigen::Vector3d::Zero(), t, !lost);
  }
};

TEST(HandBrakingClosedLoop, AHandLostNearTheBoardHoldsItUntilTheTimeout) {
  const ControllerConfig c;
  auto hand = std::make_shared<NearHand>();
  const Trace out = run(nullptr, [hand](double t, const auto& st) { return (*hand)(t, st); }, 4.0);
  ASSERT_GT(hand->lost_s, 0.0);
  ASSERT_TRUE(out.lost_hold);
  EXPECT_FALSE(out.hand_first);
  // Confidence 0 is no hand at once: the hold starts with the first such message (the tick it
  // arrives), and ends after hand_lost_hold_s.
  EXPECT_NEAR(out.lost_hold_onset_s, hand->lost_s, 0.003);
  EXPECT_NEAR(out.lost_hold_end_s - out.lost_hold_onset_s, c.hand_lost_hold_s, 0.003);
  EXPECT_FALSE(out.board_arrived_while_holding);
  EXPECT_TRUE(out.board_arrived_end);  // then it goes on
}

TEST(HandBrakingClosedLoop, AHandTrackedAgainEndsTheHold) {
  const ControllerConfig c;
  auto hand = std::make_shared<NearHand>();
  hand->back_after_s = 0.35;
  const Trace out = run(nullptr, [hand](double t, const auto& st) { return (*hand)(t, st); }, 3.0);
  ASSERT_TRUE(out.lost_hold);
  EXPECT_NEAR(out.lost_hold_end_s, hand->lost_s + 0.35, 0.003);
  EXPECT_TRUE(out.board_arrived_end);
}

TEST(HandBrakingClosedLoop, AHandNeverSeenLeavesTheBoardFree) {
  const Trace out = run(nullptr, [](double t, const auto&) { return handAt(kWall_m, Eigen::Vector3d::Zero(), t, false); }, 2.0);
  EXPECT_FALSE(out.lost_hold);
  EXPECT_FALSE(out.hand_first);
  EXPECT_TRUE(out.board_arrived_end);
}

}  // namespace
