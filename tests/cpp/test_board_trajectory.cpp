#include "hwall/control/board_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hwall/geometry/angles.hpp"

namespace {

using hwall::control::boardPose;
using hwall::control::BoardMotionLimits;
using hwall::control::BoardPath;
using hwall::control::BoardState;
using hwall::control::BoardTrajectory;
using hwall::control::TrajectoryResult;
using hwall::geometry::kPi;

constexpr double kTick_s = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct AxisLimits {
  double speed;
  double accel;
  double jerk;
};

AxisLimits axisLimits(const BoardMotionLimits& limits, int axis) {
  if (axis == 3) {
    return {limits.yaw_rate_rad_s, limits.yaw_accel_rad_s2, limits.yaw_jerk_rad_s3};
  }
  return {limits.speed_mps, limits.accel_mps2, limits.jerk_mps3};
}

// The analytic minimum duration of a rest-to-rest move of one coordinate with a quintic:
// its peaks are 15/8 D/T, 10/sqrt(3) D/T^2 and 60 D/T^3.
double restToRestBound_s(double distance, const AxisLimits& limits) {
  const double d = std::fabs(distance);
  return std::max({1.875 * d / limits.speed, std::sqrt(5.7735026919 * d / limits.accel),
                   std::cbrt(60.0 * d / limits.jerk)});
}

// Watches a reference sampled every tick: speed, acceleration and jerk within the limits,
// the jerk also by finite differences of the acceleration (so a jump of the acceleration or the
// velocity across a re-plan shows up as a jerk or acceleration far above the limit).
class LimitMonitor {
 public:
  explicit LimitMonitor(const BoardMotionLimits& limits) : limits_(limits) {}

  void start(const BoardState& state) {
    previous_ = state;
    check(state, 0.0);
  }

  // Checks a state one tick of dt_s after the previous one; false (with a message) on the
  // first violation.
  ::testing::AssertionResult next(const BoardState& state, double dt_s) {
    auto result = check(state, dt_s);
    previous_ = state;
    return result;
  }

  // The largest |v|, |a| and tick-mean |j| seen, as fractions of their limits.
  double peak_speed_ratio = 0.0;
  double peak_accel_ratio = 0.0;
  double peak_jerk_ratio = 0.0;

 private:
  ::testing::AssertionResult check(const BoardState& state, double dt_s) {
    constexpr double kRounding = 1e-6;  // relative: limits are met to rounding, not better
    for (int i = 0; i < 4; ++i) {
      const AxisLimits axis = axisLimits(limits_, i);
      const double speed_ratio = std::fabs(state.vel[i]) / axis.speed;
      const double accel_ratio = std::fabs(state.acc[i]) / axis.accel;
      peak_speed_ratio = std::max(peak_speed_ratio, speed_ratio);
      peak_accel_ratio = std::max(peak_accel_ratio, accel_ratio);
      if (speed_ratio > 1.0 + kRounding || accel_ratio > 1.0 + kRounding) {
        return ::testing::AssertionFailure()
               << "axis " << i << ": speed " << state.vel[i] << " accel " << state.acc[i];
      }
      if (dt_s > 0.0) {
        // Mean acceleration and jerk over the tick; each is bounded by its peak.
        const double mean_accel = (state.vel[i] - previous_.vel[i]) / dt_s;
        const double mean_jerk = (state.acc[i] - previous_.acc[i]) / dt_s;
        const double mean_speed = (state.pos[i] - previous_.pos[i]) / dt_s;
        const double jerk_ratio = std::fabs(mean_jerk) / axis.jerk;
        peak_jerk_ratio = std::max(peak_jerk_ratio, jerk_ratio);
        if (jerk_ratio > 1.0 + kRounding || std::fabs(mean_accel) > axis.accel * (1.0 + kRounding) ||
            std::fabs(mean_speed) > axis.speed * (1.0 + kRounding)) {
          return ::testing::AssertionFailure()
                 << "axis " << i << ": over one tick, mean speed " << mean_speed
                 << " mean accel " << mean_accel << " mean jerk " << mean_jerk;
        }
      }
    }
    return ::testing::AssertionSuccess();
  }

