// hwall::control::HapticController, closed loop on the in-process DART rig (no ROS): the
// controller's torques drive hwall::sim::RigWorld at 1 kHz with one tick of command delay
// (the torque computed from the state after step k is applied during step k + 1), and forces
// on board_link stand in for the hand. Every test checks what haptic_controller.hpp promises:
// the mode transitions, where the board goes (measured with the test's own forward
// kinematics of the simulated joints, not the controller's status), what bad targets and bad
// states do, and the limits. All durations are simulated time; nothing here looks at a clock.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/rig_world.hpp"
// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

// Readable gtest messages for the controller's enums (found by argument-dependent lookup).
namespace hwall::control {
void PrintTo(Mode mode, std::ostream* out) { *out << toString(mode); }
void PrintTo(Fault fault, std::ostream* out) {
  static const char* const kNames[] = {"kNone", "kStateNotFinite", "kStateWrongSize", "kJointVelocityLimit",
                                       "kJointPositionLimit", "kStateTimeGoesBack", "kTargetNotFinite",
                                       "kTargetBadKind", "kTargetOutOfRange", "kTargetBadDoor", "kTargetStale",
                                       "kTorqueClamped", "kStateTimeRejected", "kStateTimeJump", "kTargetBadYaw",
                                       "kTargetSampleMismatch", "kTargetOutsideMap", "kGoalStalled", "kBoardCollision"};
  const auto index = static_cast<std::size_t>(fault);
  *out << (index < sizeof(kNames) / sizeof(kNames[0]) ? kNames[index] : "unknown fault ") << " ("
       << static_cast<int>(fault) << ")";
}
}  // namespace hwall::control

namespace {

using hwall::control::ControllerConfig;
using hwall::control::ControllerStatus;
using hwall::control::Fault;
using hwall::control::HapticController;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::control::TargetKind;
using hwall::geometry::wrapToPi;
using hwall::map::ReachabilityLookup;
using hwall::model::RobotModel;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
const std::string kMapPath = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
constexpr double kDeg = M_PI / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTick_s = 1e-3;
// The panel origin (centre of the touch face) in board_link's frame (URDF joint
// board_to_panel): where the test's hand pushes.
const Eigen::Vector3d kPanelInBoardLink_m(0.0, 0.0, 0.0025);

// Places in the base frame (iiwa_link_0). At the home posture the panel is at about
// (0.805, 0, 0.487) facing +x (yaw 0). Each test asserts what it assumes of the map.
const Eigen::Vector3d kWallA_m(0.90, 0.10, 0.55);   // reachable facing yaw 15 deg
const Eigen::Vector3d kWallB_m(0.85, -0.05, 0.45);  // reachable facing yaw 0
const Eigen::Vector3d kWallHigh_m(0.805, 0.0, 0.987);  // 0.5 m above home: not reachable
const Eigen::Vector3d kDoorContact_m(0.80, 0.0, 0.50);
const Eigen::Vector3d kDoorHinge_m(0.80, -0.35, 0.50);  // on the -t side: the door opens along -n

const RobotModel& rigModel() {
  static const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  return model;
}

std::shared_ptr<const ReachabilityLookup> rigMap() {
  static const std::shared_ptr<const ReachabilityLookup> map =
      std::make_shared<const ReachabilityLookup>(hwall::map::readMapFile(kMapPath));
  return map;
}

// The tests' variant of the rig (the benchmarks run the demo's, launch_ros1/config/sim.yaml):
// home posture, uniform joint damping and dry friction, torque sensor noise, no quantisation.
// The tests' expectations were set on this rig; it goes through the same ClosedLoop.
hwall::sim::RigWorldConfig rigConfig() {
  hwall::sim::RigWorldConfig config;
  config.urdf_path = kRigUrdf;
  config.time_step_s = kTick_s;
  config.q0_rad = Eigen::VectorXd(7);
  config.q0_rad << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  config.q0_rad *= kDeg;
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, 0.5);
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 0.2);
  config.torque_sensor.noise_sigma_Nm = 0.05;
  return config;
}

// Wall normal (toward the user) and the roll-fixed board rotation of a wall yaw, written out
// here rather than taken from the code under test: columns t = (-sin, cos, 0), up, n.
Eigen::Vector3d wallNormal(double yaw_rad) { return {std::cos(yaw_rad), std::sin(yaw_rad), 0.0}; }
Eigen::Matrix3d wallRotation(double yaw_rad) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(-std::sin(yaw_rad), std::cos(yaw_rad), 0.0);
  R.col(1) = Eigen::Vector3d::UnitZ();
  R.col(2) = wallNormal(yaw_rad);
  return R;
}
double rotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}
double normalYaw(const Eigen::Isometry3d& X) {
  const Eigen::Vector3d n = X.linear().col(2);
  return std::atan2(n.y(), n.x());
}

std::int32_t nearestSample(double yaw_rad) {
  const std::vector<double>& samples = rigMap()->map().yaw_samples_rad;
  std::int32_t best = 0;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (std::abs(wrapToPi(samples[i] - yaw_rad)) < std::abs(wrapToPi(samples[best] - yaw_rad)))
      best = static_cast<std::int32_t>(i);
  return best;
}

bool mapSaysReachable(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) {
  const double sample_yaw = rigMap()->map().yaw_samples_rad[nearestSample(yaw_rad)];
  return rigMap()->lookup(sample_yaw, p_BasePanel_m).reachable;
}

HapticTarget staticWall(const Eigen::Vector3d& p_BaseContact_m, double yaw_rad, std::uint32_t id = 1) {
  HapticTarget t;
  t.kind = TargetKind::kStaticWall;
  t.target_id = id;
  t.wall_yaw_rad = yaw_rad;
  t.sample_index = -1;
  t.p_BaseContact_m = p_BaseContact_m;
  return t;
}

constexpr double kDoorStiffness_N_per_m = 300.0;
HapticTarget doorTarget(std::uint32_t id = 2) {
  HapticTarget t;
  t.kind = TargetKind::kDoor;
  t.target_id = id;
  t.wall_yaw_rad = 0.0;
  t.sample_index = -1;
  t.p_BaseContact_m = kDoorContact_m;
  t.p_BaseHinge_m = kDoorHinge_m;
  t.door_width_m = 0.5;
  t.door_stiffness_N_per_m = kDoorStiffness_N_per_m;
  t.door_damping_Ns_per_m = 30.0;
  return t;
}

// A push on the board (what the hand would do), world frame (= base frame axes).
struct Push {
  Eigen::Vector3d f_World_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BoardLink_m = kPanelInBoardLink_m;
};

// The closed loop of hwall::sim::ClosedLoop (the one the benchmarks run) on the tests' rig,
// with a hand that pushes the board and a check of the controller's command on every tick:
// one finite value per joint within torque_limit_fraction of the effort limits.
class ClosedLoop {
 public:
  explicit ClosedLoop(const ControllerConfig& config = ControllerConfig{})
      : loop_(loopConfig(config), rigModel(), rigMap()),
        data_(rigModel()),
        dyn_(rigModel()),
        tau_limit_Nm_(rigModel().limits().effort_Nm * config.torque_limit_fraction) {}

  HapticController& controller() { return loop_.controller(); }
  const ControllerStatus& status() const { return loop_.status(); }
  const RobotState& state() const { return loop_.state(); }
  double time_s() const { return loop_.state().t_s; }
  double maxTorqueRatio() const { return max_torque_ratio_; }
  int clampedTicks() const { return clamped_ticks_; }

  // Sends `target` now and then every 10 ms (a VR side at 100 Hz) until sendOnce().
  void stream(const HapticTarget& target) { loop_.streamTargetNow(target); }
  // Changes what the stream sends from the next message on (a moving predicted point).
  void updateStream(const HapticTarget& target) { loop_.changeStreamedTarget(target); }
  void sendOnce(const HapticTarget& target) { loop_.sendTargetNow(target); }

  void setHand(std::function<Push(const ClosedLoop&)> hand) { hand_ = std::move(hand); }
  void clearHand() { hand_ = nullptr; }

  // One period. `corrupt` (optional) edits the state before the controller sees it (a bad
  // driver); the rig itself is untouched.
  void tick(const std::function<void(RobotState&)>& corrupt = {}) {
    if (hand_) {
      const Push push = hand_(*this);
      loop_.applyExternalForce("board_link", push.f_World_N, push.p_BoardLink_m);
    }
    loop_.tick(corrupt);
    checkCommand();
  }

  void run(double duration_s, const std::function<void()>& each_tick = {}) {
    const long ticks = std::lround(duration_s / kTick_s);
    for (long i = 0; i < ticks; ++i) {
      tick();
      if (each_tick) each_tick();
    }
  }
  // Runs until done() (checked after every tick) or max_s; returns whether done() came.
  bool runUntil(const std::function<bool()>& done, double max_s) {
    const long ticks = std::lround(max_s / kTick_s);
    for (long i = 0; i < ticks; ++i) {
      tick();
      if (done()) return true;
    }
    return false;
  }
  // Runs and returns the largest distance of the panel from where it was at the call.
  double maxPanelTravel_m(double duration_s, const std::function<void()>& each_tick = {}) {
    const Eigen::Vector3d p0 = panel().translation();
    double travel_m = 0.0;
    run(duration_s, [&] {
      travel_m = std::max(travel_m, (panel().translation() - p0).norm());
      if (each_tick) each_tick();
    });
    return travel_m;
  }

