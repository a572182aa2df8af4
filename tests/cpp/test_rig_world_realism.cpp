// The realism parts of hwall::sim::RigWorld (docs/simulator.md, "Realism"), each on its own
// and together as launch_ros1/config/sim.yaml switches them on: the brakes (the ideal rig
// falls without commands: the start-up fall of issue 11; the realistic rig holds until the
// first valid command), series-elastic joints (the sensor reads the spring, the robot
// reports the motor side, the motor's implicit step is stable and rings at sqrt(K/B)), the
// FRI-like command link (delay 1 to 2 ms, loss, hold, then stop), the torque rate limit and
// the KUKA safety monitoring (joint torque, Cartesian speed; STOP 0 and STOP 1; the stop
// stays until released).
#include <gtest/gtest.h>

#include <dart/dynamics/BodyNode.hpp>

#include <cmath>
#include <set>
#include <string>

#include "hwall/sim/joint_elasticity.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

using hwall::sim::BrakeReason;
using hwall::sim::RigState;
using hwall::sim::RigWorld;
using hwall::sim::RigWorldConfig;
using hwall::sim::SafetyStopReason;

const std::string kUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";

RigWorldConfig fromFile(const std::string& name) {
  RigWorldConfig base;
  base.urdf_path = kUrdf;
  return hwall::sim::loadRigWorldConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/" + name, base);
}
RigWorldConfig realistic() { return fromFile("sim.yaml"); }
RigWorldConfig ideal() { return fromFile("sim_ideal.yaml"); }

// The ideal rig with only some parts on (noise off, so that readings compare exactly).
RigWorldConfig quietIdeal() {
  RigWorldConfig c = ideal();
  c.torque_sensor.noise_sigma_Nm = 0.0;
  c.torque_sensor.resolution_Nm = 0.0;
  return c;
}

Eigen::VectorXd gravityTorques(RigWorld& rig) {
  Eigen::VectorXd g(7);
  const Eigen::VectorXd& all = rig.skeleton()->getGravityForces();
  for (int j = 0; j < 7; ++j) g[j] = all[static_cast<Eigen::Index>(rig.armDofIndices()[j])];
  return g;
}

double maxDeviation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) { return (a - b).cwiseAbs().maxCoeff(); }

// --- Brakes -------------------------------------------------------------------------------

TEST(RigBrakes, TheIdealRigFallsBeforeTheFirstCommand) {
  // Issue 11: with no brakes, the arm falls between start-up and the first command.
  RigWorld rig(ideal());
  const Eigen::VectorXd q0 = rig.state().q_rad;
  for (int k = 0; k < 300; ++k) rig.step();
  EXPECT_GT(maxDeviation(rig.state().q_rad, q0), 0.02) << "0.3 s without a command";
  EXPECT_FALSE(rig.state().brakes_engaged);
}

TEST(RigBrakes, TheRealisticRigHoldsOnItsBrakesUntilTheFirstValidCommand) {
  RigWorld rig(realistic());
  const Eigen::VectorXd q0 = rig.state().q_link_rad;
  EXPECT_TRUE(rig.state().brakes_engaged);
  EXPECT_EQ(rig.state().brake_reason, BrakeReason::kStartUp);
  for (int k = 0; k < 400; ++k) rig.step();
  EXPECT_TRUE(rig.state().brakes_engaged);
  EXPECT_LT(maxDeviation(rig.state().q_link_rad, q0), 1e-4) << "held on the brakes for 0.4 s";
  // The springs carry the arm's weight: the sensors read the gravity torques.
  const Eigen::VectorXd g = gravityTorques(rig);
  EXPECT_LT(maxDeviation(rig.state().tau_transmitted_Nm, g), 0.05);

  // A malformed command does not release them.
  Eigen::VectorXd bad = g;
  bad[2] = std::nan("");
  rig.setJointTorqueCommand(bad);
  for (int k = 0; k < 5; ++k) rig.step();
  EXPECT_TRUE(rig.state().brakes_engaged);

  // The first valid command does (once it has come through the link), and a command that
  // holds the weight keeps the arm where the brakes held it.
  int released_at = -1;
  for (int k = 0; k < 200; ++k) {
    rig.setJointTorqueCommand(gravityTorques(rig));
    rig.step();
    if (released_at < 0 && !rig.state().brakes_engaged) released_at = k;
  }
  EXPECT_GE(released_at, 0);
  EXPECT_LE(released_at, 3) << "released within the link's delay";
  EXPECT_LT(maxDeviation(rig.state().q_link_rad, q0), 2e-3);
}