  BoardMotionLimits limits_;
  BoardState previous_;
};

// From rest at the origin, heads for x = 2 m (speed-limited: full speed in the middle) and
// steps, checking every tick, to half the move's duration; returns whether every tick kept
// the limits. The reference then cruises at the speed limit.
::testing::AssertionResult runToMidCruise(BoardTrajectory& trajectory, LimitMonitor& monitor) {
  trajectory.reset({0.0, 0.0, 0.0}, 0.0);
  trajectory.setGoal({2.0, 0.0, 0.0}, 0.0);
  const int half_ticks = static_cast<int>(std::lround(trajectory.remainingTime_s() / kTick_s)) / 2;
  monitor.start(trajectory.state());
  for (int tick = 0; tick < half_ticks; ++tick) {
    trajectory.step(kTick_s);
    ::testing::AssertionResult ok = monitor.next(trajectory.state(), kTick_s);
    if (!ok) return ok << " (tick " << tick << ")";
  }
  return ::testing::AssertionSuccess();
}

// Steps until the reference arrives (at most max_s), checking every tick; returns the ticks.
int runToArrival(BoardTrajectory& trajectory, LimitMonitor& monitor, double max_s = 60.0) {
  int ticks = 0;
  while (!trajectory.arrived()) {
    EXPECT_NE(trajectory.step(kTick_s), TrajectoryResult::kInvalidInput);
    ++ticks;
    const auto ok = monitor.next(trajectory.state(), kTick_s);
    if (!ok) {
      ADD_FAILURE() << "tick " << ticks << ": " << ok.message();
      break;
    }
    if (ticks > max_s / kTick_s) {
      ADD_FAILURE() << "did not arrive within " << max_s << " s";
      break;
    }
  }
  return ticks;
}

void expectSameState(const BoardState& a, const BoardState& b) {
  EXPECT_EQ(a.pos, b.pos);
  EXPECT_EQ(a.vel, b.vel);
  EXPECT_EQ(a.acc, b.acc);
}

TEST(BoardPose, ColumnsAreTangentUpNormal) {
  for (const double yaw : {0.0, 0.3, -1.2, kPi, 2.5, -3.0}) {
    const Eigen::Vector3d p(0.7, -0.2, 0.35);
    const Eigen::Isometry3d X = boardPose(p, yaw);
    const Eigen::Matrix3d R = X.linear();
    EXPECT_TRUE(R.col(0).isApprox(Eigen::Vector3d(-std::sin(yaw), std::cos(yaw), 0.0), 1e-15));
    EXPECT_TRUE(R.col(1).isApprox(Eigen::Vector3d::UnitZ(), 1e-15));
    EXPECT_TRUE(R.col(2).isApprox(Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0), 1e-15));
    EXPECT_TRUE((R.transpose() * R).isIdentity(1e-15));
    EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
    EXPECT_EQ(X.translation(), p);
  }
}

TEST(BoardTrajectoryLimits, DefaultsAreValid) { EXPECT_NO_THROW(BoardTrajectory::validate({})); }

TEST(BoardTrajectoryLimits, EveryBadFieldIsNamed) {
  struct Field {
    const char* name;
    double BoardMotionLimits::*member;
  };
  const Field fields[] = {
      {"speed_mps", &BoardMotionLimits::speed_mps},
      {"accel_mps2", &BoardMotionLimits::accel_mps2},
      {"jerk_mps3", &BoardMotionLimits::jerk_mps3},
      {"yaw_rate_rad_s", &BoardMotionLimits::yaw_rate_rad_s},
      {"yaw_accel_rad_s2", &BoardMotionLimits::yaw_accel_rad_s2},
      {"yaw_jerk_rad_s3", &BoardMotionLimits::yaw_jerk_rad_s3},
      {"replan_tolerance_m", &BoardMotionLimits::replan_tolerance_m},
      {"replan_tolerance_rad", &BoardMotionLimits::replan_tolerance_rad},
      {"min_arc_radius_m", &BoardMotionLimits::min_arc_radius_m},
  };
  for (const Field& field : fields) {
    for (const double bad : {0.0, -1.0, kNaN, kInf}) {
      BoardMotionLimits limits;
      limits.*field.member = bad;
      try {
        BoardTrajectory::validate(limits);
        ADD_FAILURE() << field.name << " = " << bad << " was accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(field.name), std::string::npos) << e.what();
      }
      EXPECT_THROW(BoardTrajectory{limits}, std::invalid_argument) << field.name;
    }
  }
}

TEST(BoardTrajectory, ResetRestsAtThePose) {
  BoardTrajectory trajectory;
  trajectory.reset({0.8, 0.1, 0.4}, 0.3);
  EXPECT_TRUE(trajectory.arrived());
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d(0.8, 0.1, 0.4, 0.3));
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d(0.8, 0.1, 0.4, 0.3));
  EXPECT_TRUE(trajectory.state().vel.isZero(0.0));
  EXPECT_TRUE(trajectory.state().acc.isZero(0.0));
  EXPECT_EQ(trajectory.remainingTime_s(), 0.0);
  EXPECT_EQ(trajectory.step(kTick_s), TrajectoryResult::kArrived);
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d(0.8, 0.1, 0.4, 0.3));
  // A non-finite pose is rejected without a throw (reset runs in the control loop) and
  // changes nothing, even while moving.
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  EXPECT_TRUE(noexcept(trajectory.reset(origin, 0.0)));
  trajectory.setGoal({0.9, 0.1, 0.4}, 0.3);
  trajectory.step(kTick_s);
  const BoardState before = trajectory.state();
  const Eigen::Vector4d goal_before = trajectory.goal();
  EXPECT_EQ(trajectory.reset({kNaN, 0.0, 0.0}, 0.0), TrajectoryResult::kInvalidInput);
  EXPECT_EQ(trajectory.reset({0.0, 0.0, 0.0}, kInf), TrajectoryResult::kInvalidInput);
  EXPECT_EQ(trajectory.state().pos, before.pos);
  EXPECT_EQ(trajectory.state().vel, before.vel);
  EXPECT_EQ(trajectory.goal(), goal_before);
  EXPECT_FALSE(trajectory.arrived());
  EXPECT_EQ(trajectory.reset({0.8, 0.1, 0.4}, 0.3), TrajectoryResult::kArrived);
}