  // The simulated panel pose, base frame: the test's own FK of the rig's joints.
  Eigen::Isometry3d panel() const {
    return hwall::model::forwardKinematics(rigModel(), data_, loop_.rig().state().q_rad);
  }
  Eigen::Vector3d panelVelocity_mps() const {
    return hwall::model::tipJacobian(rigModel(), data_, loop_.rig().state().q_rad).topRows<3>() *
           loop_.rig().state().qdot_rad_s;
  }
  // Time of the last state the controller saw (for corruptions of the clock).
  double lastSeenTime_s() const { return loop_.lastSeenTime_s(); }

 private:
  static hwall::sim::ClosedLoopConfig loopConfig(const ControllerConfig& controller) {
    hwall::sim::ClosedLoopConfig config;
    config.rig = rigConfig();
    config.controller = controller;
    config.target_period_s = 0.01;  // a VR side at 100 Hz
    return config;
  }

  void checkCommand() {
    const Eigen::VectorXd& tau_Nm = loop_.torqueCommand_Nm();
    const bool right_size = tau_Nm.size() == loop_.rig().numJoints();
    const bool finite = right_size && tau_Nm.allFinite();
    if (!finite) {
      if (!command_fault_reported_)
        ADD_FAILURE() << "command at t = " << time_s() << " s has " << tau_Nm.size()
                      << " values or a NaN/inf: " << tau_Nm.transpose() << " (mode "
                      << hwall::control::toString(status().mode) << ")";
      command_fault_reported_ = true;
      // Keep the rig alive.
      loop_.overrideTorqueCommand(hwall::model::gravityTorques(rigModel(), dyn_, loop_.rig().state().q_rad));
      return;
    }
    // |tau_i| / effort_i, to compare with torque_limit_fraction.
    const double ratio = (tau_Nm.cwiseAbs().array() / rigModel().limits().effort_Nm.array()).maxCoeff();
    max_torque_ratio_ = std::max(max_torque_ratio_, ratio);
    bool clamped = false;
    for (int i = 0; i < tau_Nm.size(); ++i) {
      if (std::abs(tau_Nm[i]) > tau_limit_Nm_[i] * (1.0 + 1e-9) && !command_fault_reported_) {
        ADD_FAILURE() << "joint " << i + 1 << " command " << tau_Nm[i] << " N m at t = " << time_s()
                      << " s exceeds torque_limit_fraction * effort = " << tau_limit_Nm_[i] << " N m";
        command_fault_reported_ = true;
      }
      if (std::abs(tau_Nm[i]) >= tau_limit_Nm_[i] * (1.0 - 1e-9)) clamped = true;
    }
    if (clamped) {
      ++clamped_ticks_;
      if (status().mode != Mode::kSafeStop) {
        // A clamped command is reported (informational fault) on the same tick, unless the
        // status already carries another fault.
        if (status().fault == Fault::kNone && !clamp_fault_reported_) {
          ADD_FAILURE() << "command clamped at t = " << time_s() << " s but status.fault is "
                        << ::testing::PrintToString(status().fault) << ", not kTorqueClamped";
          clamp_fault_reported_ = true;
        }
      }
    }
  }

  hwall::sim::ClosedLoop loop_;
  mutable hwall::model::RobotData data_;  // FK workspace, no state of the loop
  hwall::model::DynamicsData dyn_;
  Eigen::VectorXd tau_limit_Nm_;
  std::function<Push(const ClosedLoop&)> hand_;
  double max_torque_ratio_ = 0.0;
  int clamped_ticks_ = 0;
  bool command_fault_reported_ = false;
  bool clamp_fault_reported_ = false;
};

// Streams a static wall and runs until the controller says the board arrived; true when it
// did within max_s and the simulated panel is within 2 mm of the contact point.
::testing::AssertionResult arriveAtWall(ClosedLoop& loop, const HapticTarget& wall, double max_s = 3.0) {
  loop.stream(wall);
  const bool arrived = loop.runUntil([&] { return loop.status().board_arrived; }, max_s);
  const double error_m = (loop.panel().translation() - wall.p_BaseContact_m).norm();
  if (!arrived)
    return ::testing::AssertionFailure() << "board_arrived never came within " << max_s << " s (mode "
                                         << hwall::control::toString(loop.status().mode) << ", panel "
                                         << error_m * 1e3 << " mm from the contact point)";
  if (error_m > 2e-3)
    return ::testing::AssertionFailure() << "board_arrived but the panel is " << error_m * 1e3
                                         << " mm from the contact point";
  return ::testing::AssertionSuccess();
}

// Ramp 0 -> 1 from t0 over duration, then 1.
double ramp(double t_s, double t0_s, double duration_s) {
  return std::clamp((t_s - t0_s) / duration_s, 0.0, 1.0);
}

// ---------------------------------------------------------------------------------------
// Modes

TEST(HapticController, IdleAtStartHoldsTheBoardStill) {
  ClosedLoop loop;
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
  bool always_idle = true;
  const double travel_m = loop.maxPanelTravel_m(1.0, [&] {
    always_idle = always_idle && loop.status().mode == Mode::kIdle && loop.status().fault == Fault::kNone;
  });
  EXPECT_TRUE(always_idle) << "left IDLE without a target";
  EXPECT_LT(travel_m, 1e-3) << "the board moved " << travel_m * 1e3 << " mm with no target";
}

TEST(HapticController, ApproachPlacesTheBoardAtTheContactPointWithTheSampleOrientation) {
  const double wall_yaw = 17.0 * kDeg;  // snaps to the 15 deg sample
  const std::int32_t sample = nearestSample(wall_yaw);
  const double sample_yaw = rigMap()->map().yaw_samples_rad[sample];
  ASSERT_NEAR(sample_yaw, 15.0 * kDeg, 1e-9);
  ASSERT_TRUE(mapSaysReachable(kWallA_m, wall_yaw));

  ClosedLoop loop;
  const HapticTarget wall = staticWall(kWallA_m, wall_yaw, 7);
  loop.stream(wall);
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_TRUE(loop.status().reachable);
  EXPECT_EQ(loop.status().target_id, 7u);
  EXPECT_EQ(loop.status().sample_index, sample);
  EXPECT_NEAR(loop.status().redirection_rad, wrapToPi(sample_yaw - wall_yaw), 1e-9);
  EXPECT_FALSE(loop.status().board_arrived) << "arrived before moving";

  // The way there: smooth and within the path's speed limit (per axis, plus tracking).
  const double speed_limit_mps = loop.controller().config().motion.speed_mps;
  double peak_axis_speed_mps = 0.0;
  bool left_approach = false;
  const bool arrived = loop.runUntil(
      [&] {
        peak_axis_speed_mps = std::max(peak_axis_speed_mps, loop.panelVelocity_mps().cwiseAbs().maxCoeff());
        left_approach = left_approach || loop.status().mode != Mode::kApproach;
        return loop.status().board_arrived;
      },
      3.0);
  ASSERT_TRUE(arrived) << "board_arrived never came; panel "
                       << (loop.panel().translation() - kWallA_m).norm() * 1e3 << " mm from the contact point";
  EXPECT_FALSE(left_approach);
  EXPECT_LE(peak_axis_speed_mps, 1.1 * speed_limit_mps);
  // Arrived means ready for the hand: slower than the contact speed target (0.05 m/s).
  EXPECT_LT(loop.panelVelocity_mps().norm(), 0.05);

  // At the contact point with the sample's orientation (not the wall's), and it stays. The
  // orientation bound keeps the board's edges (0.2 m from the centre) within the 2 mm
  // co-location budget of the wall plane: 2 mm / 0.2 m = 0.01 rad.
  double worst_position_m = 0.0, worst_rotation_rad = 0.0, late_speed_mps = 0.0;
  bool stayed_arrived = true;
  const double t_arrived = loop.time_s();
  loop.run(0.5, [&] {
    const Eigen::Isometry3d X = loop.panel();
    worst_position_m = std::max(worst_position_m, (X.translation() - kWallA_m).norm());
    if (loop.time_s() - t_arrived > 0.3) {
      worst_rotation_rad = std::max(worst_rotation_rad, rotationAngle(X.linear(), wallRotation(sample_yaw)));
      late_speed_mps = std::max(late_speed_mps, loop.panelVelocity_mps().norm());
    }
    stayed_arrived = stayed_arrived && loop.status().board_arrived && loop.status().mode == Mode::kApproach;
  });
  EXPECT_LT(worst_position_m, 2e-3);
  EXPECT_LT(worst_rotation_rad, 0.01) << "board orientation off the 15 deg sample's";
  EXPECT_LT(late_speed_mps, 0.01) << "the board does not come to rest at the contact point";
  EXPECT_TRUE(stayed_arrived);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
  // The status reports what the test measures.
  EXPECT_LT((loop.status().X_BasePanel.translation() - loop.panel().translation()).norm(), 1e-9);
}

