// hwall::sim::RigWorld: the rig in DART, driven in torque mode. The arm must move as the
// URDF's rigid-body dynamics say (checked against KDL's independent dynamics of the same
// URDF), conserve energy without damping and lose exactly the damping's work with it, hold
// still under gravity compensation, and its torque sensors must read the torque each joint
// transmits (link-side equation of motion, including friction, damping and an external force).
#include <gtest/gtest.h>

#include <dart/collision/CollisionResult.hpp>
#include <dart/constraint/ConstraintSolver.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <kdl/chaindynparam.hpp>

#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_truth.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/rig_world_fields.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace {

using hwall::sim::CommandResult;
using hwall::sim::RigState;
using hwall::sim::RigWorld;
using hwall::sim::RigWorldConfig;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
constexpr double kDeg = M_PI / 180.0;

Eigen::VectorXd homePose() {
  Eigen::VectorXd q(7);
  q << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  return q * kDeg;
}

RigWorldConfig baseConfig() {
  RigWorldConfig config;
  config.urdf_path = kRigUrdf;
  config.q0_rad = homePose();
  return config;
}

// KDL's dynamics of the chain iiwa_link_0 -> panel (the base frame is the world frame
// translated, so gravity is the same vector in both).
struct KdlDynamics {
  hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(kRigUrdf);
  hwall::model::RobotData data{model};
  KDL::ChainDynParam dyn{model.chain(), KDL::Vector(0.0, 0.0, -9.81)};

  Eigen::VectorXd gravity(const Eigen::VectorXd& q) {
    KDL::JntArray jq(7), g(7);
    jq.data = q;
    dyn.JntToGravity(jq, g);
    return g.data;
  }
  Eigen::MatrixXd mass(const Eigen::VectorXd& q) {
    KDL::JntArray jq(7);
    jq.data = q;
    KDL::JntSpaceInertiaMatrix m(7);
    dyn.JntToMass(jq, m);
    return m.data;
  }
  Eigen::VectorXd coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) {
    KDL::JntArray jq(7), jqd(7), c(7);
    jq.data = q;
    jqd.data = qdot;
    dyn.JntToCoriolis(jq, jqd, c);
    return c.data;
  }
  // 6 x 7, rows (v, w), base frame, reference point the panel origin.
  Eigen::MatrixXd panelJacobian(const Eigen::VectorXd& q) {
    return hwall::model::tipJacobian(model, data, q);
  }
};

// Kinetic plus potential energy. The potential energy is summed here from the centres of mass
// because DART 6.12's BodyNode::computePotentialEnergy uses each body's frame origin instead.
double totalEnergy_J(RigWorld& rig) {
  const dart::dynamics::SkeletonPtr& skeleton = rig.skeleton();
  double potential_J = 0.0;
  for (std::size_t b = 0; b < skeleton->getNumBodyNodes(); ++b) {
    const dart::dynamics::BodyNode* body = skeleton->getBodyNode(b);
    potential_J -= body->getMass() * rig.config().gravity_World_m_s2.dot(body->getCOM());
  }
  return skeleton->computeKineticEnergy() + potential_J;
}

bool anyContact(RigWorld& rig) {
  return rig.world()->getLastCollisionResult().getNumContacts() > 0;
}

TEST(RigWorld, JointsAreTheArmsInChainOrderWithUrdfEffortLimits) {
  RigWorld rig(baseConfig());
  ASSERT_EQ(rig.numJoints(), 7);
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(kRigUrdf);
  EXPECT_EQ(rig.jointNames(), model.jointNames());
  for (int j = 0; j < 7; ++j) EXPECT_DOUBLE_EQ(rig.effortLimits_Nm()[j], model.limits().effort_Nm[j]);
  EXPECT_EQ(rig.state().q_rad, homePose());
  EXPECT_DOUBLE_EQ(rig.timeStep_s(), 1e-3);
}