TEST(BoardTrajectory, RestToRestReachesTheGoalExactlyAtRest) {
  BoardTrajectory trajectory;
  trajectory.reset({0.6, -0.3, 0.2}, -0.4);
  const Eigen::Vector3d p_goal(0.9, 0.25, 0.55);
  const double yaw_goal = 0.5;
  ASSERT_EQ(trajectory.setGoal(p_goal, yaw_goal), TrajectoryResult::kMoving);
  const double duration_s = trajectory.remainingTime_s();
  LimitMonitor monitor(trajectory.limits());
  monitor.start(trajectory.state());
  const int ticks = runToArrival(trajectory, monitor);
  EXPECT_EQ(ticks, static_cast<int>(std::lround(duration_s / kTick_s)));
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d(0.9, 0.25, 0.55, 0.5));
  EXPECT_TRUE(trajectory.state().vel.isZero(0.0));
  EXPECT_TRUE(trajectory.state().acc.isZero(0.0));
  EXPECT_TRUE(trajectory.pose().isApprox(boardPose(p_goal, yaw_goal), 1e-15));
}

TEST(BoardTrajectory, RestToRestDurationIsTheAnalyticMinimum) {
  const BoardMotionLimits limits;
  // Short moves are jerk-limited, middle ones acceleration-limited, long ones speed-limited.
  for (const double distance : {1e-4, 0.003, 0.02, 0.08, 0.3, 0.9, 2.0}) {
    for (int axis = 0; axis < 4; ++axis) {
      for (const double sign : {1.0, -1.0}) {
        BoardTrajectory trajectory(limits);
        const Eigen::Vector4d start(0.5, 0.0, 0.3, 0.1);
        trajectory.reset(start.head<3>(), start[3]);
        Eigen::Vector4d goal = start;
        goal[axis] += sign * distance;
        trajectory.setGoal(goal.head<3>(), goal[3]);
        const double bound_s = restToRestBound_s(goal[axis] - start[axis], axisLimits(limits, axis));
        const double duration_s = trajectory.remainingTime_s();
        EXPECT_GE(duration_s, bound_s - 1e-9) << "axis " << axis << " distance " << distance;
        EXPECT_LE(duration_s, bound_s + kTick_s + 1e-9) << "axis " << axis << " distance " << distance;
        LimitMonitor monitor(limits);
        monitor.start(trajectory.state());
        runToArrival(trajectory, monitor);
        EXPECT_EQ(trajectory.state().pos, goal);
        if (distance == 2.0) {
          // Speed-limited: the board reaches full speed (to the 1 ms rounding of the duration).
          EXPECT_GT(monitor.peak_speed_ratio, 0.999) << "axis " << axis;
        }
      }
    }
  }
}

TEST(BoardTrajectory, AllCoordinatesShareTheDurationOfTheSlowest) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  trajectory.reset({0.5, 0.0, 0.3}, 0.0);
  const Eigen::Vector4d move(0.4, -0.05, 0.2, 0.9);
  trajectory.setGoal(Eigen::Vector3d(0.9, -0.05, 0.5), 0.9);
  double bound_s = 0.0;
  for (int i = 0; i < 4; ++i) {
    bound_s = std::max(bound_s, restToRestBound_s(move[i], axisLimits(limits, i)));
  }
  EXPECT_GE(trajectory.remainingTime_s(), bound_s - 1e-9);
  EXPECT_LE(trajectory.remainingTime_s(), bound_s + kTick_s + 1e-9);
  // A straight line in the 4-D pose space: each coordinate covers the same fraction.
  for (int tick = 0; tick < 300; ++tick) {
    trajectory.step(kTick_s);
  }
  const Eigen::Vector4d covered = trajectory.state().pos - Eigen::Vector4d(0.5, 0.0, 0.3, 0.0);
  for (int i = 1; i < 4; ++i) {
    EXPECT_NEAR(covered[i] / move[i], covered[0] / move[0], 1e-12);
  }
}

TEST(BoardTrajectory, TwistAndAccelAreTheReferenceDerivatives) {
  BoardTrajectory trajectory;
  trajectory.reset({0.5, 0.0, 0.3}, 0.0);
  trajectory.setGoal({0.8, 0.2, 0.1}, 0.6);
  for (int tick = 0; tick < 150; ++tick) {
    trajectory.step(kTick_s);
  }
  const BoardState& s = trajectory.state();
  Eigen::Matrix<double, 6, 1> V;
  V << s.vel[0], s.vel[1], s.vel[2], 0.0, 0.0, s.vel[3];
  Eigen::Matrix<double, 6, 1> A;
  A << s.acc[0], s.acc[1], s.acc[2], 0.0, 0.0, s.acc[3];
  EXPECT_EQ(trajectory.twist(), V);
  EXPECT_EQ(trajectory.accel(), A);
  EXPECT_GT(std::fabs(s.vel[3]), 0.0);
  EXPECT_TRUE(trajectory.pose().isApprox(boardPose(s.pos.head<3>(), s.pos[3]), 1e-15));
}