TEST(HapticController, ApproachFollowsAMovingContactPoint) {
  const Eigen::Vector3d start_m = kWallB_m;
  const Eigen::Vector3d end_m = kWallB_m + Eigen::Vector3d(0.0, 0.10, 0.0);
  ASSERT_TRUE(mapSaysReachable(start_m, 0.0));
  ASSERT_TRUE(mapSaysReachable(end_m, 0.0));
  ClosedLoop loop;
  HapticTarget wall = staticWall(start_m, 0.0, 3);
  loop.stream(wall);
  loop.run(0.2);
  ASSERT_EQ(loop.status().mode, Mode::kApproach);
  // The predicted point moves at 0.1 m/s for 1 s, while the board is still on its way.
  constexpr double kSpeed_mps = 0.1;
  const double t0 = loop.time_s();
  double worst_lag_m = 0.0;
  loop.run(1.0, [&] {
    wall.p_BaseContact_m = start_m + Eigen::Vector3d(0.0, kSpeed_mps * (loop.time_s() - t0), 0.0);
    loop.updateStream(wall);
    if (loop.time_s() - t0 > 0.3)
      worst_lag_m = std::max(worst_lag_m, (loop.panel().translation() - wall.p_BaseContact_m).norm());
  });
  EXPECT_LT(worst_lag_m, 0.03) << "the board did not keep up with the moving point";
  wall.p_BaseContact_m = end_m;
  loop.updateStream(wall);
  const bool arrived = loop.runUntil(
      [&] { return loop.status().board_arrived && (loop.panel().translation() - end_m).norm() < 2e-3; }, 2.0);
  EXPECT_TRUE(arrived) << "board " << (loop.panel().translation() - end_m).norm() * 1e3
                       << " mm from where the point stopped";
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
}

TEST(HapticController, PushHoldsStiffAndReleaseReturnsToApproach) {
  ASSERT_TRUE(mapSaysReachable(kWallB_m, 0.0));
  ClosedLoop loop;
  const HapticTarget wall = staticWall(kWallB_m, 0.0, 4);
  ASSERT_TRUE(arriveAtWall(loop, wall));
  loop.run(0.2);
  ASSERT_EQ(loop.status().mode, Mode::kApproach);
  ASSERT_FALSE(loop.status().in_contact);
  ASSERT_LT(loop.status().contact_time_s, 0.0) << "a contact time before any contact";

  // A touch below the contact threshold (2 N < 3 N) is no contact.
  loop.setHand([](const ClosedLoop&) {
    Push push;
    push.f_World_N = -2.0 * wallNormal(0.0);
    return push;
  });
  bool stayed_free = true;
  loop.run(0.3, [&] { stayed_free = stayed_free && loop.status().mode == Mode::kApproach && !loop.status().in_contact; });
  EXPECT_TRUE(stayed_free) << "contact below contact_threshold_N";
  loop.clearHand();
  loop.run(0.5);

  // A palm pushes along -n, 0 -> 30 N in 0.3 s: the true force passes the threshold at t_cross.
  const ControllerConfig& config = loop.controller().config();
  const double t_push = loop.time_s();
  const Eigen::Vector3d p_rest = loop.panel().translation();
  constexpr double kPush_N = 30.0, kRise_s = 0.3;
  const double t_cross = t_push + kRise_s * config.contact_threshold_N / kPush_N;
  double t_release = 1e9;
  loop.setHand([&](const ClosedLoop& l) {
    Push push;
    const double f = kPush_N * (ramp(l.time_s(), t_push, kRise_s) - ramp(l.time_s(), t_release, 0.05));
    push.f_World_N = -f * wallNormal(0.0);
    return push;
  });
  const bool held = loop.runUntil([&] { return loop.status().mode == Mode::kHold; }, 0.5);
  ASSERT_TRUE(held) << "no HOLD while pushing; mode " << hwall::control::toString(loop.status().mode)
                    << ", f_perp estimate " << loop.status().wrench.normal_force_N << " N";
  EXPECT_TRUE(loop.status().in_contact);
  EXPECT_GE(loop.status().contact_time_s, t_cross - 0.005);
  EXPECT_LE(loop.status().contact_time_s, t_cross + 0.02);

  // Full push: stiff (under 3 mm at 30 N), and the estimate sees the push.
  loop.run(kRise_s + 0.1);
  double worst_deflection_m = 0.0;
  bool stayed_held = true;
  loop.run(0.4, [&] {
    worst_deflection_m = std::max(worst_deflection_m, wallNormal(0.0).dot(p_rest - loop.panel().translation()));
    stayed_held = stayed_held && loop.status().mode == Mode::kHold;
  });
  EXPECT_TRUE(stayed_held);
  EXPECT_LT(worst_deflection_m, 3e-3) << "softer than 10 kN/m at 30 N";
  EXPECT_NEAR(loop.status().wrench.normal_force_N, kPush_N, 3.0);

  // The hand lets go (0 in 50 ms): HOLD for release_time_s more, then APPROACH.
  t_release = loop.time_s();
  loop.run(0.05 + 0.8 * config.release_time_s);
  EXPECT_EQ(loop.status().mode, Mode::kHold) << "released before release_time_s below the threshold";
  const bool released = loop.runUntil([&] { return loop.status().mode == Mode::kApproach; }, 0.3);
  ASSERT_TRUE(released) << "still " << hwall::control::toString(loop.status().mode) << " after the hand left";
  EXPECT_FALSE(loop.status().in_contact);
  // And back at the contact point.
  loop.run(0.8);
  EXPECT_LT((loop.panel().translation() - kWallB_m).norm(), 2e-3);
  EXPECT_TRUE(loop.status().board_arrived);
}

TEST(HapticController, NoneTargetGoesIdleAndTheBoardStays) {
  ClosedLoop loop;
  ASSERT_TRUE(arriveAtWall(loop, staticWall(kWallB_m, 0.0, 5)));
  loop.run(0.5);  // settled (board_arrived comes within 2 mm, not at rest)
  HapticTarget none;
  none.kind = TargetKind::kNone;
  none.target_id = 6;
  loop.stream(none);
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
  bool always_idle = true;
  const double travel_m =
      loop.maxPanelTravel_m(1.0, [&] { always_idle = always_idle && loop.status().mode == Mode::kIdle; });
  EXPECT_TRUE(always_idle);
  EXPECT_LT(travel_m, 1e-3) << "IDLE let the board drift";
}

TEST(HapticController, UnreachableTargetKeepsTheBoardWhereItIs) {
  ASSERT_FALSE(mapSaysReachable(kWallHigh_m, 0.0)) << "the test needs a point the map rejects";
  ASSERT_LT(kWallHigh_m.norm(), ControllerConfig{}.max_target_distance_m) << "must not be out of range";
  ClosedLoop loop;
  loop.run(0.05);
  loop.stream(staticWall(kWallHigh_m, 0.0, 8));
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kUnreachable);
  EXPECT_FALSE(loop.status().reachable);
  EXPECT_EQ(loop.status().fault, Fault::kNone) << "an unreachable target is not a fault";
  bool always_unreachable = true;
  const double travel_m = loop.maxPanelTravel_m(1.0, [&] {
    always_unreachable = always_unreachable && loop.status().mode == Mode::kUnreachable && !loop.status().reachable;
  });
  EXPECT_TRUE(always_unreachable);
  EXPECT_LT(travel_m, 1e-3);
}

TEST(HapticController, UnreachableTargetAfterAnApproachStopsTheBoardThere) {
  ASSERT_FALSE(mapSaysReachable(kWallHigh_m, 0.0));
  ClosedLoop loop;
  ASSERT_TRUE(arriveAtWall(loop, staticWall(kWallB_m, 0.0, 9)));
  loop.run(0.5);  // settled
  loop.stream(staticWall(kWallHigh_m, 0.0, 10));
  const double travel_m = loop.maxPanelTravel_m(0.6);
  EXPECT_EQ(loop.status().mode, Mode::kUnreachable);
  EXPECT_LT(travel_m, 1e-3) << "the board set off toward a place the map says it cannot reach";
}

// Where the board must be on the door at angle theta, from the target alone: the contact point
// turned about the (vertical) hinge in the sense that moves it along -n.
Eigen::Vector3d doorPanelAt(const HapticTarget& door, double angle_rad) {
  Eigen::Vector3d r = door.p_BaseContact_m - door.p_BaseHinge_m;
  r.z() = 0.0;
  const double sense = Eigen::Vector3d::UnitZ().cross(r).dot(-wallNormal(door.wall_yaw_rad)) > 0.0 ? 1.0 : -1.0;
  Eigen::Vector3d p = door.p_BaseHinge_m + Eigen::AngleAxisd(sense * angle_rad, Eigen::Vector3d::UnitZ()) * r;
  p.z() = door.p_BaseContact_m.z();
  return p;
}

TEST(HapticController, DoorOpensUnderAPushLikeASpringAndClosesAgain) {
  const HapticTarget door = doorTarget(11);
  ASSERT_TRUE(mapSaysReachable(door.p_BaseContact_m, 0.0));
  ASSERT_TRUE(mapSaysReachable(doorPanelAt(door, 0.3), 0.3));  // the swing this test uses
  ClosedLoop loop;
  loop.stream(door);
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kDoor);
  EXPECT_TRUE(loop.status().reachable);
  const bool arrived = loop.runUntil([&] { return loop.status().board_arrived; }, 3.0);
  ASSERT_TRUE(arrived) << "the board did not come to rest on the closed door";
  loop.run(0.2);
  EXPECT_LT((loop.panel().translation() - door.p_BaseContact_m).norm(), 2e-3);
  EXPECT_NEAR(loop.status().door_angle_rad, 0.0, 1e-6) << "the door moved before anyone pushed";

  // Push 15 N straight into the board: k dx = f at rest, dx = 5 cm on a 0.35 m radius.
  constexpr double kPush_N = 15.0;
  const double t_push = loop.time_s();
  double t_release = 1e9;
  loop.setHand([&](const ClosedLoop& l) {
    const double f = kPush_N * (ramp(l.time_s(), t_push, 0.3) - ramp(l.time_s(), t_release, 0.1));
    Push push;
    push.f_World_N = -f * l.panel().linear().col(2);
    return push;
  });
  double previous_angle = 0.0, worst_decrease_rad = 0.0;
  loop.run(1.8, [&] {
    const double angle = loop.status().door_angle_rad;
    if (loop.time_s() - t_push < 0.4) worst_decrease_rad = std::max(worst_decrease_rad, previous_angle - angle);
    previous_angle = angle;
  });
  EXPECT_EQ(loop.status().mode, Mode::kDoor);
  EXPECT_LT(worst_decrease_rad, 1e-3) << "the door closed while the push was growing";
  const double angle = loop.status().door_angle_rad;
  const double radius_m = (kDoorContact_m - kDoorHinge_m).head<2>().norm();
  EXPECT_GT(angle, 0.05) << "the door hardly opened";
  EXPECT_NEAR(loop.status().door_displacement_m, radius_m * angle, 1e-3 * radius_m);
  EXPECT_NEAR(kDoorStiffness_N_per_m * loop.status().door_displacement_m, kPush_N, 1.5)
      << "door force k dx differs from the push at rest";
  // The board is where the door leaf is, facing the way it faces.
  EXPECT_LT((loop.panel().translation() - doorPanelAt(door, angle)).norm(), 4e-3);
  EXPECT_NEAR(normalYaw(loop.panel()), angle, 0.02);

  // The hand leaves: the spring closes the door and the board comes back to the closed pose.
  t_release = loop.time_s();
  loop.run(2.0);
  EXPECT_EQ(loop.status().mode, Mode::kDoor);
  EXPECT_LT(loop.status().door_angle_rad, 0.01);
  EXPECT_LT((loop.panel().translation() - door.p_BaseContact_m).norm(), 3e-3);
}

