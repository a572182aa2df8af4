// The command's gravity part and the dry run (ControllerConfig::robot_compensates_gravity,
// ::dry_run; stages::commandTorque): four controllers of the four settings get the same
// states and targets (open loop: a scripted arm, no simulator, so that their inputs are
// identical) and must agree on everything but the command:
//   (0, 0) tau                 the simulator's command
//   (1, 0) tau - g(q)          KUKA FRI torque mode: the robot adds its own g(q)
//   (0, 1) g(q)                dry run: the arm floats, the board does not move
//   (1, 1) 0                   dry run on the real robot: nothing is commanded
// g(q) here is the test's own (hwall::model::gravityTorques at the state's link-side q), not
// the controller's. Both the rigid arm (the header's defaults) and the elastic one
// (controller.yaml's joint stiffness: g is taken at the link side q = theta - tau_J / K).
#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::ControllerStatus;
using hwall::control::HapticController;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::control::TargetKind;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
const std::string kMapPath = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
constexpr double kTick_s = 1e-3;
constexpr double kDeg = M_PI / 180.0;

const hwall::model::RobotModel& rigModel() {
  static const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(kRigUrdf);
  return model;
}
std::shared_ptr<const hwall::map::ReachabilityLookup> rigMap() {
  static const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(kMapPath));
  return map;
}

Eigen::VectorXd homePose() {
  Eigen::VectorXd q(7);
  q << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  return q * kDeg;
}

// The scripted arm: the home pose swaying by 0.02 rad at 0.5 Hz on every joint, its torque
// sensors reading the gravity torque (no contact) plus 1 N m of noise-free ripple.
RobotState scriptedState(double t_s, const Eigen::VectorXd& K) {
  hwall::model::DynamicsData dyn(rigModel());
  RobotState s;
  s.t_s = t_s;
  const double w = 2.0 * M_PI * 0.5;
  s.q_rad = homePose().array() + 0.02 * std::sin(w * t_s);
  s.qdot_rad_s = Eigen::VectorXd::Constant(7, 0.02 * w * std::cos(w * t_s));
  // A rigid arm reports the link position; an elastic one the motor's, theta = q + tau_J / K
  // (iterated twice: tau_J is the gravity torque at the link side).
  Eigen::VectorXd q_link = s.q_rad;
  Eigen::VectorXd tau = hwall::model::gravityTorques(rigModel(), dyn, q_link);
  if (K.size() == 7) {
    for (int k = 0; k < 2; ++k) {
      tau = hwall::model::gravityTorques(rigModel(), dyn, q_link);
      s.q_rad = q_link + tau.cwiseQuotient(K);
    }
  }
  s.tau_measured_Nm = tau.array() + std::sin(3.0 * w * t_s);
  return s;
}

// The gravity torque at the state's link side, the test's own.
Eigen::VectorXd gravityAt(const RobotState& s, const Eigen::VectorXd& K) {
  hwall::model::DynamicsData dyn(rigModel());
  const Eigen::VectorXd q = K.size() == 7 ? Eigen::VectorXd(s.q_rad - s.tau_measured_Nm.cwiseQuotient(K)) : s.q_rad;
  return hwall::model::gravityTorques(rigModel(), dyn, q);
}

HapticTarget wall() {
  HapticTarget t;
  t.kind = TargetKind::kStaticWall;
  t.target_id = 7;
  t.wall_yaw_rad = 0.0;
  t.sample_index = -1;
  t.p_BaseContact_m = Eigen::Vector3d(0.85, -0.05, 0.45);
  return t;
}

struct Rig {
  const char* name;
  Eigen::VectorXd K;  // empty: rigid
};

std::vector<Rig> rigs() {
  Eigen::VectorXd K(7);
  K << 10000.0, 10000.0, 6000.0, 6000.0, 4000.0, 2000.0, 2000.0;  // launch_ros1/config/controller.yaml's
  return {{"rigid", Eigen::VectorXd()}, {"elastic", K}};
}

class GravitySwitch : public ::testing::TestWithParam<std::size_t> {};

// Everything the status says that the command could change, compared between two controllers.
void expectSameStatus(const ControllerStatus& a, const ControllerStatus& b, double t_s, const char* who) {
  ASSERT_EQ(a.mode, b.mode) << who << " at t = " << t_s;
  ASSERT_EQ(a.fault, b.fault) << who << " at t = " << t_s;
  ASSERT_EQ(a.target_id, b.target_id) << who << " at t = " << t_s;
  ASSERT_EQ(a.reachable, b.reachable) << who << " at t = " << t_s;
  ASSERT_EQ(a.sample_index, b.sample_index) << who << " at t = " << t_s;
  ASSERT_EQ(a.in_contact, b.in_contact) << who << " at t = " << t_s;
  ASSERT_EQ(a.wrench.valid, b.wrench.valid) << who << " at t = " << t_s;
  ASSERT_EQ(a.wrench.normal_force_N, b.wrench.normal_force_N) << who << " at t = " << t_s;
  ASSERT_TRUE(a.X_BasePanelRef.isApprox(b.X_BasePanelRef, 0.0)) << who << " at t = " << t_s;
  ASSERT_EQ(a.goal_stalled, b.goal_stalled) << who << " at t = " << t_s;
}