TEST(RigBrakes, AStaleCommandEngagesThemAndResetReEngagesThem) {
  RigWorldConfig c = quietIdeal();
  c.brakes = true;
  RigWorld rig(c);
  for (int k = 0; k < 50; ++k) {
    rig.setJointTorqueCommand(gravityTorques(rig));
    rig.step();
  }
  EXPECT_FALSE(rig.state().brakes_engaged);
  const int timeout_steps = static_cast<int>(std::round(c.command_timeout_s / c.time_step_s));
  for (int k = 0; k <= timeout_steps + 1; ++k) rig.step();
  EXPECT_TRUE(rig.state().brakes_engaged);
  EXPECT_EQ(rig.state().brake_reason, BrakeReason::kCommandStale);
  const Eigen::VectorXd held = rig.state().q_rad;
  for (int k = 0; k < 300; ++k) rig.step();
  EXPECT_LT(maxDeviation(rig.state().q_rad, held), 5e-4);
  rig.setJointTorqueCommand(gravityTorques(rig));
  rig.step();
  EXPECT_FALSE(rig.state().brakes_engaged);
  rig.reset(c.q0_rad);
  EXPECT_TRUE(rig.state().brakes_engaged);
  EXPECT_EQ(rig.state().brake_reason, BrakeReason::kStartUp);
}

// --- Series-elastic joints ------------------------------------------------------------------

TEST(RigElasticJoints, TheMotorRingsAtItsPredictedFrequencyAndTheImplicitStepIsStable) {
  // One motor on its spring, the link held at 0: B theta'' = -K theta. The implicit step's
  // period matches 2 pi sqrt(B / K) at a fine step, and stays bounded at a step far beyond
  // the explicit limit (omega dt = 5).
  const double K = 10000.0, B = 0.325;
  const double f_Hz = hwall::sim::lockedLinkMotorFrequency_Hz(K, B);
  EXPECT_NEAR(f_Hz, std::sqrt(K / B) / (2 * M_PI), 1e-12);
  for (const double dt : {1e-5, 5.0 / std::sqrt(K / B)}) {
    double theta = 0.01, v = 0.0, t = 0.0, first_crossing = -1.0, last_crossing = -1.0, peak = 0.0;
    int crossings = 0;
    for (int k = 0; k < 200000 && t < 0.5; ++k) {
      hwall::sim::MotorStep m{theta, v, 0.0, 0.0, 0.0, B, K, 0.0, 0.0, 0.0, dt};
      v = hwall::sim::motorVelocityAfterStep(m);
      const double next = theta + dt * v;
      if (theta > 0.0 && next <= 0.0) {
        ++crossings;
        if (first_crossing < 0.0) first_crossing = t; else last_crossing = t;
      }
      theta = next;
      t += dt;
      peak = std::max(peak, std::abs(theta));
    }
    EXPECT_LE(peak, 0.01 + 1e-12) << "dt = " << dt << ": the implicit step never adds energy";
    if (dt < 1e-4) {
      ASSERT_GE(crossings, 3);
      EXPECT_NEAR((last_crossing - first_crossing) / (crossings - 1), 1.0 / f_Hz, 0.01 / f_Hz);
    }
  }
}