TEST(BoardTrajectory, RandomGoalsAndRetargetsKeepTheLimits) {
  // Fixed seed: the same hundreds of cases every run.
  std::mt19937 rng(20240611u);
  std::uniform_real_distribution<double> x(0.4, 1.2), y(-0.6, 0.6), z(-0.2, 0.6);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> jitter(0.0, 0.02);
  std::uniform_int_distribution<int> retarget_count(0, 5);
  std::uniform_int_distribution<int> ticks_until_retarget(1, 1200);
  int via_rest = 0;  // re-targets where stopping first was sooner (goal pending)
  int retargets = 0;
  double peak_speed = 0.0, peak_accel = 0.0, peak_jerk = 0.0;
  for (int run = 0; run < 300; ++run) {
    BoardTrajectory trajectory;
    trajectory.reset({x(rng), y(rng), z(rng)}, yaw(rng));
    Eigen::Vector3d p_goal(x(rng), y(rng), z(rng));
    double yaw_goal = yaw(rng);
    trajectory.setGoal(p_goal, yaw_goal);
    LimitMonitor monitor(trajectory.limits());
    monitor.start(trajectory.state());
    const int retarget_total = retarget_count(rng);
    for (int r = 0; r < retarget_total; ++r) {
      const int ticks = ticks_until_retarget(rng);
      for (int tick = 0; tick < ticks && !trajectory.arrived(); ++tick) {
        trajectory.step(kTick_s);
        ASSERT_TRUE(monitor.next(trajectory.state(), kTick_s)) << "run " << run;
      }
      // Big jumps (a new wall), small drifts (the predicted point), or turns across +-pi.
      const double kind = unit(rng);
      if (kind < 0.4) {
        p_goal = {x(rng), y(rng), z(rng)};
        yaw_goal = yaw(rng);
      } else if (kind < 0.8) {
        p_goal += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
        yaw_goal += jitter(rng);
      } else {
        yaw_goal = trajectory.state().pos[3] + (unit(rng) < 0.5 ? 1.0 : -1.0) * (kPi - 0.1);
      }
      const BoardState before = trajectory.state();
      ASSERT_NE(trajectory.setGoal(p_goal, yaw_goal), TrajectoryResult::kInvalidInput);
      // A re-plan starts from the current state: nothing jumps.
      expectSameState(trajectory.state(), before);
      ++retargets;
      via_rest += trajectory.goalPending() ? 1 : 0;
    }
    runToArrival(trajectory, monitor);
    peak_speed = std::max(peak_speed, monitor.peak_speed_ratio);
    peak_accel = std::max(peak_accel, monitor.peak_accel_ratio);
    peak_jerk = std::max(peak_jerk, monitor.peak_jerk_ratio);
    ASSERT_TRUE(trajectory.arrived()) << "run " << run;
    EXPECT_TRUE(trajectory.state().pos.head<3>() == p_goal) << "run " << run;
    EXPECT_NEAR(hwall::geometry::angleDifference(trajectory.state().pos[3], yaw_goal), 0.0, 1e-12);
    EXPECT_TRUE(trajectory.state().vel.isZero(0.0));
    EXPECT_TRUE(trajectory.state().acc.isZero(0.0));
  }
  std::printf("retargets: %d, of which stopped first: %d; peaks / limits: speed %.6f "
              "accel %.6f jerk (tick mean) %.6f\n",
              retargets, via_rest, peak_speed, peak_accel, peak_jerk);
}

TEST(BoardTrajectory, RetargetWhileMovingIsContinuousAndNotSlow) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  trajectory.reset({0.5, 0.0, 0.3}, 0.0);
  trajectory.setGoal({1.0, 0.2, 0.3}, 0.3);
  LimitMonitor monitor(limits);
  monitor.start(trajectory.state());
  for (int tick = 0; tick < 250; ++tick) {
    trajectory.step(kTick_s);
    ASSERT_TRUE(monitor.next(trajectory.state(), kTick_s));
  }
  const BoardState before = trajectory.state();
  const double remaining_s = trajectory.remainingTime_s();
  // The predicted contact point moved 1 cm further: the new quintic starts where the board is,
  // with its velocity and acceleration, and takes about as long as the rest of the old one.
  ASSERT_EQ(trajectory.setGoal({1.01, 0.2, 0.3}, 0.3), TrajectoryResult::kMoving);
  EXPECT_FALSE(trajectory.goalPending());
  expectSameState(trajectory.state(), before);
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d(1.01, 0.2, 0.3, 0.3));
  EXPECT_LT(trajectory.remainingTime_s(), remaining_s * 1.05 + kTick_s);
  runToArrival(trajectory, monitor);
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d(1.01, 0.2, 0.3, 0.3));
}

TEST(BoardTrajectory, GoalJumpingBehindAFastBoardStillKeepsTheLimits) {
  // Accelerating hard toward +x, then the goal jumps back behind the board and sideways: the
  // hardest case for a single quintic. Whatever the planner does, the limits hold and the
  // board ends at the new goal.
  const BoardMotionLimits limits;
  for (int ticks_before = 50; ticks_before <= 1500; ticks_before += 50) {
    BoardTrajectory trajectory(limits);
    trajectory.reset({0.0, 0.0, 0.0}, 0.0);
    trajectory.setGoal({2.0, 1.5, -1.0}, 2.0);
    LimitMonitor monitor(limits);
    monitor.start(trajectory.state());
    for (int tick = 0; tick < ticks_before; ++tick) {
      trajectory.step(kTick_s);
      ASSERT_TRUE(monitor.next(trajectory.state(), kTick_s));
    }
    const BoardState before = trajectory.state();
    trajectory.setGoal({-1.0, -1.0, 1.0}, -2.0);
    expectSameState(trajectory.state(), before);
    runToArrival(trajectory, monitor);
    EXPECT_EQ(trajectory.state().pos.head<3>(), Eigen::Vector3d(-1.0, -1.0, 1.0)) << ticks_before;
    EXPECT_NEAR(hwall::geometry::angleDifference(trajectory.state().pos[3], -2.0), 0.0, 1e-12);
  }
}