// ---------------------------------------------------------------------------------------
// Bad robot states: SAFE_STOP, a finite command that holds the arm, reset.

struct BadState {
  const char* name;
  Fault fault;
  std::function<void(RobotState&, const ClosedLoop&)> corrupt;
};

std::vector<BadState> badStates() {
  const hwall::model::JointLimits& lim = rigModel().limits();
  return {
      {"NanInQ", Fault::kStateNotFinite, [](RobotState& s, const ClosedLoop&) { s.q_rad[2] = kNaN; }},
      {"InfInQ", Fault::kStateNotFinite, [](RobotState& s, const ClosedLoop&) { s.q_rad[0] = kInf; }},
      {"NanInQdot", Fault::kStateNotFinite, [](RobotState& s, const ClosedLoop&) { s.qdot_rad_s[4] = kNaN; }},
      {"NanInTau", Fault::kStateNotFinite, [](RobotState& s, const ClosedLoop&) { s.tau_measured_Nm[1] = kNaN; }},
      {"InfInTau", Fault::kStateNotFinite, [](RobotState& s, const ClosedLoop&) { s.tau_measured_Nm[6] = -kInf; }},
      {"ShortQ", Fault::kStateWrongSize, [](RobotState& s, const ClosedLoop&) { s.q_rad.conservativeResize(6); }},
      {"LongQdot", Fault::kStateWrongSize,
       [](RobotState& s, const ClosedLoop&) {
         s.qdot_rad_s.conservativeResize(8);
         s.qdot_rad_s[7] = 0.0;
       }},
      {"EmptyTau", Fault::kStateWrongSize, [](RobotState& s, const ClosedLoop&) { s.tau_measured_Nm.resize(0); }},
      {"VelocityOverLimit", Fault::kJointVelocityLimit,
       [lim](RobotState& s, const ClosedLoop&) { s.qdot_rad_s[3] = -0.95 * lim.velocity_rad_s[3]; }},
      {"PositionPastUpperLimit", Fault::kJointPositionLimit,
       [lim](RobotState& s, const ClosedLoop&) { s.q_rad[1] = lim.upper_rad[1] + 0.01; }},
      {"PositionPastLowerLimit", Fault::kJointPositionLimit,
       [lim](RobotState& s, const ClosedLoop&) { s.q_rad[5] = lim.lower_rad[5] - 0.01; }},
      // One state with a repeated or an old time is skipped, not a safe stop (issue 11):
      // test_state_time.cpp.
  };
}

class SafeStop : public ::testing::TestWithParam<std::size_t> {};

TEST_P(SafeStop, OneBadStateStopsAndHoldsTheArmUntilReset) {
  const BadState bad = badStates()[GetParam()];
  SCOPED_TRACE(bad.name);
  ClosedLoop loop;
  loop.run(0.1);
  const Eigen::Vector3d p0 = loop.panel().translation();
  const Eigen::VectorXd q0 = loop.state().q_rad;

  loop.tick([&](RobotState& s) { bad.corrupt(s, loop); });
  EXPECT_EQ(loop.status().mode, Mode::kSafeStop);
  EXPECT_EQ(loop.status().fault, bad.fault);
  // (the command's size, finiteness and limits are checked on every tick by ClosedLoop)

  // Good states again: still SAFE_STOP (it leaves only on reset), and the arm stays put.
  bool stayed_stopped = true;
  const double travel_m = loop.maxPanelTravel_m(1.0, [&] {
    stayed_stopped = stayed_stopped && loop.status().mode == Mode::kSafeStop && loop.status().fault == bad.fault;
  });
  EXPECT_TRUE(stayed_stopped) << "left SAFE_STOP without a reset";
  EXPECT_LT(travel_m, 3e-3) << "the safe-stop torques let the board move";
  EXPECT_LT((loop.state().q_rad - q0).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT((loop.panel().translation() - p0).norm(), 3e-3);

  // The operator's reset, after a good state: back to IDLE, the board still where it was.
  EXPECT_TRUE(loop.controller().resetFault());
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
  loop.run(0.3);
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_LT((loop.panel().translation() - p0).norm(), 3e-3);
}

INSTANTIATE_TEST_SUITE_P(EachBadState, SafeStop, ::testing::Range<std::size_t>(0, badStates().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& param_info) {
                           return std::string(badStates()[param_info.param].name);
                         });

TEST(HapticController, SafeStopWhileApproachingStopsTheArmAndIgnoresTargets) {
  ClosedLoop loop;
  loop.stream(staticWall(kWallA_m, 15.0 * kDeg, 12));
  loop.run(0.3);  // moving now
  ASSERT_GT(loop.panelVelocity_mps().norm(), 0.05) << "the test needs a moving board";
  const Eigen::Vector3d p_bad = loop.panel().translation();
  loop.tick([](RobotState& s) { s.q_rad[3] = kNaN; });
  ASSERT_EQ(loop.status().mode, Mode::kSafeStop);
  // The arm comes to rest under the joint-space hold near where the bad state came (a board
  // at 0.5 m/s stops well within 5 cm), not at the target, and stays at rest.
  const double travel_stopping_m = loop.maxPanelTravel_m(2.0);
  const Eigen::Vector3d p_stopped = loop.panel().translation();
  const double travel_at_rest_m = loop.maxPanelTravel_m(0.5);
  EXPECT_EQ(loop.status().mode, Mode::kSafeStop) << "a streamed target ended SAFE_STOP";
  EXPECT_LT(travel_stopping_m, 0.05) << "the safe stop let the board run on";
  EXPECT_LT(travel_at_rest_m, 2e-3) << "the arm kept moving in SAFE_STOP";
  EXPECT_GT((p_stopped - kWallA_m).norm(), 0.02) << "SAFE_STOP went on to the target";
  EXPECT_LT((p_stopped - p_bad).norm(), 0.05);
}

TEST(HapticController, ResetFaultNeedsAGoodLastState) {
  ClosedLoop loop;
  EXPECT_FALSE(loop.controller().resetFault()) << "reset reported leaving SAFE_STOP while not in it";
  loop.run(0.05);
  loop.tick([](RobotState& s) { s.qdot_rad_s[0] = kNaN; });
  ASSERT_EQ(loop.status().mode, Mode::kSafeStop);
  EXPECT_FALSE(loop.controller().resetFault()) << "reset right after a bad state (the last state was bad)";
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kSafeStop);
  EXPECT_TRUE(loop.controller().resetFault());
  loop.tick();
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  EXPECT_EQ(loop.status().fault, Fault::kNone);
}

// ---------------------------------------------------------------------------------------
// Bad targets: rejected with the matching fault; the board does not move.

struct BadTarget {
  const char* name;
  Fault fault;
  HapticTarget target;
};