TEST(RigWorld, ZeroTorqueStepAcceleratesAsKdlDynamicsSay) {
  RigWorld rig(baseConfig());
  KdlDynamics kdl;
  const Eigen::VectorXd q = homePose();
  const Eigen::VectorXd qdd_expected = kdl.mass(q).ldlt().solve(-kdl.gravity(q));
  rig.setJointTorqueCommand(Eigen::VectorXd::Zero(7));
  const RigState& state = rig.step();
  ASSERT_FALSE(anyContact(rig));
  const Eigen::VectorXd qdd_sim = state.qdot_rad_s / rig.timeStep_s();
  // Semi-implicit Euler: the first step's velocity change is exactly dt * qdd(q0, 0).
  EXPECT_LT((qdd_sim - qdd_expected).cwiseAbs().maxCoeff(), 1e-6 * qdd_expected.cwiseAbs().maxCoeff())
      << "sim " << qdd_sim.transpose() << "\nkdl " << qdd_expected.transpose();
  EXPECT_GT(qdd_expected.cwiseAbs().maxCoeff(), 1.0);  // the arm does fall from the home pose
}

// Runs `seconds` of zero-torque fall; returns (energy lost, damping work) in J. The fall must
// stay free: no contact and below the joints' velocity limits (which the constraint solver
// enforces by taking energy out).
std::pair<double, double> fall(RigWorld& rig, double seconds, const Eigen::VectorXd& damping) {
  const double e0 = totalEnergy_J(rig);
  double damping_work_J = 0.0;
  const int steps = static_cast<int>(std::lround(seconds / rig.timeStep_s()));
  const Eigen::VectorXd velocity_limit = rig.skeleton()->getVelocityUpperLimits();
  for (int k = 0; k < steps; ++k) {
    rig.setJointTorqueCommand(Eigen::VectorXd::Zero(7));
    const Eigen::VectorXd qdot_before = rig.state().qdot_rad_s;
    const RigState& state = rig.step();
    // DART treats damping implicitly (force from the end-of-step velocity); the work over a
    // step is then d * qdot_before . qdot_after * dt to first order.
    damping_work_J += (damping.array() * qdot_before.array() * state.qdot_rad_s.array()).sum() * rig.timeStep_s();
    if (anyContact(rig) || (state.qdot_rad_s.cwiseAbs().array() >= velocity_limit.array()).any()) {
      ADD_FAILURE() << "contact or velocity limit at t = " << state.time_s << " s: the test must fall freely";
      break;
    }
  }
  return {e0 - totalEnergy_J(rig), damping_work_J};
}

TEST(RigWorld, FallingWithoutDampingConservesEnergyToFirstOrderInTheStep) {
  // Semi-implicit Euler is first order: its energy error is about dt/2 times the power of
  // gravity, so it must be small at 1 ms and halve with the step.
  RigWorld rig(baseConfig());
  const auto [lost_J, damping_J] = fall(rig, 0.1, Eigen::VectorXd::Zero(7));
  EXPECT_DOUBLE_EQ(damping_J, 0.0);
  const double kinetic_J = rig.skeleton()->computeKineticEnergy();
  ASSERT_GT(kinetic_J, 1.0) << "the arm should have fallen";
  EXPECT_LT(std::abs(lost_J), 0.015 * kinetic_J) << "lost " << lost_J << " J of " << kinetic_J << " J kinetic";

  RigWorldConfig fine = baseConfig();
  fine.time_step_s = 0.5e-3;
  RigWorld fine_rig(fine);
  const double fine_lost_J = fall(fine_rig, 0.1, Eigen::VectorXd::Zero(7)).first;
  EXPECT_NEAR(fine_rig.skeleton()->computeKineticEnergy(), kinetic_J, 0.02 * kinetic_J);
  EXPECT_LT(std::abs(fine_lost_J), 0.6 * std::abs(lost_J)) << fine_lost_J << " J vs " << lost_J << " J";
}

TEST(RigWorld, FallingWithDampingLosesTheDampingWork) {
  RigWorldConfig config = baseConfig();
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, 2.0);
  RigWorld rig(config);
  const auto [lost_J, damping_J] = fall(rig, 0.1, config.joint_damping_Nm_s_rad);
  ASSERT_GT(damping_J, 0.05);
  // Integrator error as above (1.5 % of the kinetic energy) plus 2 % of the damping work.
  EXPECT_NEAR(lost_J, damping_J, 0.02 * damping_J + 0.015 * rig.skeleton()->computeKineticEnergy());
  EXPECT_GT(lost_J, 0.5 * damping_J);  // damping does take energy out
}