TEST_P(GravitySwitch, OnlyTheCommandDiffersAndItIsTauMinusGravityOrGravityOrZero) {
  const Rig rig = rigs()[GetParam()];
  SCOPED_TRACE(rig.name);
  ControllerConfig base;
  base.joint_stiffness_Nm_per_rad = rig.K;
  std::vector<std::unique_ptr<HapticController>> c;
  for (int dry = 0; dry <= 1; ++dry) {
    for (int comp = 0; comp <= 1; ++comp) {
      ControllerConfig config = base;
      config.dry_run = dry;
      config.robot_compensates_gravity = comp;
      c.push_back(std::make_unique<HapticController>(rigModel(), rigMap(), config));
    }
  }
  HapticController& sim = *c[0];      // dry 0, comp 0
  HapticController& fri = *c[1];      // dry 0, comp 1
  HapticController& dry_sim = *c[2];  // dry 1, comp 0
  HapticController& dry_fri = *c[3];  // dry 1, comp 1

  RobotState s = scriptedState(0.0, rig.K);
  for (auto& controller : c) controller->start(s);
  bool approached = false, safe_stopped = false, law_acts = false;
  for (int i = 1; i <= 3000; ++i) {
    const double t_s = i * kTick_s;
    s = scriptedState(t_s, rig.K);
    if (i == 100)
      for (auto& controller : c) controller->setTarget(wall(), t_s);
    if (i == 2500) s.q_rad[3] = std::nan("");  // a bad state: SAFE_STOP, the last good gravity held
    const Eigen::VectorXd tau = sim.update(s);
    const Eigen::VectorXd tau_fri = fri.update(s);
    const Eigen::VectorXd g_dry = dry_sim.update(s);
    const Eigen::VectorXd zero = dry_fri.update(s);
    expectSameStatus(sim.status(), fri.status(), t_s, "robot_compensates_gravity");
    expectSameStatus(sim.status(), dry_sim.status(), t_s, "dry_run");
    expectSameStatus(sim.status(), dry_fri.status(), t_s, "dry_run + robot_compensates_gravity");

    // The dry run's command is the gravity torque, exactly the law's own: the FRI command is
    // the simulator's less it.
    ASSERT_TRUE(((tau - g_dry) - tau_fri).cwiseAbs().maxCoeff() <= 1e-12) << "t = " << t_s;
    ASSERT_EQ(zero, Eigen::VectorXd::Zero(7)) << "t = " << t_s;
    // ... and that gravity torque is g(q) at this state (a good one) as the test computes it.
    if (i != 2500) ASSERT_LT((g_dry - gravityAt(s, rig.K)).cwiseAbs().maxCoeff(), 1e-9) << "t = " << t_s;
    approached = approached || sim.status().mode == Mode::kApproach;
    safe_stopped = safe_stopped || sim.status().mode == Mode::kSafeStop;
    // The law does more than gravity (else tau - g = 0 would prove nothing).
    law_acts = law_acts || (tau - g_dry).cwiseAbs().maxCoeff() > 1.0;
  }
  EXPECT_TRUE(approached) << "the wall never put the controllers in APPROACH";
  EXPECT_TRUE(safe_stopped) << "the NaN state did not SAFE_STOP";
  EXPECT_TRUE(law_acts) << "the law's torque never differed from gravity by 1 N m";
}

INSTANTIATE_TEST_SUITE_P(RigidAndElastic, GravitySwitch, ::testing::Range<std::size_t>(0, 2),
                         [](const ::testing::TestParamInfo<std::size_t>& info) { return rigs()[info.param].name; });

TEST(GravitySwitch, TheSwitchesAreZeroOrOneAndSayWhichIsWrong) {
  ControllerConfig config;
  EXPECT_EQ(config.robot_compensates_gravity, 0) << "the default is the simulator's";
  EXPECT_EQ(config.dry_run, 0);
  EXPECT_EQ(hwall::control::validateControllerConfig(config, 7), "");
  config.robot_compensates_gravity = 2;
  config.dry_run = -1;
  const std::string problems = hwall::control::validateControllerConfig(config, 7);
  EXPECT_NE(problems.find("robot_compensates_gravity"), std::string::npos) << problems;
  EXPECT_NE(problems.find("dry_run"), std::string::npos) << problems;
  ControllerConfig set;
  hwall::control::setControllerConfigField(set, "robot_compensates_gravity", "1");
  hwall::control::setControllerConfigField(set, "dry_run", "1");
  EXPECT_EQ(set.robot_compensates_gravity, 1);
  EXPECT_EQ(set.dry_run, 1);
}

}  // namespace