std::vector<BadTarget> badTargets() {
  std::vector<BadTarget> cases;
  auto wall = [&](const char* name, Fault fault, const std::function<void(HapticTarget&)>& edit) {
    HapticTarget t = staticWall(kWallB_m, 0.0, 20);
    edit(t);
    cases.push_back({name, fault, t});
  };
  auto door = [&](const char* name, Fault fault, const std::function<void(HapticTarget&)>& edit) {
    HapticTarget t = doorTarget(21);
    edit(t);
    cases.push_back({name, fault, t});
  };
  wall("WallYawNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.wall_yaw_rad = kNaN; });
  wall("WallYawInf", Fault::kTargetNotFinite, [](HapticTarget& t) { t.wall_yaw_rad = kInf; });
  wall("ContactXNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseContact_m.x() = kNaN; });
  wall("ContactYInf", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseContact_m.y() = kInf; });
  wall("ContactZMinusInf", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseContact_m.z() = -kInf; });
  door("DoorContactNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseContact_m.y() = kNaN; });
  door("HingeXNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseHinge_m.x() = kNaN; });
  door("HingeYInf", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseHinge_m.y() = kInf; });
  door("HingeZNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.p_BaseHinge_m.z() = kNaN; });
  door("WidthNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.door_width_m = kNaN; });
  door("StiffnessInf", Fault::kTargetNotFinite, [](HapticTarget& t) { t.door_stiffness_N_per_m = kInf; });
  door("DampingNan", Fault::kTargetNotFinite, [](HapticTarget& t) { t.door_damping_Ns_per_m = kNaN; });
  wall("UnknownKind", Fault::kTargetBadKind, [](HapticTarget& t) { t.kind = static_cast<TargetKind>(3); });
  wall("UnknownKind255", Fault::kTargetBadKind, [](HapticTarget& t) { t.kind = static_cast<TargetKind>(255); });
  wall("ContactTooFar", Fault::kTargetOutOfRange, [](HapticTarget& t) { t.p_BaseContact_m << 1.5, 0.0, 0.7; });
  wall("SampleIndexPastTheMap", Fault::kTargetOutOfRange, [](HapticTarget& t) {
    t.sample_index = static_cast<std::int32_t>(rigMap()->map().yaw_samples_rad.size());
  });
  wall("SampleIndexNegative", Fault::kTargetOutOfRange, [](HapticTarget& t) { t.sample_index = -2; });
  door("DoorSampleIndexPastTheMap", Fault::kTargetOutOfRange, [](HapticTarget& t) { t.sample_index = 100; });
  door("WidthZero", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_width_m = 0.0; });
  door("WidthNegative", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_width_m = -0.5; });
  door("WidthShorterThanHingeToContact", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_width_m = 0.3; });
  door("StiffnessZero", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_stiffness_N_per_m = 0.0; });
  door("StiffnessNegative", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_stiffness_N_per_m = -100.0; });
  door("DampingNegative", Fault::kTargetBadDoor, [](HapticTarget& t) { t.door_damping_Ns_per_m = -1.0; });
  door("HingeTooClose", Fault::kTargetBadDoor,
       [](HapticTarget& t) { t.p_BaseHinge_m = t.p_BaseContact_m - Eigen::Vector3d(0.0, 0.03, 0.0); });
  return cases;
}

class BadTargetRejected : public ::testing::TestWithParam<std::size_t> {};