TEST(BoardTrajectory, ReversalAtFullSpeedStopsFirstAndGoesFromRest) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  LimitMonitor monitor(limits);
  ASSERT_TRUE(runToMidCruise(trajectory, monitor));
  const BoardState cruise = trajectory.state();
  ASSERT_NEAR(cruise.vel[0], limits.speed_mps, 1e-3);
  // Back to the start: a single quintic would swing far out and crawl back.
  ASSERT_EQ(trajectory.setGoal({0.0, 0.0, 0.0}, 0.0), TrajectoryResult::kMoving);
  EXPECT_TRUE(trajectory.goalPending());
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d::Zero());
  const double v = cruise.vel[0];
  const double brake_s = std::max(1.5 * v / limits.accel_mps2, std::sqrt(6.0 * v / limits.jerk_mps3));
  EXPECT_LE(trajectory.remainingTime_s(), brake_s * 1.01 + kTick_s);
  const double brake_end_m = cruise.pos[0] + v * trajectory.remainingTime_s() / 2.0;
  const double expected_s = trajectory.remainingTime_s() +
                            restToRestBound_s(brake_end_m, axisLimits(limits, 0));
  const int ticks = runToArrival(trajectory, monitor);
  EXPECT_FALSE(trajectory.goalPending());
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d::Zero());
  EXPECT_LE(ticks * kTick_s, expected_s * 1.01 + 2.0 * kTick_s);
  EXPECT_GE(ticks * kTick_s, expected_s * 0.99);
}

TEST(BoardTrajectory, GoalJitterBelowToleranceDoesNotReplan) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  BoardTrajectory twin(limits);
  for (BoardTrajectory* t : {&trajectory, &twin}) {
    t->reset({0.5, 0.0, 0.3}, 0.0);
    t->setGoal({0.9, 0.1, 0.4}, 0.2);
  }
  for (int tick = 0; tick < 200; ++tick) {
    trajectory.step(kTick_s);
    twin.step(kTick_s);
  }
  const double remaining_s = trajectory.remainingTime_s();
  const double below_m = 0.6 * limits.replan_tolerance_m;
  const double below_rad = 0.6 * limits.replan_tolerance_rad;
  EXPECT_EQ(trajectory.setGoal({0.9 + below_m, 0.1, 0.4}, 0.2 - below_rad), TrajectoryResult::kMoving);
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d(0.9, 0.1, 0.4, 0.2));
  EXPECT_EQ(trajectory.remainingTime_s(), remaining_s);
  for (int tick = 0; tick < 100; ++tick) {
    trajectory.step(kTick_s);
    twin.step(kTick_s);
  }
  expectSameState(trajectory.state(), twin.state());
  // Drift adds up against the goal being followed, not against the last request: a second
  // step of the same size is past the tolerance and re-plans.
  EXPECT_EQ(trajectory.setGoal({0.9 + 2.0 * below_m, 0.1, 0.4}, 0.2), TrajectoryResult::kMoving);
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d(0.9 + 2.0 * below_m, 0.1, 0.4, 0.2));
  EXPECT_NE(trajectory.remainingTime_s(), twin.remainingTime_s());
  // A yaw change alone past its tolerance re-plans too.
  EXPECT_EQ(trajectory.setGoal({0.9 + 2.0 * below_m, 0.1, 0.4}, 0.2 + 2.0 * below_rad),
            TrajectoryResult::kMoving);
  EXPECT_NEAR(trajectory.goal()[3], 0.2 + 2.0 * below_rad, 1e-15);
}

TEST(BoardTrajectory, AnyGoalChangeAfterArrivalMoves) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  trajectory.reset({0.5, 0.0, 0.3}, 0.0);
  // The same goal: nothing to do.
  EXPECT_EQ(trajectory.setGoal({0.5, 0.0, 0.3}, 0.0), TrajectoryResult::kArrived);
  EXPECT_TRUE(trajectory.arrived());
  // Well below the tolerance, but at rest there is time to be exact.
  const Eigen::Vector3d p_goal(0.5 + 0.1 * limits.replan_tolerance_m, 0.0, 0.3);
  EXPECT_EQ(trajectory.setGoal(p_goal, 0.0), TrajectoryResult::kMoving);
  LimitMonitor monitor(limits);
  monitor.start(trajectory.state());
  runToArrival(trajectory, monitor);
  EXPECT_EQ(trajectory.state().pos.head<3>(), p_goal);
}

