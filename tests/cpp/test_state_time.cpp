// The robot state's time base (hwall/control/state_time.hpp) on its own, and in the closed
// loop: issue 11's hostile joint state (one message stamped 10^6 s in the future) costs one
// tick, not the session; a real clock jump (every state from some point on in a new time
// base, ahead or back) is a SAFE_STOP that resetFault() leaves.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/control/state_time.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::Fault;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::control::StateTimeOutliers;
using hwall::control::StateTimeVerdict;
using hwall::control::checkStateTime;

TEST(StateTime, OnTimeStatesAreAcceptedAndOutliersRejectedAlone) {
  const ControllerConfig c;  // max_state_gap_s 0.5, 5 states confirm a jump
  StateTimeOutliers o;
  double base = 10.0;
  EXPECT_EQ(checkStateTime(c, 10.001, true, base, o), StateTimeVerdict::kAccepted);
  EXPECT_EQ(base, 10.0) << "the caller moves the base once it has used the state";
  EXPECT_EQ(checkStateTime(c, 10.0 + c.max_state_gap_s, true, base, o), StateTimeVerdict::kAccepted);
  EXPECT_EQ(checkStateTime(c, 1e6, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 10.0, true, base, o), StateTimeVerdict::kRejected) << "a repeat";
  EXPECT_EQ(checkStateTime(c, 9.0, true, base, o), StateTimeVerdict::kRejected) << "from the past";
  EXPECT_EQ(checkStateTime(c, 10.0 + c.max_state_gap_s + 1e-6, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(base, 10.0) << "an outlier must not move the time base";
  EXPECT_EQ(checkStateTime(c, 10.002, true, base, o), StateTimeVerdict::kAccepted);
  EXPECT_EQ(o.count, 0);
  // Before start every time goes.
  EXPECT_EQ(checkStateTime(c, -5.0, false, base, o), StateTimeVerdict::kAccepted);
}

TEST(StateTime, ConsistentOutliersAreAClockJumpThatMovesTheBase) {
  ControllerConfig c;
  c.state_jump_confirm_states = 3;
  StateTimeOutliers o;
  double base = 10.0;
  EXPECT_EQ(checkStateTime(c, 500.000, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 500.001, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 500.002, true, base, o), StateTimeVerdict::kJumpAhead);
  EXPECT_EQ(base, 500.001) << "the base is the previous state of the new clock: one period";
  EXPECT_EQ(checkStateTime(c, 500.003, true, base, o), StateTimeVerdict::kAccepted);

  // Outliers that do not agree among themselves are no clock: each is rejected alone.
  base = 10.0;
  o = StateTimeOutliers{};
  EXPECT_EQ(checkStateTime(c, 500.0, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 900.0, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 1.0, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 1.001, true, base, o), StateTimeVerdict::kRejected);
  EXPECT_EQ(checkStateTime(c, 1.002, true, base, o), StateTimeVerdict::kJumpBack) << "a clock that went back";
  EXPECT_EQ(base, 1.001);
  EXPECT_EQ(hwall::control::stateTimeFault(StateTimeVerdict::kJumpBack), Fault::kStateTimeGoesBack);
  EXPECT_EQ(hwall::control::stateTimeFault(StateTimeVerdict::kJumpAhead), Fault::kStateTimeJump);
  EXPECT_EQ(hwall::control::stateTimeFault(StateTimeVerdict::kRejected), Fault::kStateTimeRejected);
}

hwall::sim::ClosedLoopConfig loopConfig() { return hwall::testing::codeRigLoopConfig(); }

double panelTravel_m(hwall::sim::ClosedLoop& loop, const Eigen::Vector3d& p0) {
  return (loop.truth().X_BasePanel.translation() - p0).norm();
}

TEST(StateTimeClosedLoop, OneStateFromTheFarFutureCostsOneTickNotTheSession) {
  // Issue 11: one /iiwa/joint_states stamped 10^6 s ahead put the controller in SAFE_STOP
  // ("robot state time did not advance") for good, and reset_fault refused every time.
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const Eigen::Vector3d p0 = loop.truth().X_BasePanel.translation();
  const Eigen::VectorXd tau_before = loop.torqueCommand_Nm();
  loop.tick([](RobotState& s) { s.t_s += 1e6; });
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kStateTimeRejected);
  EXPECT_EQ(loop.torqueCommand_Nm(), tau_before) << "a skipped state holds the last command";
  bool never_stopped = true;
  for (int i = 0; i < 500; ++i) {
    loop.tick();
    never_stopped = never_stopped && loop.status().mode != Mode::kSafeStop;
  }
  EXPECT_TRUE(never_stopped) << hwall::control::toString(loop.status().fault);
  EXPECT_LT(panelTravel_m(loop, p0), 2e-3);
  // The controller still follows a target afterwards.
  hwall::control::HapticTarget wall;
  wall.kind = hwall::control::TargetKind::kStaticWall;
  wall.target_id = 3;
  wall.p_BaseContact_m = Eigen::Vector3d(0.85, -0.05, 0.45);
  loop.streamTarget(wall);
  for (int i = 0; i < 2000; ++i) loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 3e-3);
}

TEST(StateTimeClosedLoop, RepeatedAndOldStatesAreSkipped) {
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const double t_seen = loop.lastSeenTime_s();
  loop.tick([&](RobotState& s) { s.t_s = t_seen; });  // a duplicate
  EXPECT_EQ(loop.status().fault, Fault::kStateTimeRejected);
  loop.tick([&](RobotState& s) { s.t_s = t_seen - 0.5; });  // out of order
  EXPECT_EQ(loop.status().fault, Fault::kStateTimeRejected);
  for (int i = 0; i < 100; ++i) loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
}

class ClockJump : public ::testing::TestWithParam<double> {};

TEST_P(ClockJump, EveryStateInANewTimeBaseIsASafeStopThatResetLeaves) {
  const double offset_s = GetParam();
  hwall::sim::ClosedLoop loop(loopConfig());
  for (int i = 0; i < 100; ++i) loop.tick();
  const Eigen::Vector3d p0 = loop.truth().X_BasePanel.translation();
  const auto shifted = [offset_s](RobotState& s) { s.t_s += offset_s; };
  const Fault expected = offset_s > 0.0 ? Fault::kStateTimeJump : Fault::kStateTimeGoesBack;
  int ticks_to_stop = 0;
  while (loop.status().mode != Mode::kSafeStop && ticks_to_stop < 100) {
    loop.tick(shifted);
    ++ticks_to_stop;
  }
  ASSERT_EQ(loop.status().mode, Mode::kSafeStop);
  EXPECT_EQ(loop.status().fault, expected);
  EXPECT_EQ(ticks_to_stop, ControllerConfig{}.state_jump_confirm_states);
  for (int i = 0; i < 200; ++i) loop.tick(shifted);
  EXPECT_EQ(loop.status().mode, Mode::kSafeStop) << "left SAFE_STOP without a reset";
  EXPECT_TRUE(loop.resetFault()) << "reset refused in the new time base";
  for (int i = 0; i < 300; ++i) loop.tick(shifted);
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
  EXPECT_LT(panelTravel_m(loop, p0), 3e-3);
}

INSTANTIATE_TEST_SUITE_P(AheadAndBack, ClockJump, ::testing::Values(1e6, -0.08 - 1.0),
                         [](const ::testing::TestParamInfo<double>& p) { return p.param > 0 ? "Ahead" : "Back"; });

}  // namespace