TEST_P(BadTargetRejected, WithItsFaultAndTheBoardDoesNotMove) {
  const BadTarget bad = badTargets()[GetParam()];
  SCOPED_TRACE(bad.name);
  ClosedLoop loop;
  loop.run(0.05);
  loop.stream(bad.target);  // a broken VR side keeps sending it
  loop.tick();
  EXPECT_EQ(loop.status().fault, bad.fault);
  EXPECT_EQ(loop.status().mode, Mode::kIdle);
  bool never_moving_mode = true, fault_kept = true;
  const double travel_m = loop.maxPanelTravel_m(1.0, [&] {
    const Mode m = loop.status().mode;
    never_moving_mode = never_moving_mode && m != Mode::kApproach && m != Mode::kDoor && m != Mode::kHold;
    fault_kept = fault_kept && loop.status().fault == bad.fault;
  });
  EXPECT_TRUE(never_moving_mode) << "a rejected target was acted on";
  EXPECT_TRUE(fault_kept) << "the fault did not stay while the bad target kept coming";
  EXPECT_LT(travel_m, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(EachBadTarget, BadTargetRejected, ::testing::Range<std::size_t>(0, badTargets().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& param_info) {
                           return std::string(badTargets()[param_info.param].name);
                         });

TEST(HapticController, StaleTargetHoldsTheBoardInsteadOfGoingOn) {
  // A slow path (0.2 m/s) so that the board is still on its way when the target goes stale.
  ControllerConfig config;
  config.motion.speed_mps = 0.2;
  const Eigen::Vector3d goal_m = kWallB_m + Eigen::Vector3d(0.0, 0.25, 0.0);
  ASSERT_TRUE(mapSaysReachable(goal_m, 0.0));
  ClosedLoop loop(config);
  loop.run(0.05);
  const double t_sent = loop.time_s();
  loop.sendOnce(staticWall(goal_m, 0.0, 30));  // and then nothing
  const bool stale = loop.runUntil([&] { return loop.status().fault == Fault::kTargetStale; }, 1.0);
  ASSERT_TRUE(stale) << "no kTargetStale after 1 s without a target message";
  EXPECT_GE(loop.time_s() - t_sent, config.target_timeout_s - 1e-9) << "stale before target_timeout_s";
  EXPECT_LE(loop.time_s() - t_sent, config.target_timeout_s + 0.01);
  const Eigen::Vector3d p_stale = loop.panel().translation();
  const Eigen::Vector3d p_ref_stale = loop.status().X_BasePanelRef.translation();
  const double remaining_m = (goal_m - p_stale).norm();
  ASSERT_GT(remaining_m, 0.1) << "the test needs a board still far from its goal";
  const double travel_m = loop.maxPanelTravel_m(0.8);
  EXPECT_LT(travel_m, 0.01) << "the board went on toward a stale target";
  EXPECT_LT((loop.status().X_BasePanelRef.translation() - p_ref_stale).norm(), 0.01);
  EXPECT_EQ(loop.status().fault, Fault::kTargetStale);
  EXPECT_NE(loop.status().mode, Mode::kSafeStop);
}

// ---------------------------------------------------------------------------------------
// Limits

TEST(HapticController, TorqueCommandNeverExceedsTheLimitUnderAnAbsurdForce) {
  ClosedLoop loop;  // checks |tau_i| <= torque_limit_fraction * effort_i on every tick
  loop.run(0.05);
  const double t0 = loop.time_s();
  // 600 N sideways at a corner of the board for 0.3 s: far more than the arm can resist.
  loop.setHand([t0](const ClosedLoop& l) {
    Push push;
    if (l.time_s() - t0 < 0.3) push.f_World_N = Eigen::Vector3d(0.0, 600.0, 0.0);
    push.p_BoardLink_m = Eigen::Vector3d(0.2, 0.15, 0.0025);
    return push;
  });
  loop.run(0.6);
  EXPECT_GT(loop.clampedTicks(), 0) << "the test never drove a command to the limit";
  EXPECT_LE(loop.maxTorqueRatio(), loop.controller().config().torque_limit_fraction * (1.0 + 1e-9));
}

TEST(HapticController, TorqueLimitFractionIsHonoured) {
  ControllerConfig config;
  config.torque_limit_fraction = 0.5;
  ClosedLoop loop(config);
  loop.run(0.05);
  const double t0 = loop.time_s();
  loop.setHand([t0](const ClosedLoop& l) {
    Push push;
    if (l.time_s() - t0 < 0.3) push.f_World_N = Eigen::Vector3d(0.0, 0.0, -400.0);
    return push;
  });
  loop.run(0.5);
  EXPECT_GT(loop.clampedTicks(), 0);
  EXPECT_LE(loop.maxTorqueRatio(), 0.5 * (1.0 + 1e-9));
}

TEST(HapticController, PastTheForceLimitTheBoardYieldsAndComesBack) {
  ControllerConfig config;
  config.force_limit_N = 40.0;
  ClosedLoop loop(config);
  const HapticTarget wall = staticWall(kWallB_m, 0.0, 40);
  ASSERT_TRUE(arriveAtWall(loop, wall));
  // A hand of 4 kN/m pressing 20 mm into the wall: against a rigid 20 kN/m wall that is
  // 67 N; a board that yields at 40 N keeps the force near 40 N by moving back.
  constexpr double kHand_N_per_m = 4000.0;
  const Eigen::Vector3d n = wallNormal(0.0);
  const double t0 = loop.time_s();
  double t_leave = 1e9;
  double true_force_N = 0.0;
  // Along -n, from where the board rested before the hand came.
  const Eigen::Vector3d p_rest = loop.panel().translation();
  auto deflection_m = [&](const ClosedLoop& l) { return n.dot(p_rest - l.panel().translation()); };
  loop.setHand([&](const ClosedLoop& l) {
    const double press_m = 0.020 * ramp(l.time_s(), t0, 0.5) - 0.030 * ramp(l.time_s(), t_leave, 0.2);
    true_force_N = std::max(0.0, kHand_N_per_m * (press_m - deflection_m(l)));
    Push push;
    push.f_World_N = -true_force_N * n;
    return push;
  });
  loop.run(1.5);
  EXPECT_EQ(loop.status().mode, Mode::kHold);
  EXPECT_LT(true_force_N, config.force_limit_N + 5.0) << "the board kept pushing past the force limit";
  EXPECT_GT(deflection_m(loop), 0.006) << "the board did not move back along -n";
  // The hand goes away: the board returns to the contact point.
  t_leave = loop.time_s();
  loop.run(1.5);
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_LT((loop.panel().translation() - kWallB_m).norm(), 2e-3);
}

// ---------------------------------------------------------------------------------------
// Construction, configuration and start

struct BadParameter {
  const char* name;  // must appear in the validation text
  std::function<void(ControllerConfig&)> edit;
};

// One update of two controllers that differ in one setting, from the same start and state
// (and target, if any): the torque difference is what that setting adds. Without a target
// the mode is IDLE, free motion.
Eigen::VectorXd torqueAdded(const ControllerConfig& with, const ControllerConfig& without, const RobotState& moving,
                            const HapticTarget* target = nullptr, Mode expected_mode = Mode::kIdle) {
  // Already moving at start: the momentum observer sees no impulse, so no contact.
  RobotState start = moving;
  start.t_s = 0.0;
  HapticController a(rigModel(), rigMap(), with);
  HapticController b(rigModel(), rigMap(), without);
  a.start(start);
  b.start(start);
  if (target != nullptr) {
    a.setTarget(*target, start.t_s);
    b.setTarget(*target, start.t_s);
  }
  const Eigen::VectorXd tau_a = a.update(moving);
  const Eigen::VectorXd tau_b = b.update(moving);
  EXPECT_EQ(a.status().mode, expected_mode) << hwall::control::toString(a.status().fault);
  EXPECT_EQ(a.status().fault, Fault::kNone) << hwall::control::toString(a.status().fault);
  EXPECT_EQ(b.status().mode, expected_mode) << hwall::control::toString(b.status().fault);
  return tau_a - tau_b;
}

RobotState movingState(const Eigen::VectorXd& qdot_rad_s) {
  RobotState s;
  s.t_s = kTick_s;
  s.q_rad = rigConfig().q0_rad;
  s.qdot_rad_s = qdot_rad_s;
  // The sensors read gravity alone: no hand on the board.
  hwall::model::DynamicsData dynamics(rigModel());
  s.tau_measured_Nm = hwall::model::gravityTorques(rigModel(), dynamics, s.q_rad);
  return s;
}

// In free motion the joint damping must not drag the board: its torque has no part that
// the task would feel (J^T+ tau = 0), yet it damps the self-motion.
TEST(HapticController, InFreeMotionJointDampingActsInTheNullspaceOnly) {
  ControllerConfig damped, undamped;
  damped.joint_damping_Nm_s_per_rad = 5.0;
  undamped.joint_damping_Nm_s_per_rad = 0.0;
  const Eigen::VectorXd qdot = (Eigen::VectorXd(7) << 0.1, -0.2, 0.15, 0.1, -0.3, 0.2, 0.25).finished();
  const RobotState moving = movingState(qdot);
  const Eigen::VectorXd added = torqueAdded(damped, undamped, moving);
  hwall::model::RobotData data(rigModel());
  const Eigen::MatrixXd J = hwall::model::tipJacobian(rigModel(), data, moving.q_rad);
  const Eigen::VectorXd wrench = (J * J.transpose()).ldlt().solve(J * added);  // (J^T)^+ tau
  // Unprojected, the same damping would push the board with (J^T)^+ (-D qdot); through the
  // controller's damped pseudo-inverse a trace of that remains.
  const Eigen::VectorXd unprojected = (J * J.transpose()).ldlt().solve(J * (-5.0 * qdot));
  EXPECT_LT(wrench.norm(), 0.01 * unprojected.norm())
      << "the joint damping pushes the board with " << wrench.transpose() << " (unprojected " << unprojected.transpose() << ")";
  EXPECT_GT(added.norm(), 0.1) << "the joint damping does nothing to the self-motion";
  EXPECT_LT(qdot.dot(added), 0.0) << "the damping adds energy";

  // At a door it acts on every joint: the hand's first tap meets the closed door. (Soft
  // Cartesian gains: the closed door is far from the start pose, and the approach gains'
  // pull there would saturate joints.)
  for (ControllerConfig* c : {&damped, &undamped}) {
    c->approach_stiffness_N_per_m = 50.0;
    c->approach_rot_stiffness_Nm_per_rad = 2.0;
  }
  const HapticTarget door = doorTarget();
  const Eigen::VectorXd added_door = torqueAdded(damped, undamped, moving, &door, Mode::kDoor);
  // (On the motion relative to the reference's, qdot - J^+ V_ref: the door's reference has
  // just started and moves by about 5e-5 rad/s at the joints here.)
  EXPECT_LT((added_door + 5.0 * qdot).cwiseAbs().maxCoeff(), 1e-3) << added_door.transpose();
}

TEST(HapticController, AJointFasterThanTheBrakeFractionIsBraked) {
  // Soft Cartesian gains: their damping of so fast a joint would otherwise saturate it.
  ControllerConfig soft;
  soft.approach_stiffness_N_per_m = 50.0;
  soft.approach_rot_stiffness_Nm_per_rad = 2.0;
  ControllerConfig braked = soft, unbraked = soft;
  braked.joint_speed_brake_Nm_s_per_rad = 20.0;
  braked.joint_speed_brake_fraction = 0.7;
  unbraked.joint_speed_brake_Nm_s_per_rad = 0.0;
  const double v_limit = rigModel().limits().velocity_rad_s[3];
  Eigen::VectorXd qdot = Eigen::VectorXd::Zero(7);
  qdot[3] = -0.85 * v_limit;  // past the brake's 0.7, below the safe stop's 0.9
  qdot[1] = 0.65 * rigModel().limits().velocity_rad_s[1];  // below the brake: untouched
  const Eigen::VectorXd added = torqueAdded(braked, unbraked, movingState(qdot));
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(7);
  expected[3] = 20.0 * (0.85 - 0.7) * v_limit;  // against the motion
  EXPECT_LT((added - expected).cwiseAbs().maxCoeff(), 1e-9) << added.transpose();
}

TEST(HapticControllerConfig, DefaultIsValid) {
  EXPECT_EQ(hwall::control::validateControllerConfig(ControllerConfig{}, 7), "");
  ControllerConfig with_posture;
  with_posture.posture_q_rad = Eigen::VectorXd::Zero(7);
  EXPECT_EQ(hwall::control::validateControllerConfig(with_posture, 7), "");
}

TEST(HapticControllerConfig, ValidationNamesEachBadParameter) {
  const std::vector<BadParameter> cases = {
      {"tick_s", [](ControllerConfig& c) { c.tick_s = 0.0; }},
      {"approach_stiffness_N_per_m", [](ControllerConfig& c) { c.approach_stiffness_N_per_m = -1.0; }},
      {"approach_rot_stiffness_Nm_per_rad", [](ControllerConfig& c) { c.approach_rot_stiffness_Nm_per_rad = kNaN; }},
      {"hold_stiffness_N_per_m", [](ControllerConfig& c) { c.hold_stiffness_N_per_m = 0.0; }},
      {"hold_rot_stiffness_Nm_per_rad", [](ControllerConfig& c) { c.hold_rot_stiffness_Nm_per_rad = -5.0; }},
      {"damping_ratio", [](ControllerConfig& c) { c.damping_ratio = kInf; }},
      {"effective_mass_kg", [](ControllerConfig& c) { c.effective_mass_kg = 0.0; }},
      {"effective_inertia_kg_m2", [](ControllerConfig& c) { c.effective_inertia_kg_m2 = -1.0; }},
      {"integral_gain_per_s", [](ControllerConfig& c) { c.integral_gain_per_s = -1.0; }},
      {"integral_limit_N", [](ControllerConfig& c) { c.integral_limit_N = kNaN; }},
      {"posture_stiffness_Nm_per_rad", [](ControllerConfig& c) { c.posture_stiffness_Nm_per_rad = -1.0; }},
      {"posture_damping_Nm_s_per_rad", [](ControllerConfig& c) { c.posture_damping_Nm_s_per_rad = kNaN; }},
      {"posture_q_rad", [](ControllerConfig& c) { c.posture_q_rad = Eigen::VectorXd::Zero(3); }},
      {"posture_q_rad", [](ControllerConfig& c) { c.posture_q_rad = Eigen::VectorXd::Constant(7, kNaN); }},
      {"joint_damping_Nm_s_per_rad", [](ControllerConfig& c) { c.joint_damping_Nm_s_per_rad = -0.5; }},
      {"joint_speed_brake_fraction", [](ControllerConfig& c) { c.joint_speed_brake_fraction = 0.5 * c.reference_joint_speed_fraction; }},
      {"joint_speed_brake_fraction", [](ControllerConfig& c) { c.joint_speed_brake_fraction = c.velocity_limit_fraction; }},
      {"joint_speed_brake_Nm_s_per_rad", [](ControllerConfig& c) { c.joint_speed_brake_Nm_s_per_rad = kNaN; }},
      {"contact_moving_speed_mps", [](ControllerConfig& c) { c.contact_moving_speed_mps = kNaN; }},
      {"joint_limit_zone_rad", [](ControllerConfig& c) { c.joint_limit_zone_rad = -0.1; }},
      {"joint_limit_stiffness_Nm_per_rad", [](ControllerConfig& c) { c.joint_limit_stiffness_Nm_per_rad = kNaN; }},
      {"velocity_limit_fraction", [](ControllerConfig& c) { c.velocity_limit_fraction = 0.0; }},
      {"velocity_limit_fraction", [](ControllerConfig& c) { c.velocity_limit_fraction = 1.5; }},
      {"torque_limit_fraction", [](ControllerConfig& c) { c.torque_limit_fraction = 1.2; }},
      {"torque_limit_fraction", [](ControllerConfig& c) { c.torque_limit_fraction = kNaN; }},
      {"contact_threshold_N", [](ControllerConfig& c) { c.contact_threshold_N = 0.0; }},
      {"release_threshold_N", [](ControllerConfig& c) { c.release_threshold_N = -1.0; }},
      {"release_threshold_N", [](ControllerConfig& c) { c.release_threshold_N = c.contact_threshold_N; }},
      {"release_time_s", [](ControllerConfig& c) { c.release_time_s = 0.0; }},
      {"force_limit_N", [](ControllerConfig& c) { c.force_limit_N = kNaN; }},
      {"force_limit_N", [](ControllerConfig& c) { c.force_limit_N = 0.5 * c.contact_threshold_N; }},
      {"yield_rate_per_s", [](ControllerConfig& c) { c.yield_rate_per_s = 0.0; }},
      {"target_timeout_s", [](ControllerConfig& c) { c.target_timeout_s = -1.0; }},
      {"max_target_distance_m", [](ControllerConfig& c) { c.max_target_distance_m = 0.0; }},
      {"door_virtual_mass_kg", [](ControllerConfig& c) { c.door_virtual_mass_kg = 0.0; }},
      {"door_impact_damping_Ns_per_m", [](ControllerConfig& c) { c.door_impact_damping_Ns_per_m = -1.0; }},
      {"door_impact_damping_time_s", [](ControllerConfig& c) { c.door_impact_damping_time_s = 0.0; }},
      {"door_max_angle_rad", [](ControllerConfig& c) { c.door_max_angle_rad = 0.0; }},
      {"door_max_angle_rad", [](ControllerConfig& c) { c.door_max_angle_rad = 2.0; }},
      {"map_margin_m", [](ControllerConfig& c) { c.map_margin_m = kNaN; }},
      {"sample_frequency_Hz", [](ControllerConfig& c) { c.observer.sample_frequency_Hz = 500.0; }},
      {"gain_per_s", [](ControllerConfig& c) { c.observer.gain_per_s = 0.0; }},
      {"filter_constant", [](ControllerConfig& c) { c.observer.filter_constant = 1.5; }},
      {"pinv_eps", [](ControllerConfig& c) { c.observer.pinv_eps = -1.0; }},
      {"pinv_max_iterations", [](ControllerConfig& c) { c.observer.pinv_max_iterations = 0; }},
      {"g_Base_m_s2", [](ControllerConfig& c) { c.observer.g_Base_m_s2.x() = kNaN; }},
      {"speed_mps", [](ControllerConfig& c) { c.motion.speed_mps = 0.0; }},
      {"accel_mps2", [](ControllerConfig& c) { c.motion.accel_mps2 = -1.0; }},
      {"jerk_mps3", [](ControllerConfig& c) { c.motion.jerk_mps3 = kNaN; }},
      {"yaw_rate_rad_s", [](ControllerConfig& c) { c.motion.yaw_rate_rad_s = 0.0; }},
      {"yaw_accel_rad_s2", [](ControllerConfig& c) { c.motion.yaw_accel_rad_s2 = kInf; }},
      {"yaw_jerk_rad_s3", [](ControllerConfig& c) { c.motion.yaw_jerk_rad_s3 = -2.0; }},
      {"replan_tolerance_m", [](ControllerConfig& c) { c.motion.replan_tolerance_m = -1.0; }},
  };
  for (const BadParameter& bad : cases) {
    ControllerConfig config;
    bad.edit(config);
    const std::string problems = hwall::control::validateControllerConfig(config, 7);
    EXPECT_NE(problems.find(bad.name), std::string::npos)
        << "a bad " << bad.name << " gives: \"" << problems << "\"";
    // The constructor refuses it with the same words.
    try {
      HapticController controller(rigModel(), rigMap(), config);
      ADD_FAILURE() << "the constructor accepted a bad " << bad.name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad.name), std::string::npos) << e.what();
    }
  }
}