TEST(RigElasticJoints, TheSensorReadsTheSpringAndTheRobotReportsTheMotorSide) {
  RigWorldConfig c = quietIdeal();
  const RigWorldConfig r = realistic();
  c.elastic_joints = r.elastic_joints;
  RigWorld rig(c);
  // Hold the arm with its gravity torques (from the link side, what a controller computes)
  // for 1.5 s: it settles on its springs, each deflected by g / K.
  for (int k = 0; k < 1500; ++k) {
    rig.setJointTorqueCommand(gravityTorques(rig));
    rig.step();
  }
  const RigState& s = rig.state();
  EXPECT_LT(s.qdot_link_rad_s.cwiseAbs().maxCoeff(), 1e-3);
  const Eigen::VectorXd g = gravityTorques(rig);
  const Eigen::VectorXd& K = c.elastic_joints.stiffness_Nm_rad;
  const Eigen::VectorXd& D = c.elastic_joints.damping_Nm_s_rad;
  for (int j = 0; j < 7; ++j) {
    const double spring = K[j] * (s.theta_motor_rad[j] - s.q_link_rad[j]) +
                          D[j] * (s.thetadot_motor_rad_s[j] - s.qdot_link_rad_s[j]);
    EXPECT_NEAR(s.tau_measured_Nm[j], spring, 0.02 + 0.01 * std::abs(spring)) << "joint " << j;
    EXPECT_NEAR(s.tau_measured_Nm[j], g[j], 0.35) << "joint " << j << " (within the friction)";
  }
  EXPECT_GT(std::abs(s.theta_motor_rad[1] - s.q_link_rad[1]), 1e-3) << "joint 2 carries the arm";
  EXPECT_EQ(s.q_rad, s.theta_motor_rad) << "reported_position: motor";
  c.elastic_joints.reported_position = "link";
  RigWorld link_side(c);
  link_side.step();
  EXPECT_EQ(link_side.state().q_rad, link_side.state().q_link_rad);
}

