// The scripted fault layer (hwall/sim/fault_injection.hpp) and the controller under each of
// issue 11's faults (hwall/sim/fault_cases.hpp, docs/faults.md).
//
// Two kinds of test:
// - the layer does what it says: on a ClosedLoop without a user, each kind of fault changes
//   exactly what reaches the controller or the rig (no state, a repeated or an older state, an
//   edited torque reading, a lost command, a missing, blank or repeated target, a force on the
//   board, a later clock);
// - the controller's outcome: each catalogue case (a touch with the fault in one phase) on the
//   demo's rig (launch_ros1/config/sim.yaml, controller.yaml) ends in its documented mode with
//   the contact force under its cap (FaultOutcome::handled, which names the failed condition).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>
#include <string>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/sim/controller_config_yaml.hpp"
#include "hwall/sim/fault_cases.hpp"
#include "hwall/sim/fault_injection.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

using hwall::control::Fault;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::sim::ClosedLoop;
using hwall::sim::ClosedLoopConfig;
using hwall::sim::FaultKind;
using hwall::sim::FaultSchedule;
using hwall::sim::ScriptedFault;


ClosedLoopConfig demoConfig() { return hwall::bench::demoLoopConfig(); }

const hwall::model::RobotModel& model() {
  static const hwall::model::RobotModel m = hwall::model::RobotModel::fromUrdfFile(demoConfig().rig.urdf_path);
  return m;
}
std::shared_ptr<const hwall::map::ReachabilityLookup> map() {
  static const auto m =
      std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(demoConfig().map_path));
  return m;
}

ScriptedFault fault(FaultKind kind, double start_s, double duration_s, double magnitude = 0.0, int joint = -1) {
  ScriptedFault f;
  f.kind = kind;
  f.start_s = start_s;
  f.duration_s = duration_s;
  f.magnitude = magnitude;
  f.joint = joint;
  return f;
}

std::unique_ptr<ClosedLoop> loopWith(const ScriptedFault& f) {
  ClosedLoopConfig config = demoConfig();
  config.faults.faults.push_back(f);
  return std::make_unique<ClosedLoop>(config, model(), map());
}

HapticTarget wall() {
  HapticTarget t;
  t.kind = hwall::control::TargetKind::kStaticWall;
  t.target_id = 7;
  t.p_BaseContact_m = Eigen::Vector3d(0.80, 0.0, 0.40);
  return t;
}

void run(ClosedLoop& loop, double until_s) {
  while (loop.time_s() < until_s - 1e-9) loop.tick();
}

// ---- the schedule ------------------------------------------------------------------------

TEST(FaultSchedule, ParsesEveryKindFromYaml) {
  const FaultSchedule s = hwall::sim::parseFaultScheduleString(
      "faults:\n"
      "  - {kind: state_dropout, start_s: 2.0, duration_s: 0.02}\n"
      "  - {kind: torque_spike, start_s: 3.0, duration_s: 0.002, joint: 2, magnitude: 20}\n"
      "  - {kind: time_jump, start_s: 4.0, magnitude: 1.5}\n"
      "  - {kind: target_flood, start_s: 1.0, duration_s: 0.5, magnitude: 100}\n");
  ASSERT_EQ(s.faults.size(), 4u);
  EXPECT_EQ(s.faults[0].kind, FaultKind::kStateDropout);
  EXPECT_DOUBLE_EQ(s.faults[0].duration_s, 0.02);
  EXPECT_EQ(s.faults[1].kind, FaultKind::kTorqueSpike);
  EXPECT_EQ(s.faults[1].joint, 2);
  EXPECT_DOUBLE_EQ(s.faults[1].magnitude, 20.0);
  EXPECT_EQ(s.faults[2].kind, FaultKind::kTimeJump);
  EXPECT_DOUBLE_EQ(s.faults[2].magnitude, 1.5);
  EXPECT_EQ(s.faults[3].kind, FaultKind::kTargetFlood);
  for (const FaultKind k : {FaultKind::kStateDropout, FaultKind::kStateDuplicate, FaultKind::kStateOutOfOrder,
                            FaultKind::kTorqueSpike, FaultKind::kTorqueBias, FaultKind::kCommandLoss,
                            FaultKind::kTargetLoss, FaultKind::kTargetFlood, FaultKind::kMapRestart,
                            FaultKind::kBoardPush, FaultKind::kBoardSideHit, FaultKind::kBoardPull,
                            FaultKind::kTimeJump})
    EXPECT_EQ(hwall::sim::faultKindFromString(hwall::sim::toString(k)), k);
}