// From the schema (visitFields): for every field, each value outside its range (NaN, and
// past each finite bound) is refused with the field's name, by validation and constructor.
TEST(HapticControllerConfig, EveryFieldOutOfItsRangeIsRefusedByName) {
  std::vector<BadParameter> cases;
  int fields = 0;
  hwall::control::visitFields(ControllerConfig{}, [&](const hwall::control::FieldSpec& f, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    ++fields;
    const std::string name = f.name;
    const auto set = [name](double bad) {
      return [name, bad](ControllerConfig& c) {
        hwall::control::visitFields(c, [&](const hwall::control::FieldSpec& g, auto& field) {
          using U = std::decay_t<decltype(field)>;
          if (name != g.name) return;
          if constexpr (std::is_same_v<U, double>) field = bad;
          else if constexpr (std::is_same_v<U, int>) field = static_cast<int>(bad);
          else if constexpr (std::is_same_v<U, Eigen::Vector3d>) field.x() = bad;
          else if constexpr (std::is_same_v<U, Eigen::VectorXd>) field = Eigen::VectorXd::Constant(7, bad);
        });
      };
    };
    if constexpr (std::is_same_v<T, hwall::control::BoardPath>) {
      return;  // an enum: every value is valid
    } else {
      if constexpr (!std::is_same_v<T, int>) cases.push_back({f.name, set(kNaN)});
      if (std::isfinite(f.range.min)) cases.push_back({f.name, set(f.range.min_open ? f.range.min : f.range.min - 1.0)});
      if (std::isfinite(f.range.max)) cases.push_back({f.name, set(f.range.max_open ? f.range.max : f.range.max + 1.0)});
    }
  });
  EXPECT_GE(fields, 60);
  EXPECT_GE(cases.size(), 100u);
  for (const BadParameter& bad : cases) {
    ControllerConfig config;
    bad.edit(config);
    const std::string problems = hwall::control::validateControllerConfig(config, 7);
    EXPECT_NE(problems.find(bad.name), std::string::npos) << "a bad " << bad.name << " gives: \"" << problems << "\"";
    EXPECT_THROW(HapticController(rigModel(), rigMap(), config), std::invalid_argument) << bad.name;
  }
}

// The benchmark's --set: every field settable by name from text, unknown names refused.
TEST(HapticControllerConfig, EveryFieldIsSetByNameFromText) {
  ControllerConfig config;
  hwall::control::setControllerConfigField(config, "hold_stiffness_N_per_m", "12345.5");
  EXPECT_EQ(config.hold_stiffness_N_per_m, 12345.5);
  hwall::control::setControllerConfigField(config, "observer.pinv_max_iterations", "42");
  EXPECT_EQ(config.observer.pinv_max_iterations, 42);
  hwall::control::setControllerConfigField(config, "observer.g_Base_m_s2", "0,0,-9.8");
  EXPECT_EQ(config.observer.g_Base_m_s2, Eigen::Vector3d(0.0, 0.0, -9.8));
  hwall::control::setControllerConfigField(config, "motion.path", "cartesian");
  EXPECT_EQ(config.motion.path, hwall::control::BoardPath::kCartesian);
  *hwall::control::controllerConfigNumber(config, "motion.speed_mps") = 0.25;
  EXPECT_EQ(config.motion.speed_mps, 0.25);
  EXPECT_EQ(hwall::control::controllerConfigFieldText(config, "motion.speed_mps"), "0.25");
  EXPECT_THROW(hwall::control::setControllerConfigField(config, "hold_stifness_N_per_m", "1"), std::invalid_argument);
  EXPECT_THROW(hwall::control::setControllerConfigField(config, "tick_s", "1ms"), std::invalid_argument);
  EXPECT_THROW(hwall::control::setControllerConfigField(config, "observer.pinv_max_iterations", "1.5"),
               std::invalid_argument);
  EXPECT_THROW(hwall::control::controllerConfigNumber(config, "motion.path"), std::invalid_argument);
  // Each field's own text round-trips (the setter and the printer agree on every type).
  ControllerConfig copy;
  copy.posture_q_rad = Eigen::VectorXd::Constant(7, 0.125);
  config.posture_q_rad = Eigen::VectorXd::Zero(7);
  hwall::control::visitFields(copy, [&](const hwall::control::FieldSpec& f, const auto&) {
    hwall::control::setControllerConfigField(config, f.name, hwall::control::controllerConfigFieldText(copy, f.name));
    EXPECT_EQ(hwall::control::controllerConfigFieldText(config, f.name),
              hwall::control::controllerConfigFieldText(copy, f.name));
  });
  EXPECT_EQ(config.posture_q_rad, copy.posture_q_rad);
  EXPECT_EQ(config.motion.path, copy.motion.path);
}

TEST(HapticControllerConfig, ValidationListsEveryProblemOnItsOwnLine) {
  ControllerConfig config;
  config.tick_s = -1.0;
  config.hold_stiffness_N_per_m = kNaN;
  config.target_timeout_s = 0.0;
  const std::string problems = hwall::control::validateControllerConfig(config, 7);
  std::istringstream lines(problems);
  int with_tick = 0, with_hold = 0, with_timeout = 0, count = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    ++count;
    with_tick += line.find("tick_s") != std::string::npos;
    with_hold += line.find("hold_stiffness_N_per_m") != std::string::npos;
    with_timeout += line.find("target_timeout_s") != std::string::npos;
  }
  EXPECT_GE(with_tick, 1) << problems;
  EXPECT_GE(with_hold, 1) << problems;
  EXPECT_GE(with_timeout, 1) << problems;
  EXPECT_GE(count, 3) << problems;
}

TEST(HapticControllerConfig, ConstructorThrowsOnANullMap) {
  try {
    HapticController controller(rigModel(), nullptr, ControllerConfig{});
    FAIL() << "constructed without a map";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("map"), std::string::npos) << e.what();
  }
}

TEST(HapticControllerConfig, StartThrowsOnABadFirstState) {
  HapticController controller(rigModel(), rigMap(), ControllerConfig{});
  RobotState good;
  good.t_s = 0.0;
  good.q_rad = rigConfig().q0_rad;
  good.qdot_rad_s = Eigen::VectorXd::Zero(7);
  good.tau_measured_Nm = Eigen::VectorXd::Zero(7);
  const hwall::model::JointLimits& lim = rigModel().limits();
  const std::vector<std::pair<const char*, std::function<void(RobotState&)>>> cases = {
      {"NaN q", [](RobotState& s) { s.q_rad[3] = kNaN; }},
      {"inf qdot", [](RobotState& s) { s.qdot_rad_s[0] = kInf; }},
      {"NaN tau", [](RobotState& s) { s.tau_measured_Nm[6] = kNaN; }},
      {"NaN time", [](RobotState& s) { s.t_s = kNaN; }},
      {"6 joints", [](RobotState& s) { s.q_rad.conservativeResize(6); }},
      {"no tau", [](RobotState& s) { s.tau_measured_Nm.resize(0); }},
      {"past a position limit", [&lim](RobotState& s) { s.q_rad[1] = lim.upper_rad[1] + 0.05; }},
      {"over a velocity limit", [&lim](RobotState& s) { s.qdot_rad_s[2] = lim.velocity_rad_s[2]; }},
  };
  for (const auto& [name, edit] : cases) {
    RobotState bad = good;
    edit(bad);
    EXPECT_THROW(controller.start(bad), std::invalid_argument) << name;
  }
  EXPECT_NO_THROW(controller.start(good));
  EXPECT_EQ(controller.status().mode, Mode::kIdle);
}

