// The collision reaction (hwall/control/collision_reaction.hpp): yieldReference's bound, then
// the controller in the closed loop. A padded obstacle across the board's way that does not
// push on its face stops the board where it met it (no contact, no SAFE_STOP, the stall
// reported), and the board does not go on pressing on it; a pull from behind is yielded to
// with a bounded spring, and the board springs back gently; the same target re-sent keeps the
// board stopped, another target ends the collision; on the realistic rig (sim.yaml and
// controller.yaml) a board that meets an obstacle at speed off its normal stops without a
// SAFE_STOP and is reported stalled within issue 11's 0.5 s.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "hwall/control/collision_reaction.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"
#include "hwall/testing/demo_rig.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::Fault;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::TargetKind;

TEST(CollisionReaction, TheReferenceFollowsABoardFartherThanTheYieldBound) {
  const ControllerConfig c;
  const double bound_m = c.collision_yield_N / c.approach_stiffness_N_per_m;
  const double bound_rad = c.collision_yield_Nm / c.approach_rot_stiffness_Nm_per_rad;
  const Eigen::Vector3d p(0.8, 0.0, 0.4);
  // Within the bounds: nothing moves.
  Eigen::Vector3d p_ref = p + Eigen::Vector3d(0.5 * bound_m, 0.0, 0.0);
  double yaw_ref = 0.1 + 0.5 * bound_rad;
  EXPECT_FALSE(hwall::control::yieldReference(c, p, 0.1, p_ref, yaw_ref));
  EXPECT_EQ(p_ref, p + Eigen::Vector3d(0.5 * bound_m, 0.0, 0.0));
  // Beyond: the reference is pulled to the bound, along the same direction.
  p_ref = p + Eigen::Vector3d(0.03, -0.04, 0.0);
  yaw_ref = 0.1 - 3.0 * bound_rad;
  EXPECT_TRUE(hwall::control::yieldReference(c, p, 0.1, p_ref, yaw_ref));
  EXPECT_NEAR((p_ref - p).norm(), bound_m, 1e-12);
  EXPECT_NEAR((p_ref - p).normalized().dot(Eigen::Vector3d(0.6, -0.8, 0.0)), 1.0, 1e-12);
  EXPECT_NEAR(yaw_ref, 0.1 - bound_rad, 1e-12);
  // Across +-pi the yaw error is the short way round.
  p_ref = p;
  yaw_ref = -M_PI + 0.01;
  EXPECT_TRUE(hwall::control::yieldReference(c, p, M_PI - 0.01 - 3.0 * bound_rad, p_ref, yaw_ref));
  EXPECT_NEAR(hwall::geometry::wrapToPi(yaw_ref - (M_PI - 0.01 - 3.0 * bound_rad)), bound_rad, 1e-9);
}

// A padded plane (5 kN/m, 100 N s/m): points p with n . (p - point) > 0 are inside it; it pushes
// the board along -n. Returns its force's size.
struct Pad {
  Eigen::Vector3d point_Base_m;
  Eigen::Vector3d n_Base;
  double apply(hwall::sim::ClosedLoop& loop) const {
    const double depth = n_Base.dot(loop.truth().X_BasePanel.translation() - point_Base_m);
    if (depth <= 0.0) return 0.0;
    const double f_N = std::max(0.0, 5000.0 * depth + 100.0 * n_Base.dot(loop.truth().v_BasePanel_mps));
    loop.applyExternalForce("board_link", -f_N * n_Base, Eigen::Vector3d(0.0, 0.0, 0.0025));
    return f_N;
  }
};

HapticTarget wallAt(const Eigen::Vector3d& p, std::uint32_t id, double yaw_rad = 0.0) {
  HapticTarget t;
  t.kind = TargetKind::kStaticWall;
  t.target_id = id;
  t.wall_yaw_rad = yaw_rad;
  t.p_BaseContact_m = p;
  return t;
}