TEST(BoardTrajectory, YawTakesTheShortWayAcrossPi) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  trajectory.reset({0.5, 0.0, 0.3}, 3.0);
  trajectory.setGoal({0.5, 0.0, 0.3}, -3.0);  // 0.28 rad counter-clockwise, not 6 rad back
  const double unwrapped = -3.0 + 2.0 * kPi;
  EXPECT_NEAR(trajectory.goal()[3], unwrapped, 1e-15);
  EXPECT_LE(trajectory.remainingTime_s(),
            restToRestBound_s(unwrapped - 3.0, axisLimits(limits, 3)) + kTick_s + 1e-9);
  double previous_yaw = 3.0;
  while (!trajectory.arrived()) {
    trajectory.step(kTick_s);
    const double yaw = trajectory.state().pos[3];
    ASSERT_GE(yaw, previous_yaw);
    ASSERT_LE(yaw, unwrapped + 1e-15);
    previous_yaw = yaw;
  }
  const Eigen::Vector3d n = trajectory.pose().linear().col(2);
  EXPECT_TRUE(n.isApprox(Eigen::Vector3d(std::cos(-3.0), std::sin(-3.0), 0.0), 1e-12));

  // After turns that left the reference yaw far from (-pi, pi], the goal is unwrapped next to it.
  trajectory.reset({0.5, 0.0, 0.3}, 3.0 + 4.0 * kPi);
  trajectory.setGoal({0.5, 0.0, 0.3}, 0.1);
  EXPECT_NEAR(trajectory.goal()[3], 0.1 + 4.0 * kPi, 1e-12);
  trajectory.setGoal({0.5, 0.0, 0.3}, -3.1);
  EXPECT_NEAR(trajectory.goal()[3], -3.1 + 6.0 * kPi, 1e-12);
}

TEST(BoardTrajectory, NonFiniteGoalIsRejectedAndChangesNothing) {
  BoardTrajectory trajectory;
  BoardTrajectory twin;
  for (BoardTrajectory* t : {&trajectory, &twin}) {
    t->reset({0.5, 0.0, 0.3}, 0.0);
    t->setGoal({0.9, 0.1, 0.4}, 0.2);
    for (int tick = 0; tick < 120; ++tick) {
      t->step(kTick_s);
    }
  }
  const BoardState before = trajectory.state();
  const Eigen::Vector4d goal = trajectory.goal();
  const double remaining_s = trajectory.remainingTime_s();
  EXPECT_EQ(trajectory.setGoal({kNaN, 0.1, 0.4}, 0.2), TrajectoryResult::kInvalidInput);
  EXPECT_EQ(trajectory.setGoal({0.9, kInf, 0.4}, 0.2), TrajectoryResult::kInvalidInput);
  EXPECT_EQ(trajectory.setGoal({0.9, 0.1, 0.4}, kNaN), TrajectoryResult::kInvalidInput);
  EXPECT_EQ(trajectory.setGoal({0.9, 0.1, 0.4}, -kInf), TrajectoryResult::kInvalidInput);
  expectSameState(trajectory.state(), before);
  EXPECT_EQ(trajectory.goal(), goal);
  EXPECT_EQ(trajectory.remainingTime_s(), remaining_s);
  while (!twin.arrived()) {
    trajectory.step(kTick_s);
    twin.step(kTick_s);
    expectSameState(trajectory.state(), twin.state());
  }
  EXPECT_TRUE(trajectory.arrived());
}

TEST(BoardTrajectory, BadTimeStepIsRejectedAndChangesNothing) {
  BoardTrajectory trajectory;
  trajectory.reset({0.5, 0.0, 0.3}, 0.0);
  trajectory.setGoal({0.9, 0.1, 0.4}, 0.2);
  trajectory.step(kTick_s);
  const BoardState before = trajectory.state();
  const double remaining_s = trajectory.remainingTime_s();
  for (const double dt : {0.0, -kTick_s, kNaN, kInf}) {
    EXPECT_EQ(trajectory.step(dt), TrajectoryResult::kInvalidInput) << dt;
  }
  expectSameState(trajectory.state(), before);
  EXPECT_EQ(trajectory.remainingTime_s(), remaining_s);
}

TEST(BoardTrajectory, StopFromCruiseBrakesAsFastAsTheLimitsAllow) {
  const BoardMotionLimits limits;
  BoardTrajectory trajectory(limits);
  LimitMonitor monitor(limits);
  ASSERT_TRUE(runToMidCruise(trajectory, monitor));
  const BoardState cruise = trajectory.state();
  ASSERT_NEAR(cruise.vel[0], limits.speed_mps, 1e-3);
  ASSERT_NEAR(cruise.acc[0], 0.0, 1e-2);
  trajectory.stop();
  // From speed v without acceleration, the brake's peaks are 1.5 v / T and 6 v / T^2.
  const double v = cruise.vel[0];
  const double brake_s = std::max(1.5 * v / limits.accel_mps2, std::sqrt(6.0 * v / limits.jerk_mps3));
  EXPECT_GE(trajectory.remainingTime_s(), brake_s * 0.99);
  EXPECT_LE(trajectory.remainingTime_s(), brake_s * 1.01 + kTick_s);
  // It ends half way between a stop at once and going on at full speed.
  const double expected_end_m = cruise.pos[0] + v * trajectory.remainingTime_s() / 2.0;
  EXPECT_NEAR(trajectory.goal()[0], expected_end_m, 0.02 * v * brake_s);
  expectSameState(trajectory.state(), cruise);
  runToArrival(trajectory, monitor);
  EXPECT_EQ(trajectory.state().pos, trajectory.goal());
  EXPECT_TRUE(trajectory.state().vel.isZero(0.0));
  EXPECT_TRUE(trajectory.state().acc.isZero(0.0));
  EXPECT_LT(trajectory.state().pos[0], 2.0);
}