TEST(RigWorld, KdlGravityCompensationHoldsTheArmStill) {
  RigWorld rig(baseConfig());
  KdlDynamics kdl;
  const Eigen::VectorXd q0 = homePose();
  for (int k = 0; k < 2000; ++k) {
    rig.setJointTorqueCommand(kdl.gravity(rig.state().q_rad));
    rig.step();
  }
  EXPECT_LT((rig.state().q_rad - q0).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(rig.state().qdot_rad_s.cwiseAbs().maxCoeff(), 1e-6);
  // Without damping or friction the sensors read exactly what the motors apply: gravity.
  EXPECT_LT((rig.state().tau_transmitted_Nm - kdl.gravity(q0)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_FALSE(rig.state().command_stale);
}

TEST(RigWorld, AtRestWithAPushOnTheBoardSensorsReadGravityMinusJacobianTransposeForce) {
  // The motors command g - J^T f plus an offset smaller than the joints' stiction: the arm
  // stays at rest, and the sensors (behind the friction, like the iiwa's) read the link-side
  // load g(q) - J^T f, not the command. Equivalently: reading + J^T f = g.
  RigWorldConfig config = baseConfig();
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 2.0);
  RigWorld rig(config);
  KdlDynamics kdl;
  const Eigen::VectorXd q0 = homePose();
  const Eigen::Vector3d f_World_N(-20.0, 5.0, -8.0);  // a palm pushing the board back and down
  const Eigen::MatrixXd J = kdl.panelJacobian(q0);
  const Eigen::VectorXd load_Nm = kdl.gravity(q0) - J.topRows<3>().transpose() * f_World_N;
  Eigen::VectorXd offset_Nm(7);
  offset_Nm << 1.5, -1.0, 1.2, -1.5, 0.8, -0.5, 1.0;
  for (int k = 0; k < 500; ++k) {
    rig.setJointTorqueCommand(load_Nm + offset_Nm);
    rig.applyExternalForce("panel", f_World_N);
    rig.step();
  }
  const RigState& state = rig.state();
  EXPECT_LT((state.q_rad - q0).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(state.qdot_rad_s.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((state.tau_transmitted_Nm - load_Nm).cwiseAbs().maxCoeff(), 1e-6)
      << "sensor " << state.tau_transmitted_Nm.transpose() << "\nload   " << load_Nm.transpose();
  EXPECT_LT((state.tau_applied_Nm - (load_Nm + offset_Nm)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RigWorld, SensorSatisfiesTheLinkSideEquationOfMotionWhileMoving) {
  // tau_sensor = M(q) qdd + c(q, qdot) + g(q) - J^T f at every step, with damping, friction,
  // an external force and a varying command: the sensor sees the link side of the joint.
  RigWorldConfig config = baseConfig();
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, 0.5);
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 0.3);
  RigWorld rig(config);
  KdlDynamics kdl;
  const Eigen::Vector3d f_World_N(10.0, -4.0, 6.0);
  double worst_Nm = 0.0, largest_Nm = 0.0;
  for (int k = 0; k < 300; ++k) {
    const double t = rig.time_s();
    const Eigen::VectorXd q = rig.state().q_rad, qdot = rig.state().qdot_rad_s;
    Eigen::VectorXd tau = kdl.gravity(q);
    for (int j = 0; j < 7; ++j) tau[j] += 3.0 * std::sin(2.0 * M_PI * (1.0 + 0.3 * j) * t);
    rig.setJointTorqueCommand(tau);
    rig.applyExternalForce("panel", f_World_N);
    const RigState& state = rig.step();
    ASSERT_FALSE(anyContact(rig));
    const Eigen::VectorXd qdd = (state.qdot_rad_s - qdot) / rig.timeStep_s();
    const Eigen::VectorXd expected = kdl.mass(q) * qdd + kdl.coriolis(q, qdot) + kdl.gravity(q) -
                                     kdl.panelJacobian(q).topRows<3>().transpose() * f_World_N;
    worst_Nm = std::max(worst_Nm, (state.tau_transmitted_Nm - expected).cwiseAbs().maxCoeff());
    largest_Nm = std::max(largest_Nm, (state.tau_applied_Nm - state.tau_transmitted_Nm).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_Nm, 1e-6);
  // The sensor differs from the command by the friction and damping (this test is not vacuous).
  EXPECT_GT(largest_Nm, 0.3);
}

TEST(RigWorld, StaleCommandGivesZeroTorque) {
  RigWorldConfig config = baseConfig();
  config.command_timeout_s = 0.005;
  RigWorld rig(config);
  EXPECT_TRUE(rig.step().command_stale);  // no command yet: zero torque
  EXPECT_EQ(rig.state().tau_applied_Nm, Eigen::VectorXd::Zero(7));

  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(7, 1.0);
  ASSERT_EQ(rig.setJointTorqueCommand(tau), CommandResult::kAccepted);
  // Applied while its age (sim time of the step minus that of the command) <= 5 ms: 6 steps.
  for (int k = 0; k < 6; ++k) {
    const RigState& state = rig.step();
    EXPECT_FALSE(state.command_stale) << "step " << k;
    EXPECT_EQ(state.tau_applied_Nm, tau) << "step " << k;
  }
  const RigState& state = rig.step();
  EXPECT_TRUE(state.command_stale);
  EXPECT_EQ(state.tau_applied_Nm, Eigen::VectorXd::Zero(7));
}

TEST(RigWorld, CommandIsClampedToTheEffortLimits) {
  RigWorld rig(baseConfig());
  Eigen::VectorXd tau(7);
  tau << 500.0, -500.0, 50.0, -111.0, 0.0, 40.0, -1e6;
  ASSERT_EQ(rig.setJointTorqueCommand(tau), CommandResult::kAccepted);
  const RigState& state = rig.step();
  Eigen::VectorXd expected(7);
  expected << 176.0, -176.0, 50.0, -110.0, 0.0, 40.0, -40.0;
  EXPECT_EQ(state.tau_applied_Nm, expected);
  EXPECT_TRUE(state.command_clamped);
  rig.setJointTorqueCommand(Eigen::VectorXd::Zero(7));
  EXPECT_FALSE(rig.step().command_clamped);
}

TEST(RigWorld, WrongLengthOrNanCommandIsRejectedAndGivesZeroTorque) {
  RigWorld rig(baseConfig());
  const Eigen::VectorXd good = Eigen::VectorXd::Constant(7, 2.0);
  ASSERT_EQ(rig.setJointTorqueCommand(good), CommandResult::kAccepted);
  EXPECT_EQ(rig.step().tau_applied_Nm, good);

  EXPECT_EQ(rig.setJointTorqueCommand(Eigen::VectorXd::Constant(6, 2.0)), CommandResult::kWrongSize);
  EXPECT_EQ(rig.step().tau_applied_Nm, Eigen::VectorXd::Zero(7));

  ASSERT_EQ(rig.setJointTorqueCommand(good), CommandResult::kAccepted);
  Eigen::VectorXd bad = good;
  bad[3] = std::nan("");
  EXPECT_EQ(rig.setJointTorqueCommand(bad), CommandResult::kNotFinite);
  EXPECT_EQ(rig.step().tau_applied_Nm, Eigen::VectorXd::Zero(7));
  bad[3] = INFINITY;
  EXPECT_EQ(rig.setJointTorqueCommand(bad), CommandResult::kNotFinite);
}

TEST(RigWorld, PositionLimitsAreEnforced) {
  // Drive A4 hard toward its -120 deg limit while gravity compensation holds the rest.
  RigWorld rig(baseConfig());
  KdlDynamics kdl;
  const double lower = rig.skeleton()->getDof(3)->getPositionLowerLimit();
  double most_negative = 0.0;
  for (int k = 0; k < 1500; ++k) {
    Eigen::VectorXd tau = kdl.gravity(rig.state().q_rad);
    tau[3] -= 30.0;
    rig.setJointTorqueCommand(tau);
    most_negative = std::min(most_negative, rig.step().q_rad[3]);
  }
  EXPECT_NEAR(most_negative, lower, 2e-3);  // reached the stop, did not pass it (beyond DART's slop)
  EXPECT_GT(most_negative, lower - 2e-3);
  // At the stop, the sensor carries the stop's reaction: the link side is static, so the
  // reading is the gravity load, not the command (which is 30 N m beyond it).
  const Eigen::VectorXd q = rig.state().q_rad;
  EXPECT_LT(std::abs(rig.state().qdot_rad_s[3]), 1e-3);
  EXPECT_NEAR(rig.state().tau_transmitted_Nm[3], kdl.gravity(q)[3], 0.5);
}

TEST(RigWorld, LinkMassScaleAndRandomMassErrorChangeTheDynamics) {
  RigWorld nominal(baseConfig());
  RigWorldConfig config = baseConfig();
  config.link_mass_scale = {{"iiwa_link_4", 1.1}, {"board_link", 0.9}};
  RigWorld scaled(config);
  EXPECT_NEAR(scaled.skeleton()->getBodyNode("iiwa_link_4")->getMass(),
              1.1 * nominal.skeleton()->getBodyNode("iiwa_link_4")->getMass(), 1e-12);
  EXPECT_NEAR(scaled.skeleton()->getBodyNode("board_link")->getMass(),
              0.9 * nominal.skeleton()->getBodyNode("board_link")->getMass(), 1e-12);
  EXPECT_DOUBLE_EQ(scaled.skeleton()->getBodyNode("iiwa_link_3")->getMass(),
                   nominal.skeleton()->getBodyNode("iiwa_link_3")->getMass());

  config = baseConfig();
  config.random_link_mass_error = 0.1;
  config.seed = 7;
  RigWorld random_a(config), random_b(config);
  config.seed = 8;
  RigWorld random_c(config);
  int changed = 0;
  for (const char* link : {"iiwa_link_1", "iiwa_link_2", "iiwa_link_3", "iiwa_link_4", "iiwa_link_5",
                           "iiwa_link_6", "iiwa_link_7", "tool_link", "board_link"}) {
    const double m0 = nominal.skeleton()->getBodyNode(link)->getMass();
    const double ma = random_a.skeleton()->getBodyNode(link)->getMass();
    EXPECT_GE(ma, 0.9 * m0 - 1e-12) << link;
    EXPECT_LE(ma, 1.1 * m0 + 1e-12) << link;
    EXPECT_DOUBLE_EQ(ma, random_b.skeleton()->getBodyNode(link)->getMass()) << link << ": same seed";
    if (ma != random_c.skeleton()->getBodyNode(link)->getMass()) ++changed;
  }
  EXPECT_GE(changed, 8) << "another seed should draw other masses";
  // The gravity load of the scaled arm differs from the URDF's (what a controller's model says).
  random_a.setJointTorqueCommand(Eigen::VectorXd::Zero(7));
  nominal.setJointTorqueCommand(Eigen::VectorXd::Zero(7));
  EXPECT_GT((random_a.step().qdot_rad_s - nominal.step().qdot_rad_s).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(RigWorld, SensorNoiseBiasAndQuantisationReachTheReadings) {
  RigWorldConfig config = baseConfig();
  config.torque_sensor.bias_Nm = Eigen::VectorXd::Constant(7, 0.25);
  config.torque_sensor.resolution_Nm = 0.01;
  config.torque_sensor.noise_sigma_Nm = 0.05;
  RigWorld rig(config);
  KdlDynamics kdl;
  double sum = 0.0, sum_sq = 0.0;
  int n = 0;
  for (int k = 0; k < 400; ++k) {
    rig.setJointTorqueCommand(kdl.gravity(rig.state().q_rad));
    const RigState& state = rig.step();
    for (int j = 0; j < 7; ++j) {
      const double error = state.tau_measured_Nm[j] - state.tau_transmitted_Nm[j];
      EXPECT_NEAR(std::remainder(state.tau_measured_Nm[j], 0.01), 0.0, 1e-9);
      sum += error;
      sum_sq += error * error;
      ++n;
    }
  }
  const double mean = sum / n, sigma = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.25, 4.0 * 0.05 / std::sqrt(n) + 0.001);
  EXPECT_NEAR(sigma, std::sqrt(0.05 * 0.05 + 0.01 * 0.01 / 12.0), 0.1 * 0.05);
}

TEST(RigWorld, ResetPutsTheArmAtRestAndRejectsBadPositions) {
  RigWorld rig(baseConfig());
  for (int k = 0; k < 50; ++k) rig.step();
  ASSERT_GT(rig.state().qdot_rad_s.norm(), 0.01);
  rig.reset(homePose());
  EXPECT_EQ(rig.state().q_rad, homePose());
  EXPECT_EQ(rig.state().qdot_rad_s, Eigen::VectorXd::Zero(7));
  Eigen::VectorXd q = homePose();
  q[1] = 2.5;  // beyond A2's 120 deg
  try {
    rig.reset(q);
    FAIL() << "a position beyond the limits was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("iiwa_joint_2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(rig.reset(Eigen::VectorXd::Zero(6)), std::invalid_argument);
}

TEST(RigWorld, BadConfigListsEveryProblem) {
  RigWorldConfig config = baseConfig();
  config.time_step_s = 0.0;
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, -1.0);
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Zero(3);
  config.torque_sensor.noise_sigma_Nm = -0.1;
  config.link_mass_scale = {{"iiwa_link_2", 0.0}};
  try {
    RigWorld rig(config);
    FAIL() << "a bad config was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    for (const char* expected : {"time_step_s", "joint_damping_Nm_s_rad[0]", "joint_coulomb_friction_Nm has 3",
                                 "torque_sensor/noise_sigma_Nm", "link_mass_scale[iiwa_link_2]"}) {
      EXPECT_NE(message.find(expected), std::string::npos) << expected << " missing from:\n" << message;
    }
  }
  config = baseConfig();
  config.link_mass_scale = {{"no_such_link", 1.1}};
  EXPECT_THROW(RigWorld{config}, std::invalid_argument);
  config = baseConfig();
  config.urdf_path = "/nonexistent/rig.urdf";
  EXPECT_THROW(RigWorld{config}, std::runtime_error);
}

// From the field list (visitRigWorldFields): for every numeric field, each value outside its
// range (NaN, and past each finite bound; vectors and maps element-wise) is refused by
// validateRigWorldConfig and the constructor, the problem naming the field and its range.
TEST(RigWorld, EveryNumericFieldOutOfItsRangeIsRefusedByName) {
  struct Bad {
    std::string name, range;
    double value;
  };
  std::vector<Bad> cases;
  int numeric_fields = 0;
  const RigWorldConfig defaults;
  hwall::sim::visitRigWorldFields(defaults, [&](const hwall::sim::RigField& f, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, double> || std::is_same_v<T, Eigen::VectorXd> ||
                  std::is_same_v<T, std::map<std::string, double>>) {
      ++numeric_fields;
      const std::string range = hwall::sim::rangeText(f);
      cases.push_back({f.name, range, std::nan("")});
      if (std::isfinite(f.min)) cases.push_back({f.name, range, f.min_open ? f.min : f.min - 1.0});
      if (std::isfinite(f.max)) cases.push_back({f.name, range, f.max_open ? f.max : f.max + 1.0});
    }
  });
  EXPECT_GE(numeric_fields, 10);
  EXPECT_GE(cases.size(), 20u);
  ASSERT_TRUE(hwall::sim::validateRigWorldConfig(baseConfig()).empty());
  for (const Bad& bad : cases) {
    RigWorldConfig config = baseConfig();
    hwall::sim::visitRigWorldFields(config, [&](const hwall::sim::RigField& f, auto& field) {
      using T = std::decay_t<decltype(field)>;
      if (bad.name != f.name) return;
      if constexpr (std::is_same_v<T, double>) field = bad.value;
      else if constexpr (std::is_same_v<T, Eigen::VectorXd>) field = Eigen::VectorXd::Constant(7, bad.value);
      else if constexpr (std::is_same_v<T, std::map<std::string, double>>) field = {{"iiwa_link_4", bad.value}};
    });
    std::string problems;
    for (const std::string& p : hwall::sim::validateRigWorldConfig(config)) problems += p + "\n";
    EXPECT_NE(problems.find(bad.name), std::string::npos) << bad.name << " = " << bad.value << " gives: " << problems;
    EXPECT_NE(problems.find(bad.range), std::string::npos) << bad.name << ": no range in: " << problems;
    EXPECT_THROW(RigWorld{config}, std::invalid_argument) << bad.name << " = " << bad.value;
  }
}

TEST(RigWorld, RoomHasAFloorAtZeroAndFourWallsAndIsOptional) {
  RigWorld rig(baseConfig());
  ASSERT_NE(rig.room(), nullptr);
  const dart::dynamics::BodyNode* room = rig.room()->getBodyNode(0);
  ASSERT_EQ(room->getNumShapeNodes(), 5u);
  const dart::dynamics::ShapeNode* floor = room->getShapeNode(0);
  const auto& box = static_cast<const dart::dynamics::BoxShape&>(*floor->getShape());
  EXPECT_NEAR(floor->getWorldTransform().translation().z() + 0.5 * box.getSize().z(), 0.0, 1e-12);
  EXPECT_FALSE(rig.room()->isMobile());
  // The cart stands on the floor without a contact (filtered), so the arm at rest has none.
  rig.setJointTorqueCommand(rig.skeleton()->getGravityForces());
  rig.step();
  EXPECT_FALSE(anyContact(rig));

  RigWorldConfig config = baseConfig();
  config.room.enabled = false;
  EXPECT_EQ(RigWorld(config).room(), nullptr);
  config.room.enabled = true;
  config.room.x_min_m = 0.2;
  EXPECT_THROW(RigWorld{config}, std::invalid_argument);
}

TEST(RigTruth, UserTruthInTheBaseAndPanelFrames) {
  RigWorld rig(baseConfig());
  hwall::sim::UserTruth user;
  user.X_WorldHead.translation() = Eigen::Vector3d(2.0, 0.1, 1.6);
  user.X_WorldPalm.translation() = Eigen::Vector3d(1.0, 0.0, 1.2);
  const Eigen::Isometry3d X_WorldPanel = rig.skeleton()->getBodyNode("panel")->getWorldTransform();
  const Eigen::Vector3d base_z_m(0.0, 0.0, rig.skeleton()->getBodyNode("iiwa_link_0")->getWorldTransform().translation().z());
  ASSERT_NEAR(base_z_m.z(), 0.84, 1e-9);

  hwall::sim::RigTruth truth = hwall::sim::rigTruth(rig, user);
  EXPECT_FALSE(truth.in_contact);
  EXPECT_EQ(truth.f_Panel_N, Eigen::Vector3d::Zero());
  EXPECT_LT((truth.X_BaseHead.translation() - (user.X_WorldHead.translation() - base_z_m)).norm(), 1e-12);
  EXPECT_LT((truth.X_BasePalm.translation() - (user.X_WorldPalm.translation() - base_z_m)).norm(), 1e-12);

  // 10 N into the board (along -panel z) at 0.1 m along panel x, plus a pure moment of
  // 0.5 N m about panel z: about the panel origin that is (0, 1, 0.5) N m in panel axes.
  user.in_contact = true;
  const Eigen::Matrix3d R = X_WorldPanel.linear();
  user.f_World_onBoard = R * Eigen::Vector3d(0.0, 0.0, -10.0);
  user.p_World_contact = X_WorldPanel * Eigen::Vector3d(0.1, 0.0, 0.0);
  user.tau_World_onBoard = R * Eigen::Vector3d(0.0, 0.0, 0.5);
  truth = hwall::sim::rigTruth(rig, user);
  EXPECT_TRUE(truth.in_contact);
  EXPECT_LT((truth.f_Panel_N - Eigen::Vector3d(0.0, 0.0, -10.0)).norm(), 1e-12);
  EXPECT_LT((truth.tau_Panel_Nm - Eigen::Vector3d(0.0, 1.0, 0.5)).norm(), 1e-12);
}

TEST(RigWorldWithUser, APalmPushingTheBoardReadsOnTheSensorsAsJacobianTransposeOfTheContactWrench) {
  // The arm is held rigid at the home pose by stiction beyond its loads; the simulated user
  // reaches for the panel and pushes it with a scripted 15 N. The sensors (behind the
  // friction) must read the gravity load minus J^T of the true contact wrench, which DART's
  // contact solver produced: the end-to-end path from a touch to the torque sensors.
  RigWorldConfig config = baseConfig();
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 300.0);
  RigWorld rig(config);
  const Eigen::Isometry3d X_WorldPanel = rig.skeleton()->getBodyNode("panel")->getWorldTransform();
  const Eigen::Vector3d p_panel = X_WorldPanel.translation();
  ASSERT_GT(X_WorldPanel.linear().col(2).x(), 0.999) << "the panel faces +x at the home pose";
  std::ostringstream yaml;
  yaml << "name: push_panel\n"
       << "start: {x_m: " << p_panel.x() + 0.55 << ", y_m: " << p_panel.y() << ", yaw_deg: 180}\n"
       << "actions:\n"
       << "  - stand: {duration_s: 0.2}\n"
       << "  - reach: {to: [" << p_panel.x() + 0.03 << ", " << p_panel.y() + 0.05 << ", " << p_panel.z() + 0.04
       << "], palm_normal: [-1, 0, 0], duration_s: 0.6}\n"
       << "  - push: {force_N: [[0.0, 0.0], [0.3, 15.0], [1.0, 15.0]], max_travel_m: 0.10}\n"
       << "  - hold: {duration_s: 0.3}\n";
  hwall::sim::SimulatedUser user(hwall::sim::parseScenarioString(yaml.str(), "push_panel"));
  user.addTo(*rig.world());
  KdlDynamics kdl;
  const Eigen::VectorXd q0 = homePose();
  const Eigen::VectorXd g = kdl.gravity(q0);
  const Eigen::MatrixXd J = kdl.panelJacobian(q0);
  int compared = 0;
  double worst_Nm = 0.0, largest_JTf_Nm = 0.0;
  while (rig.time_s() < 2.0) {
    user.preStep(rig.time_s());
    const RigState& state = rig.step();
    user.postStep(*rig.world());
    const hwall::sim::UserTruth& truth = user.truth();
    if (state.time_s < 1.3) continue;  // reach and force ramp; steady 15 N from 1.1 s
    ASSERT_TRUE(truth.in_contact) << "t = " << state.time_s;
    ASSERT_LT((truth.f_World_onPalm_all + truth.f_World_onBoard).norm(), 1e-6 * truth.f_World_onBoard.norm())
        << "the palm must touch only the board";
    EXPECT_NEAR(-truth.f_World_onBoard.x(), 15.0, 1.5) << "t = " << state.time_s;
    const Eigen::Vector3d moment_at_panel =
        truth.tau_World_onBoard + (truth.p_World_contact - p_panel).cross(truth.f_World_onBoard);
    const Eigen::VectorXd JTf =
        J.topRows<3>().transpose() * truth.f_World_onBoard + J.bottomRows<3>().transpose() * moment_at_panel;
    worst_Nm = std::max(worst_Nm, (state.tau_transmitted_Nm - (g - JTf)).cwiseAbs().maxCoeff());
    largest_JTf_Nm = std::max(largest_JTf_Nm, JTf.cwiseAbs().maxCoeff());
    EXPECT_LT((state.q_rad - q0).cwiseAbs().maxCoeff(), 1e-9);
    ++compared;
  }
  ASSERT_GT(compared, 500);
  EXPECT_GT(largest_JTf_Nm, 2.0);  // 15 N at the home pose: about 2.8 N m on the most loaded joint
  EXPECT_LT(worst_Nm, 1e-3 * largest_JTf_Nm) << "worst " << worst_Nm << " N m";
}

}  // namespace