TEST(HapticControllerConfig, ModeNamesAreDistinct) {
  const std::vector<Mode> modes = {Mode::kIdle, Mode::kApproach, Mode::kHold,
                                   Mode::kDoor, Mode::kUnreachable, Mode::kSafeStop};
  for (std::size_t i = 0; i < modes.size(); ++i) {
    ASSERT_NE(hwall::control::toString(modes[i]), nullptr);
    EXPECT_GT(std::string(hwall::control::toString(modes[i])).size(), 0u);
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_NE(std::string(hwall::control::toString(modes[i])), hwall::control::toString(modes[j]));
  }
}

// ---------------------------------------------------------------------------------------
// The real-time contract (issue 11): measured period, noexcept, prepared targets, timing.

RobotState restingHome(double t_s) {
  RobotState s;
  s.t_s = t_s;
  s.q_rad = rigConfig().q0_rad;
  s.qdot_rad_s = Eigen::VectorXd::Zero(7);
  hwall::model::DynamicsData dyn(rigModel());
  s.tau_measured_Nm = hwall::model::gravityTorques(rigModel(), dyn, s.q_rad);  // no hand
  return s;
}

TEST(HapticControllerContract, TheControlThreadsCallsAreNoexcept) {
  HapticController controller(rigModel(), rigMap(), ControllerConfig{});
  const RobotState s = restingHome(0.0);
  const hwall::control::PreparedTarget prepared;
  EXPECT_TRUE(noexcept(controller.update(s)));
  EXPECT_TRUE(noexcept(controller.applyTarget(prepared, 0.0)));
  EXPECT_TRUE(noexcept(controller.resetFault()));
  EXPECT_TRUE(noexcept(controller.noteUpdateWork(1e-5)));
  const hwall::control::UserHand hand;
  EXPECT_TRUE(noexcept(controller.setUserHand(hand)));
  // A prepared target is handed over by value: a copy allocates nothing (no heap members).
  HapticTarget door;
  door.kind = TargetKind::kDoor;
  door.p_BaseContact_m = kDoorContact_m;
  door.p_BaseHinge_m = kDoorHinge_m;
  door.door_width_m = 0.6;
  door.door_stiffness_N_per_m = 150.0;
  const hwall::control::PreparedTarget source = controller.prepareTarget(door);
  ASSERT_TRUE(source.door.has_value());
  hwall::control::PreparedTarget copy;
  g_allocations = 0;
  g_count_allocations = true;
  copy = source;
  const hwall::control::PreparedTarget constructed(copy);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(constructed.door.has_value());
}

// The board's reference advances by the states' stamps: 100 states 2 ms apart take it as far
// as 200 states 1 ms apart (a fixed tick would leave it half-way).
TEST(HapticControllerContract, UpdateIntegratesTheMeasuredPeriod) {
  ControllerConfig config;
  HapticController at_1ms(rigModel(), rigMap(), config), at_2ms(rigModel(), rigMap(), config);
  at_1ms.start(restingHome(0.0));
  at_2ms.start(restingHome(0.0));
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = kWallB_m;
  at_1ms.setTarget(wall, 0.0);
  at_2ms.setTarget(wall, 0.0);
  const Eigen::Vector3d p_start = at_1ms.status().X_BasePanelRef.translation();
  for (int k = 1; k <= 200; ++k) at_1ms.update(restingHome(k * 1e-3));
  for (int k = 1; k <= 100; ++k) at_2ms.update(restingHome(k * 2e-3));
  ASSERT_EQ(at_2ms.status().mode, Mode::kApproach);
  const Eigen::Vector3d p_1ms = at_1ms.status().X_BasePanelRef.translation();
  const Eigen::Vector3d p_2ms = at_2ms.status().X_BasePanelRef.translation();
  EXPECT_GT((p_1ms - p_start).norm(), 0.01) << "the reference moved";
  EXPECT_LT((p_2ms - p_1ms).norm(), 1e-4) << "2 ms periods: " << (p_2ms - p_start).norm() << " m, 1 ms: "
                                          << (p_1ms - p_start).norm() << " m";
  EXPECT_NEAR(at_2ms.status().timing.period_s, 2e-3, 1e-12);
  EXPECT_EQ(at_2ms.status().timing.late_periods, 100u) << "2 ms is above late_period_s";
  EXPECT_EQ(at_1ms.status().timing.late_periods, 0u);
}

// A gap in the stream (a period above max_period_s) is a bounded step, not a jump, and not
// a fault: the reference moves by max_period_s worth of path only; the observer restarts.
TEST(HapticControllerContract, AGapIsABoundedStep) {
  ControllerConfig config;
  HapticController gapped(rigModel(), rigMap(), config), steady(rigModel(), rigMap(), config);
  gapped.start(restingHome(0.0));
  steady.start(restingHome(0.0));
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = kWallB_m;
  gapped.setTarget(wall, 0.0);
  steady.setTarget(wall, 0.0);
  for (int k = 1; k <= 50; ++k) {
    gapped.update(restingHome(k * 1e-3));
    steady.update(restingHome(k * 1e-3));
  }
  gapped.update(restingHome(0.05 + 0.2));  // 200 ms without a state
  steady.update(restingHome(0.05 + config.max_period_s));
  EXPECT_EQ(gapped.status().mode, Mode::kApproach);
  EXPECT_EQ(gapped.status().fault, Fault::kNone);
  EXPECT_EQ(gapped.status().timing.gaps, 1u);
  EXPECT_FALSE(gapped.status().wrench.valid) << "the observer restarted";
  EXPECT_LT((gapped.status().X_BasePanelRef.translation() - steady.status().X_BasePanelRef.translation()).norm(), 1e-9);
  gapped.update(restingHome(0.05 + 0.2 + 1e-3));
  EXPECT_TRUE(gapped.status().wrench.valid);
  EXPECT_LT(std::abs(gapped.status().wrench.normal_force_N), 0.5) << "no hand, no force after the restart";
}

// prepareTarget + applyTarget is setTarget; the prepared target carries its result (door
// included), and applying it allocates nothing.
TEST(HapticControllerContract, PreparedTargetsActLikeSetTarget) {
  ControllerConfig config;
  HapticController split(rigModel(), rigMap(), config), whole(rigModel(), rigMap(), config);
  split.start(restingHome(0.0));
  whole.start(restingHome(0.0));
  HapticTarget door;
  door.kind = TargetKind::kDoor;
  door.target_id = 7;
  door.p_BaseContact_m = kDoorContact_m;
  door.p_BaseHinge_m = kDoorHinge_m;
  door.door_width_m = 0.6;
  door.door_stiffness_N_per_m = 150.0;
  door.door_damping_Ns_per_m = 5.0;
  const hwall::control::PreparedTarget prepared = split.prepareTarget(door);
  EXPECT_EQ(prepared.rejected, Fault::kNone);
  EXPECT_TRUE(prepared.door.has_value());
  EXPECT_TRUE(prepared.reachable);
  hwall::control::PreparedTarget handed_over;
  handed_over = prepared;  // the node's lock-free hand-over copies it
  split.applyTarget(handed_over, 0.0);
  whole.setTarget(door, 0.0);
  for (int k = 1; k <= 100; ++k) {
    const Eigen::VectorXd a = split.update(restingHome(k * 1e-3));
    const Eigen::VectorXd b = whole.update(restingHome(k * 1e-3));
    ASSERT_EQ(a, b) << "tick " << k;
  }
  EXPECT_EQ(split.status().mode, Mode::kDoor);
  HapticTarget bad = door;
  bad.door_width_m = kNaN;
  EXPECT_EQ(split.prepareTarget(bad).rejected, Fault::kTargetNotFinite);
  split.applyTarget(split.prepareTarget(bad), 0.101);
  split.update(restingHome(0.101));
  EXPECT_EQ(split.status().fault, Fault::kTargetNotFinite);
}

TEST(HapticControllerContract, NoteUpdateWorkFeedsTheDeadlineMonitor) {
  ControllerConfig config;
  HapticController controller(rigModel(), rigMap(), config);
  controller.start(restingHome(0.0));
  controller.update(restingHome(1e-3));
  controller.noteUpdateWork(0.2 * config.update_work_budget_s);
  controller.update(restingHome(2e-3));
  controller.noteUpdateWork(3.0 * config.update_work_budget_s);
  const hwall::control::TickTiming& timing = controller.status().timing;
  EXPECT_EQ(timing.deadline_misses, 1u);
  EXPECT_EQ(timing.update_work_max_s, 3.0 * config.update_work_budget_s);
  EXPECT_NEAR(timing.period_max_s, 1e-3, 1e-12);
  controller.start(restingHome(1.0));
  EXPECT_EQ(controller.status().timing.deadline_misses, 0u) << "start() clears the monitor";
}

}  // namespace