TEST(BoardTrajectory, StopAnywhereEndsAtRestWithinTheLimitsAndNoLater) {
  std::mt19937 rng(77u);
  std::uniform_real_distribution<double> coordinate(-1.0, 1.0);
  std::uniform_real_distribution<double> fraction(0.0, 1.0);
  for (int run = 0; run < 200; ++run) {
    BoardTrajectory trajectory;
    trajectory.reset(Eigen::Vector3d::Zero(), 0.0);
    trajectory.setGoal({coordinate(rng), coordinate(rng), coordinate(rng)}, 2.0 * coordinate(rng));
    // A re-target first, so the stop also starts from states a fresh plan would not reach.
    const int ticks_first = static_cast<int>(fraction(rng) * trajectory.remainingTime_s() / kTick_s);
    LimitMonitor monitor(trajectory.limits());
    monitor.start(trajectory.state());
    for (int tick = 0; tick < ticks_first; ++tick) {
      trajectory.step(kTick_s);
      ASSERT_TRUE(monitor.next(trajectory.state(), kTick_s)) << "run " << run;
    }
    trajectory.setGoal({coordinate(rng), coordinate(rng), coordinate(rng)}, 2.0 * coordinate(rng));
    const int ticks_second = static_cast<int>(fraction(rng) * trajectory.remainingTime_s() / kTick_s);
    for (int tick = 0; tick < ticks_second; ++tick) {
      trajectory.step(kTick_s);
      ASSERT_TRUE(monitor.next(trajectory.state(), kTick_s)) << "run " << run;
    }
    const double remaining_s = trajectory.remainingTime_s();
    const BoardState before = trajectory.state();
    trajectory.stop();
    expectSameState(trajectory.state(), before);
    EXPECT_LE(trajectory.remainingTime_s(), remaining_s + 1e-12) << "run " << run;
    const Eigen::Vector4d stop_point = trajectory.goal();
    runToArrival(trajectory, monitor);
    EXPECT_EQ(trajectory.state().pos, stop_point) << "run " << run;
    EXPECT_TRUE(trajectory.state().vel.isZero(0.0));
  }
}

TEST(BoardTrajectory, StopAtRestStaysAndDropsTheGoal) {
  BoardTrajectory trajectory;
  trajectory.reset({0.5, 0.0, 0.3}, 0.2);
  trajectory.stop();
  EXPECT_TRUE(trajectory.arrived());
  EXPECT_EQ(trajectory.goal(), Eigen::Vector4d(0.5, 0.0, 0.3, 0.2));
  EXPECT_EQ(trajectory.step(kTick_s), TrajectoryResult::kArrived);
  EXPECT_EQ(trajectory.state().pos, Eigen::Vector4d(0.5, 0.0, 0.3, 0.2));
}

}  // namespace

// ---- cylindrical path coordinates (r, azimuth, z about the base's z axis) ----------------

BoardMotionLimits cylindricalLimits() {
  BoardMotionLimits limits;
  limits.path = BoardPath::kCylindrical;
  return limits;
}

TEST(BoardTrajectoryCylindrical, GoesRoundOnTheArcAndArrivesExactlyAtRest) {
  // Two points 0.8 m from the axis, 90 deg apart: the chord between them passes 0.566 m from
  // the axis, the arc never comes nearer than 0.8 m.
  BoardTrajectory trajectory(cylindricalLimits());
  const Eigen::Vector3d p_start(0.8 * std::cos(0.8), 0.8 * std::sin(0.8), 0.3);
  const Eigen::Vector3d p_goal(0.8 * std::cos(-0.77), 0.8 * std::sin(-0.77), 0.1);
  trajectory.reset(p_start, 0.5);
  trajectory.setGoal(p_goal, -0.4);
  double min_radius = 1e9, max_radius = 0.0, max_arc_speed_mps = 0.0;
  int ticks = 0;
  while (!trajectory.arrived() && ticks < 20000) {
    trajectory.step(kTick_s);
    const double r = trajectory.state().pos.head<2>().norm();
    min_radius = std::min(min_radius, r);
    max_radius = std::max(max_radius, r);
    max_arc_speed_mps = std::max(max_arc_speed_mps, trajectory.state().vel.head<2>().norm());  // r is constant
    ++ticks;
  }
  ASSERT_TRUE(trajectory.arrived());
  EXPECT_NEAR(min_radius, 0.8, 1e-9);
  EXPECT_NEAR(max_radius, 0.8, 1e-9);
  EXPECT_LT((trajectory.state().pos.head<3>() - p_goal).norm(), 1e-12);
  EXPECT_NEAR(trajectory.state().pos[3], -0.4, 1e-12);
  EXPECT_EQ(trajectory.state().vel, Eigen::Vector4d::Zero());
  EXPECT_EQ(trajectory.state().acc, Eigen::Vector4d::Zero());
  EXPECT_LT((trajectory.goal().head<3>() - p_goal).norm(), 1e-12);
  // The azimuth's limits are the linear ones along the arc at its radius: the board moves
  // round at up to speed_mps (1 m/s), 1.25 rad/s at 0.8 m, not at 1 rad/s.
  const double speed_mps = cylindricalLimits().speed_mps;
  EXPECT_LE(max_arc_speed_mps, speed_mps * (1.0 + 1e-9));
  EXPECT_GT(max_arc_speed_mps, 0.95 * speed_mps);
}