TEST(RigElasticJoints, StaysBoundedUnderAShakingCommand) {
  RigWorldConfig c = realistic();
  c.safety.enabled = false;  // the shaking must not be stopped, it must stay bounded
  RigWorld rig(c);
  double fastest = 0.0;
  for (int k = 0; k < 2000; ++k) {
    Eigen::VectorXd tau = gravityTorques(rig);
    for (int j = 0; j < 7; ++j) tau[j] += (j < 5 ? 8.0 : 2.0) * std::sin(2 * M_PI * 7.0 * rig.time_s() + j);
    rig.setJointTorqueCommand(tau);
    const RigState& s = rig.step();
    ASSERT_TRUE(s.q_link_rad.allFinite() && s.theta_motor_rad.allFinite());
    fastest = std::max(fastest, s.qdot_link_rad_s.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(fastest, 2.0);
}

// --- The command link -----------------------------------------------------------------------

TEST(RigCommandLink, CommandsArriveAfterOneOrTwoStepsAndSomeAreLost) {
  RigWorldConfig c = quietIdeal();
  c.command_link.enabled = true;
  c.command_link.loss_probability = 0.2;
  c.command_timeout_s = 0.05;
  RigWorld rig(c);
  std::set<long> ages_us;
  for (int k = 0; k < 1000; ++k) {
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(7);
    tau[0] = 0.001 * k;  // each command tells which one it is
    rig.setJointTorqueCommand(tau);
    const RigState& s = rig.step();
    if (k > 10 && !s.command_held) ages_us.insert(std::lround(s.command_age_s * 1e6));
  }
  const RigState& s = rig.state();
  EXPECT_EQ(ages_us, (std::set<long>{1000, 2000})) << "delay 1 to 2 ms, read at the 1 ms steps";
  EXPECT_EQ(s.commands_sent, 1000u);
  EXPECT_NEAR(static_cast<double>(s.commands_lost) / 1000.0, 0.2, 0.04);
  EXPECT_GT(s.held_steps, 0u) << "a lost packet: the robot holds the last command";
  EXPECT_GT(s.commands_superseded, 0u) << "jitter: some packets overtaken by newer ones";
  EXPECT_LE(s.commands_delivered + s.commands_lost + s.commands_superseded, s.commands_sent);
}

TEST(RigCommandLink, TheRobotHoldsTheLastCommandThenStops) {
  RigWorldConfig c = realistic();
  c.safety.enabled = false;
  RigWorld rig(c);
  for (int k = 0; k < 100; ++k) {
    rig.setJointTorqueCommand(gravityTorques(rig));
    rig.step();
  }
  ASSERT_FALSE(rig.state().brakes_engaged);
  const Eigen::VectorXd last = rig.state().tau_applied_Nm;
  // The controller stops sending: held for command_timeout_s, then the brakes.
  int braked_at = -1;
  for (int k = 0; k < 20; ++k) {
    const RigState& s = rig.step();
    if (!s.brakes_engaged) {
      // The packets still in flight (sent 1 to 2 ms before) arrive; then nothing new.
      if (k >= 2) EXPECT_TRUE(s.command_held) << "step " << k;
      EXPECT_LT(maxDeviation(s.tau_applied_Nm, last), 1e-3);
    } else if (braked_at < 0) {
      braked_at = k;
      EXPECT_EQ(s.brake_reason, BrakeReason::kCommandStale);
    }
  }
  // The last command was sent 1 to 2 ms before the stop; held until it is older than 5 ms.
  EXPECT_GE(braked_at, 2);
  EXPECT_LE(braked_at, 5);
}

// --- Torque rate limit ------------------------------------------------------------------------

TEST(RigTorqueRateLimit, TheAppliedTorqueRampsAtTheLimit) {
  RigWorldConfig c = quietIdeal();
  c.torque_rate_limit_Nm_s = Eigen::VectorXd::Constant(7, 10000.0);  // 10 N m per 1 ms step
  RigWorld rig(c);
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(7);
  tau[0] = 55.0;
  for (int k = 1; k <= 7; ++k) {
    rig.setJointTorqueCommand(tau);
    const RigState& s = rig.step();
    EXPECT_NEAR(s.tau_applied_Nm[0], std::min(10.0 * k, 55.0), 1e-9) << "step " << k;
    EXPECT_EQ(s.command_rate_limited, k <= 5);
  }
}

// --- KUKA safety monitoring -------------------------------------------------------------------

TEST(RigSafety, JointTorqueMonitoringStopsTheArmUntilReleased) {
  RigWorldConfig c = quietIdeal();
  c.safety.enabled = true;
  c.safety.joint_torque_limit_Nm = Eigen::VectorXd::Constant(7, 200.0);
  c.safety.joint_torque_limit_Nm[0] = 20.0;
  c.safety.stop_category = 1;
  RigWorld rig(c);
  Eigen::VectorXd tau = gravityTorques(rig);
  tau[0] = 25.0;  // joint 1 beyond its monitoring limit
  int stopped_at = -1;
  for (int k = 0; k < 20 && stopped_at < 0; ++k) {
    rig.setJointTorqueCommand(tau);
    if (rig.step().safety_stop) stopped_at = k;
  }
  ASSERT_GE(stopped_at, 0);
  EXPECT_EQ(rig.state().safety_violation.reason, SafetyStopReason::kJointTorque);
  EXPECT_EQ(rig.state().safety_violation.joint, 0);
  EXPECT_TRUE(rig.state().safety_stopping) << "STOP 1: the drives brake first";
  EXPECT_FALSE(rig.releaseSafetyStop()) << "not while the STOP 1 ramp runs";
  for (int k = 0; k < 600; ++k) {
    rig.setJointTorqueCommand(tau);  // ignored during the stop
    rig.step();
  }
  EXPECT_FALSE(rig.state().safety_stopping);
  EXPECT_TRUE(rig.state().brakes_engaged);
  EXPECT_EQ(rig.state().brake_reason, BrakeReason::kSafetyStop);
  const Eigen::VectorXd held = rig.state().q_rad;
  for (int k = 0; k < 200; ++k) {
    rig.setJointTorqueCommand(tau);
    rig.step();
  }
  EXPECT_TRUE(rig.state().safety_stop) << "the stop stays until released";
  EXPECT_LT(maxDeviation(rig.state().q_rad, held), 5e-4);
  EXPECT_TRUE(rig.releaseSafetyStop());
  EXPECT_TRUE(rig.state().brakes_engaged) << "released: the brakes wait for a new command";
  rig.step();
  EXPECT_TRUE(rig.state().brakes_engaged);
  rig.setJointTorqueCommand(gravityTorques(rig));
  rig.step();
  EXPECT_FALSE(rig.state().brakes_engaged);
  EXPECT_FALSE(rig.state().safety_stop);
}

TEST(RigSafety, CartesianSpeedMonitoringStopsAFastArmOnItsBrakes) {
  RigWorldConfig c = quietIdeal();
  c.safety.enabled = true;
  c.safety.cartesian_speed_limit_mps = 1.5;
  c.safety.stop_category = 0;
  RigWorld rig(c);
  Eigen::VectorXd tau = gravityTorques(rig);
  tau[0] = 150.0;  // swing joint 1 hard
  double fastest_panel = 0.0;
  int stopped_at = -1;
  for (int k = 0; k < 1000 && stopped_at < 0; ++k) {
    rig.setJointTorqueCommand(tau);
    if (rig.step().safety_stop) stopped_at = k;
    fastest_panel = std::max(fastest_panel, rig.skeleton()->getBodyNode("panel")->getLinearVelocity().norm());
  }
  ASSERT_GE(stopped_at, 0);
  EXPECT_EQ(rig.state().safety_violation.reason, SafetyStopReason::kCartesianSpeed);
  EXPECT_GT(rig.state().safety_violation.value, 1.5);
  EXPECT_TRUE(rig.state().brakes_engaged) << "STOP 0: the brakes at once";
  for (int k = 0; k < 100; ++k) rig.step();
  EXPECT_LT(rig.skeleton()->getBodyNode("panel")->getLinearVelocity().norm(), 0.01);
}

TEST(RigRealism, TheRealisticRigSwitchesEveryPartOnAndTheIdealNone) {
  const RigWorldConfig r = realistic(), i = ideal();
  EXPECT_TRUE(r.elastic_joints.enabled && r.command_link.enabled && r.safety.enabled && r.brakes);
  EXPECT_EQ(r.torque_rate_limit_Nm_s.size(), 7);
  EXPECT_EQ(r.elastic_joints.reported_position, "motor");
  EXPECT_FALSE(i.elastic_joints.enabled || i.command_link.enabled || i.safety.enabled || i.brakes);
  EXPECT_EQ(i.torque_rate_limit_Nm_s.size(), 0);
  // The same robot otherwise.
  EXPECT_EQ(r.joint_damping_Nm_s_rad, i.joint_damping_Nm_s_rad);
  EXPECT_EQ(r.joint_coulomb_friction_Nm, i.joint_coulomb_friction_Nm);
  EXPECT_EQ(r.torque_sensor.noise_sigma_Nm, i.torque_sensor.noise_sigma_Nm);
  EXPECT_EQ(r.q0_rad, i.q0_rad);
  EXPECT_TRUE(hwall::sim::validateRigWorldConfig(r).empty());
}

}  // namespace

namespace {
TEST(RigRealism, TheIdealFileReadOverTheRealisticOneIsTheIdealRig) {
  // A benchmark's `--rig sim_ideal.yaml` reads it over sim.yaml: every realism part goes off.
  RigWorldConfig base;
  base.urdf_path = kUrdf;
  const std::string dir = std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/";
  const RigWorldConfig over =
      hwall::sim::loadRigWorldConfigFile(dir + "sim_ideal.yaml", hwall::sim::loadRigWorldConfigFile(dir + "sim.yaml", base));
  EXPECT_FALSE(over.elastic_joints.enabled || over.command_link.enabled || over.safety.enabled || over.brakes);
  EXPECT_EQ(over.torque_rate_limit_Nm_s.size(), 0);
  EXPECT_EQ(over.command_timeout_s, ideal().command_timeout_s);
}
}  // namespace