// The tests' rig (rigid, header defaults): the board goes sideways (+y) and meets a pad across
// its way, 10 cm out. Before the reaction the path's lead bound left it pressing on the pad
// with the approach spring over path_lead_stop_m plus the co-location integral (about 120 N);
// now it stops where it met it and is held there with the pad's force down to the rebound's.
TEST(CollisionReactionClosedLoop, ABoardBlockedSidewaysStopsThereAndDoesNotPressOn) {
  const ControllerConfig c;
  hwall::sim::ClosedLoop loop(hwall::testing::codeRigLoopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const Eigen::Vector3d p0 = loop.truth().X_BasePanel.translation();
  const Pad pad{p0 + Eigen::Vector3d(0.0, 0.10, 0.0), Eigen::Vector3d::UnitY()};
  loop.streamTarget(wallAt(p0 + Eigen::Vector3d(0.0, 0.25, 0.0), 4));
  double t_collision = -1.0, t_stalled = -1.0, onset_force_N = 0.0;
  for (int i = 0; i < 1500; ++i) {
    pad.apply(loop);
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop);
    ASSERT_FALSE(loop.status().in_contact) << "the sideways pad was taken for a hand at " << loop.time_s();
    if (t_collision < 0.0 && loop.status().collision) {
      t_collision = loop.time_s();
      onset_force_N = loop.status().collision_force_N;
    }
    if (t_stalled < 0.0 && loop.status().goal_stalled) t_stalled = loop.time_s();
  }
  ASSERT_GT(t_collision, 0.0) << "no collision: the pad's push is not on the board's face";
  EXPECT_GT(onset_force_N, c.collision_threshold_N);
  EXPECT_FALSE(loop.status().board_arrived);
  ASSERT_GT(t_stalled, 0.0);
  EXPECT_LE(t_stalled - t_collision, 0.5);
  // Still reported: the retries after collision_resume_s press on the pad again and stop.
  EXPECT_TRUE(loop.status().goal_stalled);
  EXPECT_EQ(loop.status().fault, Fault::kGoalStalled);
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  // Settled: the board rests on the pad with little force (old: ~120 N), its reference by it.
  double f_max_N = 0.0;
  for (int i = 0; i < 500; ++i) {
    f_max_N = std::max(f_max_N, pad.apply(loop));
    loop.tick();
  }
  EXPECT_LT(f_max_N, c.collision_yield_N);
  EXPECT_LT((loop.status().X_BasePanelRef.translation() - loop.truth().X_BasePanel.translation()).norm(),
            c.collision_yield_N / c.approach_stiffness_N_per_m + 1e-3);
  EXPECT_LT(loop.truth().X_BasePanel.translation().y(), pad.point_Base_m.y() + 0.02);
  // A user's push on the stopped board's face is a contact (HOLD), which ends the collision.
  bool contact = false;
  for (int i = 0; i < 300 && !contact; ++i) {
    pad.apply(loop);
    loop.applyExternalForce("board_link", -30.0 * loop.truth().X_BasePanel.linear().col(2),
                            Eigen::Vector3d(0.0, 0.0, 0.0025));
    loop.tick();
    contact = loop.status().in_contact;
  }
  EXPECT_TRUE(contact);
  EXPECT_FALSE(loop.status().collision);
}

// The same target streamed on keeps the stopped board where it is; the obstacle gone, it goes
// on after collision_resume_s; another target ends a collision at once.
TEST(CollisionReactionClosedLoop, TheBoardGoesOnWhenTheWayIsFreeOrToAnotherTargetAtOnce) {
  const ControllerConfig c;
  hwall::sim::ClosedLoop loop(hwall::testing::codeRigLoopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const Eigen::Vector3d p0 = loop.truth().X_BasePanel.translation();
  const Pad pad{p0 + Eigen::Vector3d(0.0, 0.10, 0.0), Eigen::Vector3d::UnitY()};
  const HapticTarget wall = wallAt(p0 + Eigen::Vector3d(0.0, 0.25, 0.0), 4);
  loop.streamTarget(wall);
  for (int i = 0; i < 1500 && !loop.status().collision; ++i) {
    pad.apply(loop);
    loop.tick();
  }
  ASSERT_TRUE(loop.status().collision);
  // The pad taken away: still stopped until the force has been gone for collision_resume_s.
  const double t_free = loop.time_s();
  double t_going = -1.0;
  bool arrived = false;
  for (int i = 0; i < 4000 && !arrived; ++i) {
    loop.tick();
    if (t_going < 0.0 && !loop.status().collision) t_going = loop.time_s();
    arrived = loop.status().board_arrived;
  }
  ASSERT_GT(t_going, 0.0);
  EXPECT_GE(t_going - t_free, c.collision_resume_s - 1e-9);
  ASSERT_TRUE(arrived);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 0.005);
  EXPECT_FALSE(loop.status().goal_stalled);

  // Blocked again on the way back; a new target (another id) goes elsewhere at once.
  const Pad pad_back{p0 + Eigen::Vector3d(0.0, 0.15, 0.0), -Eigen::Vector3d::UnitY()};
  loop.streamTarget(wallAt(p0, 5));
  for (int i = 0; i < 1500 && !loop.status().collision; ++i) {
    pad_back.apply(loop);
    loop.tick();
  }
  ASSERT_TRUE(loop.status().collision);
  for (int i = 0; i < 200; ++i) {
    pad_back.apply(loop);
    loop.tick();
  }
  EXPECT_TRUE(loop.status().collision) << "the same target re-sent moved the stopped board on";
  const HapticTarget up = wallAt(loop.truth().X_BasePanel.translation() + Eigen::Vector3d(0.0, 0.05, 0.10), 6);
  loop.streamTarget(up);
  loop.tick();
  EXPECT_FALSE(loop.status().collision);
  arrived = false;
  for (int i = 0; i < 3000 && !arrived; ++i) {
    loop.tick();
    arrived = loop.status().board_arrived;
  }
  EXPECT_TRUE(arrived);
}