TEST(FaultSchedule, RefusesBadFaultsNamingTheFieldAndLine) {
  const auto message = [](const std::string& yaml) {
    try {
      hwall::sim::parseFaultScheduleString(yaml, "f.yaml");
    } catch (const hwall::sim::FaultScheduleError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message("faults:\n  - {kind: dropout, start_s: 1, duration_s: 1}\n").find("unknown fault kind 'dropout'"),
            std::string::npos);
  EXPECT_NE(message("faults:\n  - {kind: state_dropout, start_s: 1, duration_s: 0}\n").find("f.yaml:2: "),
            std::string::npos);
  EXPECT_NE(message("faults:\n  - {kind: torque_spike, start_s: 1, duration_s: 1, joint: 9, magnitude: 1}\n")
                .find("joint must be -1"),
            std::string::npos);
  EXPECT_NE(message("faults:\n  - {kind: board_push, start_s: 1, duration_s: 1, magnitude: 5000}\n").find("(0, 1000]"),
            std::string::npos);
  EXPECT_NE(message("faults:\n  - {kind: target_flood, start_s: 1, duration_s: 1, magnitude: 2.5}\n")
                .find("whole number"),
            std::string::npos);
  EXPECT_NE(message("faults:\n  - {kind: state_dropout, start_s: 1, duration_s: 1, magnitud: 3}\n")
                .find("unknown field 'magnitud'"),
            std::string::npos);
  FaultSchedule bad;
  bad.faults.push_back(fault(FaultKind::kStateDropout, -1.0, 0.01));
  EXPECT_THROW(hwall::sim::FaultInjector injector(bad), std::invalid_argument);
}

TEST(FaultInjector, WindowsAreHalfOpenAndTimeJumpsLast) {
  FaultSchedule s;
  s.faults.push_back(fault(FaultKind::kStateDropout, 1.0, 0.5));
  s.faults.push_back(fault(FaultKind::kTimeJump, 2.0, 0.0, 3.0));
  s.faults.push_back(fault(FaultKind::kTorqueBias, 1.0, 1.0, 2.0, 3));
  s.faults.push_back(fault(FaultKind::kTorqueSpike, 1.0, 0.1, -5.0));
  const hwall::sim::FaultInjector in(s);
  EXPECT_FALSE(in.active(FaultKind::kStateDropout, 0.999));
  EXPECT_TRUE(in.active(FaultKind::kStateDropout, 1.0));
  EXPECT_FALSE(in.active(FaultKind::kStateDropout, 1.5));
  EXPECT_DOUBLE_EQ(in.timeOffset_s(1.9), 0.0);
  EXPECT_DOUBLE_EQ(in.timeOffset_s(100.0), 3.0);
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(7);
  in.addSensorFaults(1.05, tau);
  EXPECT_DOUBLE_EQ(tau[3], -3.0);  // bias 2 plus the spike -5 on every joint
  EXPECT_DOUBLE_EQ(tau[0], -5.0);
  tau.setZero();
  in.addSensorFaults(1.5, tau);
  EXPECT_DOUBLE_EQ(tau[3], 2.0);
  EXPECT_DOUBLE_EQ(tau[0], 0.0);
}

// ---- the layer does what it says ---------------------------------------------------------

TEST(FaultLayer, DropoutWithholdsStatesWhileTheRigAgesTheLastCommand) {
  auto loop = loopWith(fault(FaultKind::kStateDropout, 0.5005, 0.1));
  run(*loop, 0.5);
  const std::size_t updates_before = loop->updateDurations_us().size();
  run(*loop, 0.6);
  EXPECT_EQ(loop->updateDurations_us().size(), updates_before);  // no update() in the window
  EXPECT_EQ(loop->faultCounters().states_dropped, 100u);
  EXPECT_FALSE(loop->stateSeen());
  EXPECT_NEAR(loop->time_s(), 0.6, 1e-9);                          // the rig stepped on
  EXPECT_TRUE(loop->rig().state().command_stale);                 // 100 ms > command_timeout_s
  EXPECT_LT(loop->lastSeenTime_s(), 0.5 + 1e-9);
  run(*loop, 0.7);
  EXPECT_EQ(loop->updateDurations_us().size(), updates_before + 100u);
  EXPECT_FALSE(loop->rig().state().command_stale);
}

TEST(FaultLayer, DuplicateAndOutOfOrderDeliverExtraStates) {
  {
    auto loop = loopWith(fault(FaultKind::kStateDuplicate, 0.2005, 0.01));
    run(*loop, 0.3);
    EXPECT_EQ(loop->faultCounters().states_duplicated, 10u);
  }
  {
    auto loop = loopWith(fault(FaultKind::kStateOutOfOrder, 0.2005, 0.01));
    run(*loop, 0.3);
    EXPECT_EQ(loop->faultCounters().states_reordered, 10u);
  }
}

TEST(FaultLayer, TorqueFaultsEditOnlyTheReadingTheControllerSees) {
  auto loop = loopWith(fault(FaultKind::kTorqueSpike, 0.2005, 0.005, 20.0, 1));
  double max_added = 0.0, max_other = 0.0;
  while (loop->time_s() < 0.3) {
    loop->tick([&](RobotState& seen) {
      Eigen::VectorXd added = seen.tau_measured_Nm - loop->state().tau_measured_Nm;
      max_added = std::max(max_added, added[1]);
      added[1] = 0.0;
      max_other = std::max(max_other, added.cwiseAbs().maxCoeff());
    });
  }
  EXPECT_DOUBLE_EQ(max_added, 20.0);
  EXPECT_DOUBLE_EQ(max_other, 0.0);
  EXPECT_EQ(loop->faultCounters().sensor_ticks, 5u);
}

TEST(FaultLayer, LostCommandsNeverReachTheRig) {
  auto loop = loopWith(fault(FaultKind::kCommandLoss, 0.2005, 0.05));
  run(*loop, 0.2);
  EXPECT_FALSE(loop->rig().state().command_stale);
  run(*loop, 0.25);
  EXPECT_TRUE(loop->rig().state().command_stale);  // 50 ms without a command > command_timeout_s
  run(*loop, 0.26);
  EXPECT_EQ(loop->faultCounters().commands_lost, 50u);  // the commands of the ticks from 0.201 to 0.250 s
  EXPECT_FALSE(loop->rig().state().command_stale);
}

TEST(FaultLayer, TargetLossMapRestartAndFloodChangeTheStream) {
  {
    auto loop = loopWith(fault(FaultKind::kTargetLoss, 0.2005, 1.0));
    loop->streamTarget(wall());
    run(*loop, 1.0);
    EXPECT_EQ(loop->faultCounters().targets_lost, 80u);  // 100 Hz from 0.21 s to 1.0 s
    EXPECT_EQ(loop->status().fault, Fault::kTargetStale);  // 0.8 s > target_timeout_s
  }
  {
    auto loop = loopWith(fault(FaultKind::kMapRestart, 0.2005, 0.5));
    loop->streamTarget(wall());
    run(*loop, 0.5);
    EXPECT_EQ(loop->status().mode, Mode::kIdle);
    EXPECT_EQ(loop->sentTarget().kind, hwall::control::TargetKind::kNone);
    run(*loop, 0.8);
    EXPECT_EQ(loop->status().mode, Mode::kApproach);
    EXPECT_EQ(loop->faultCounters().targets_blanked, 50u);
  }
  {
    auto loop = loopWith(fault(FaultKind::kTargetFlood, 0.2005, 0.01, 100.0));
    loop->streamTarget(wall());
    run(*loop, 0.3);
    EXPECT_EQ(loop->faultCounters().targets_flooded, 1000u);
  }
}

TEST(FaultLayer, BoardForcesPushPullAndHitTheBoard) {
  for (const FaultKind k : {FaultKind::kBoardPush, FaultKind::kBoardPull, FaultKind::kBoardSideHit}) {
    auto loop = loopWith(fault(k, 0.5005, 0.2, 60.0));
    run(*loop, 0.5);
    const Eigen::Isometry3d X0 = loop->truth().X_BasePanel;
    run(*loop, 0.6);
    const hwall::sim::LoopTruth& t = loop->truth();
    EXPECT_NEAR(t.f_Base_scripted_N.norm(), 60.0, 1e-9) << hwall::sim::toString(k);
    const Eigen::Vector3d n = t.X_BasePanel.linear().col(2);
    // The force is set along the board's normal before the step and judged after it, when the
    // board has turned by a fraction of a degree: 0.1 N of 60.
    constexpr double kTurned_N = 0.1;
    const Eigen::Vector3d moved = t.X_BasePanel.translation() - X0.translation();
    if (k == FaultKind::kBoardPush) {
      EXPECT_NEAR(t.f_perp_scripted_N, 60.0, kTurned_N);
      EXPECT_LT(n.dot(moved), -1e-3);  // pushed back along -n
    } else if (k == FaultKind::kBoardPull) {
      EXPECT_NEAR(t.f_perp_scripted_N, -60.0, kTurned_N);
      EXPECT_GT(n.dot(moved), 1e-3);
    } else {
      EXPECT_NEAR(t.f_perp_scripted_N, 0.0, kTurned_N);  // in the board's plane
      EXPECT_GT((moved - n.dot(moved) * n).norm(), 1e-3);
    }
    run(*loop, 0.8);
    EXPECT_EQ(loop->truth().f_Base_scripted_N.norm(), 0.0);
    EXPECT_EQ(loop->faultCounters().force_ticks, 200u);
  }
}

TEST(FaultLayer, TimeJumpMovesTheControllersClockOnly) {
  auto loop = loopWith(fault(FaultKind::kTimeJump, 0.3005, 0.0, 2.5));
  run(*loop, 0.4);
  EXPECT_NEAR(loop->time_s(), 0.4, 1e-9);
  EXPECT_NEAR(loop->lastSeenTime_s(), 2.9, 1e-9);
  EXPECT_DOUBLE_EQ(loop->faultCounters().time_offset_s, 2.5);
}

// ---- the controller's outcome under each fault -------------------------------------------

void expectHandled(const std::string& name) {
  for (const hwall::sim::FaultCase& c : hwall::sim::faultCatalogue()) {
    if (c.name != name) continue;
    const hwall::sim::FaultOutcome o = hwall::sim::runFaultCase(c, demoConfig(), model(), map());
    EXPECT_TRUE(o.handled) << name << ": " << o.failed << " (documented: " << c.documented << ")";
    EXPECT_LE(o.peak_contact_N, c.force_cap_N) << name;
    EXPECT_EQ(o.end_mode, c.end_mode) << name;
    return;
  }
  FAIL() << "no catalogue case '" << name << "'";
}

TEST(FaultCase, StateDropout5ms) { expectHandled("state_dropout_5ms"); }
TEST(FaultCase, StateDropout20ms) { expectHandled("state_dropout_20ms"); }
// The realistic rig (sim.yaml): the robot holds the last command, then its brakes, over the
// 100 ms; the controller takes the gap as a bounded step (the ideal rig's arm falls: bench_faults'
// ideal column).
TEST(FaultCase, StateDropout100ms) { expectHandled("state_dropout_100ms"); }
TEST(FaultCase, StateDuplicate) { expectHandled("state_duplicate"); }
TEST(FaultCase, StateOutOfOrder) { expectHandled("state_out_of_order"); }
TEST(FaultCase, TorqueSpike) { expectHandled("torque_spike"); }
TEST(FaultCase, TorqueBias) { expectHandled("torque_bias"); }
TEST(FaultCase, CommandLoss20ms) { expectHandled("command_loss_20ms"); }
TEST(FaultCase, TargetLossMidReach) { expectHandled("target_loss_mid_reach"); }
TEST(FaultCase, TargetFlood) { expectHandled("target_flood"); }
TEST(FaultCase, MapRestart) { expectHandled("map_restart"); }
TEST(FaultCase, UserPush150N) { expectHandled("user_push_150N"); }
TEST(FaultCase, BoardSideHit) { expectHandled("board_side_hit"); }
TEST(FaultCase, BoardPull) { expectHandled("board_pull"); }
TEST(FaultCase, TimeJumpWithinTheGapBound) { expectHandled("time_jump_0_3s"); }
TEST(FaultCase, TimeJumpBeyondTheGapBound) { expectHandled("time_jump_1s"); }

TEST(FaultCase, CatalogueHasEveryKindOfTheIssue) {
  std::set<FaultKind> kinds;
  for (const hwall::sim::FaultCase& c : hwall::sim::faultCatalogue()) kinds.insert(c.fault.kind);
  EXPECT_EQ(kinds.size(), 13u);
}

}  // namespace