// Nearer the axis than 0.4 m the azimuth keeps the limits it has at 0.4 m (2.5 rad/s for
// 1 m/s) instead of speeding up without bound: at 0.2 m the board goes round at 0.5 m/s.
TEST(BoardTrajectoryCylindrical, NearTheAxisTheAzimuthRateStopsGrowing) {
  BoardTrajectory trajectory(cylindricalLimits());
  trajectory.reset({0.2, 0.0, 0.3}, 0.0);
  trajectory.setGoal({0.2 * std::cos(2.5), 0.2 * std::sin(2.5), 0.3}, 0.0);
  double max_rate_rad_s = 0.0;
  while (!trajectory.arrived()) {
    trajectory.step(kTick_s);
    const Eigen::Vector4d& p = trajectory.state().pos;
    const Eigen::Vector4d& v = trajectory.state().vel;
    max_rate_rad_s = std::max(max_rate_rad_s, std::abs(p.x() * v.y() - p.y() * v.x()) / p.head<2>().squaredNorm());
  }
  const double limit_rad_s = cylindricalLimits().speed_mps / 0.4;
  EXPECT_LE(max_rate_rad_s, limit_rad_s * (1.0 + 1e-6));
  EXPECT_GT(max_rate_rad_s, 0.95 * limit_rad_s);
}

TEST(BoardTrajectoryCylindrical, CartesianVelocityAndAccelerationAreThePoseDerivatives) {
  BoardTrajectory trajectory(cylindricalLimits());
  trajectory.reset({0.5, 0.4, 0.3}, 0.2);
  trajectory.setGoal({0.7, -0.5, 0.0}, -0.6);
  // Central differences of the Cartesian state over +-1 ms at several instants of the move.
  constexpr double h = kTick_s;
  std::vector<BoardState> states;
  while (!trajectory.arrived()) {
    trajectory.step(h);
    states.push_back(trajectory.state());
  }
  ASSERT_GT(states.size(), 400u);
  double max_vel_error = 0.0, max_acc_error = 0.0, peak_acc = 0.0;
  for (std::size_t k = 1; k + 1 < states.size(); k += 37) {
    const Eigen::Vector4d vel_fd = (states[k + 1].pos - states[k - 1].pos) / (2.0 * h);
    const Eigen::Vector4d acc_fd = (states[k + 1].vel - states[k - 1].vel) / (2.0 * h);
    max_vel_error = std::max(max_vel_error, (vel_fd - states[k].vel).cwiseAbs().maxCoeff());
    max_acc_error = std::max(max_acc_error, (acc_fd - states[k].acc).cwiseAbs().maxCoeff());
    peak_acc = std::max(peak_acc, states[k].acc.head<3>().norm());
  }
  EXPECT_LT(max_vel_error, 1e-4);   // m/s: O(h^2 jerk)
  EXPECT_LT(max_acc_error, 0.05);   // m/s^2: O(h^2 snap), against peaks of several m/s^2
  EXPECT_GT(peak_acc, 1.0);
  const BoardState& s = states[states.size() / 2];
  EXPECT_EQ(trajectory.twist().head<3>(), trajectory.state().vel.head<3>());
  EXPECT_GT(s.vel.head<3>().norm(), 0.1);
}

TEST(BoardTrajectoryCylindrical, AzimuthTakesTheShortWayAcrossPi) {
  // From behind-left to behind-right of the axis (azimuth 170 deg -> -170 deg): 20 deg round
  // the back, not 340 deg round the front.
  BoardTrajectory trajectory(cylindricalLimits());
  const double deg = kPi / 180.0;
  trajectory.reset({0.8 * std::cos(170 * deg), 0.8 * std::sin(170 * deg), 0.2}, 0.0);
  trajectory.setGoal({0.8 * std::cos(-170 * deg), 0.8 * std::sin(-170 * deg), 0.2}, 0.0);
  double min_x = 1e9, max_x = -1e9;
  while (!trajectory.arrived()) {
    trajectory.step(kTick_s);
    min_x = std::min(min_x, trajectory.state().pos.x());
    max_x = std::max(max_x, trajectory.state().pos.x());
  }
  EXPECT_LT(max_x, -0.78);
  EXPECT_NEAR(min_x, -0.8, 1e-6);  // passes azimuth 180 deg between two 1 ms samples
  EXPECT_NEAR(trajectory.state().pos.y(), 0.8 * std::sin(-170 * deg), 1e-12);
}

TEST(BoardTrajectoryCylindrical, StopEndsAtRestOnTheArc) {
  BoardTrajectory trajectory(cylindricalLimits());
  trajectory.reset({0.0, 0.9, 0.2}, 0.0);
  trajectory.setGoal({0.9, 0.0, 0.2}, 0.0);
  for (int tick = 0; tick < 500; ++tick) trajectory.step(kTick_s);
  ASSERT_FALSE(trajectory.arrived());
  trajectory.stop();
  while (!trajectory.arrived()) trajectory.step(kTick_s);
  EXPECT_NEAR(trajectory.state().pos.head<2>().norm(), 0.9, 1e-9);
  EXPECT_EQ(trajectory.state().vel, Eigen::Vector4d::Zero());
  EXPECT_LT((trajectory.goal() - trajectory.state().pos).norm(), 1e-12);
}