// A user pulls the waiting board toward themselves (along +n, from behind: no contact) with
// 80 N for 0.5 s. Before, the approach spring held it 13 mm out and it sprang back at the
// release; now it yields beyond collision_yield_N, springs back by at most that, and goes
// back to its wall once the pull has been gone for collision_resume_s.
TEST(CollisionReactionClosedLoop, APullFromBehindIsYieldedToAndTheBoardSpringsBackGently) {
  const ControllerConfig c;
  hwall::sim::ClosedLoop loop(hwall::testing::codeRigLoopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const HapticTarget wall = wallAt(loop.truth().X_BasePanel.translation() + Eigen::Vector3d(0.0, 0.05, 0.0), 7);
  loop.streamTarget(wall);
  bool arrived = false;
  for (int i = 0; i < 3000 && !arrived; ++i) {
    loop.tick();
    arrived = loop.status().board_arrived;
  }
  ASSERT_TRUE(arrived);
  const Eigen::Vector3d n = loop.truth().X_BasePanel.linear().col(2);
  bool collision = false;
  for (int i = 0; i < 500; ++i) {
    loop.applyExternalForce("board_link", 80.0 * n, Eigen::Vector3d(0.0, 0.0, 0.0025));
    loop.tick();
    ASSERT_FALSE(loop.status().in_contact);
    collision = collision || loop.status().collision;
  }
  ASSERT_TRUE(collision);
  const double spring_N = c.approach_stiffness_N_per_m *
                          (loop.status().X_BasePanelRef.translation() - loop.truth().X_BasePanel.translation()).norm();
  EXPECT_LT(spring_N, c.collision_yield_N + 10.0);
  // Let go: the board springs back toward its reference, no faster than the undamped bound of
  // a spring let go at collision_yield_N, F / sqrt(K m) (the old 80 N: 0.52 m/s).
  double v_max = 0.0;
  for (int i = 0; i < 300; ++i) {
    loop.tick();
    v_max = std::max(v_max, loop.truth().v_BasePanel_mps.norm());
  }
  EXPECT_LT(v_max, c.collision_yield_N / std::sqrt(c.approach_stiffness_N_per_m * c.effective_mass_kg));
  arrived = false;
  for (int i = 0; i < 4000 && !arrived; ++i) {
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop);
    arrived = loop.status().board_arrived;
  }
  EXPECT_TRUE(arrived);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 0.005);
}

// The realistic rig (sim.yaml, controller.yaml): bench_stalled_goal's first case of seed 11
// as it was (a pad normal to the path half way; the board meets it at about 0.7 m/s, in no
// direction of its face). Before the reaction every such case ended in a joint velocity
// SAFE_STOP within 0.1 s of the impact.
TEST(CollisionReactionClosedLoop, OnTheRealisticRigAnObstacleMetAtSpeedStopsTheBoardWithoutASafeStop) {
  hwall::sim::ClosedLoop loop(hwall::bench::demoLoopConfig());
  for (int i = 0; i < 200; ++i) loop.tick();
  const Eigen::Vector3d start = loop.truth().X_BasePanel.translation();
  const Eigen::Vector3d goal(0.744, 0.132, 0.228);
  const Pad pad{start + 0.5 * (goal - start), (goal - start).normalized()};
  loop.streamTarget(wallAt(goal, 1, 17.1 * M_PI / 180.0));
  double t_stalled = -1.0, t_met = -1.0;
  for (int i = 0; i < 3000; ++i) {
    const double f_N = pad.apply(loop);
    if (t_met < 0.0 && f_N > 0.0) t_met = loop.time_s();
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop)
        << "at " << loop.time_s() << " s: " << hwall::control::toString(loop.status().fault);
    if (t_stalled < 0.0 && loop.status().goal_stalled) t_stalled = loop.time_s();
  }
  ASSERT_GT(t_met, 0.0);
  ASSERT_GT(t_stalled, 0.0);
  EXPECT_LT(t_stalled - t_met, 0.5 + 0.2);  // the stop itself (the rebound) plus the report's 0.5 s
  EXPECT_TRUE(loop.status().goal_stalled);
  EXPECT_GT(loop.status().goal_error_m, 0.05);
}

}  // namespace
