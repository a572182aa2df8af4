// The realism parts of hwall::sim::RigWorld (docs/simulator.md, "Realism"), each on its own
// and together as launch_ros1/config/sim.yaml switches them on: the brakes (the ideal rig
// falls without commands: the start-up fall of issue 11; the realistic rig holds until the
// first valid command), series-elastic joints (the sensor reads the spring, the robot
// reports the motor side, the motor and the link share each step's spring torque: no
// numerical damping, the motor rings at sqrt(K/B), the fastest mode is stable), the FRI-like
// command link (delay 1 to 2 ms, loss, hold, then stop), the torque rate limit and
// the KUKA safety monitoring (joint torque, Cartesian speed; STOP 0 and STOP 1; the stop
// stays until released).
#include <gtest/gtest.h>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <cmath>
#include <random>
#include <set>
#include <utility>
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

TEST(RigElasticJoints, TheMotorRingsAtItsPredictedFrequencyWithoutLosingAmplitude) {
  // One motor on its spring, the link held at 0: B theta'' = -K theta, the spring torque of
  // each step shared as the rig shares it. The period matches 2 pi sqrt(B / K) at a fine
  // step; at the rig's 1 ms step (omega dt = 0.18) the swing keeps its amplitude (symplectic
  // Euler: bounded within a factor 1 / sqrt(1 - (omega dt / 2)^2), no decay). The former
  // motor step, implicit in its spring, lost about 8 % per period here.
  const double K = 10000.0, B = 0.325;
  const double f_Hz = hwall::sim::lockedLinkMotorFrequency_Hz(K, B);
  EXPECT_NEAR(f_Hz, std::sqrt(K / B) / (2 * M_PI), 1e-12);
  for (const double dt : {1e-5, 1e-3}) {
    double theta = 0.01, v = 0.0, t = 0.0, first_crossing = -1.0, last_crossing = -1.0, peak = 0.0, late_peak = 0.0;
    int crossings = 0;
    for (int k = 0; k < 200000 && t < 0.5; ++k) {
      const double tau_s = hwall::sim::springTorque_Nm(K, 0.0, theta, v, 0.0, 0.0);
      v = hwall::sim::motorVelocityAfterStep(hwall::sim::MotorStep{v, tau_s, 0.0, B, 0.0, 0.0, dt});
      const double next = theta + dt * v;
      if (theta > 0.0 && next <= 0.0) {
        ++crossings;
        if (first_crossing < 0.0) first_crossing = t; else last_crossing = t;
      }
      theta = next;
      t += dt;
      peak = std::max(peak, std::abs(theta));
      if (t > 0.4) late_peak = std::max(late_peak, std::abs(theta));
    }
    const double omega_dt = std::sqrt(K / B) * dt;
    EXPECT_LE(peak, 0.01 / std::sqrt(1.0 - omega_dt * omega_dt / 4.0) + 1e-9) << "dt = " << dt;
    EXPECT_GE(late_peak, 0.0099) << "dt = " << dt << ": no numerical damping after 14 periods";
    ASSERT_GE(crossings, 3);
    if (dt < 1e-4) {
      EXPECT_NEAR((last_crossing - first_crossing) / (crossings - 1), 1.0 / f_Hz, 0.01 / f_Hz);
    }
  }
}

// The realistic rig's joints with no physical damping (no damper, no friction), in zero
// gravity, the command link and the safety off: the arm's energy, the links' kinetic energy
// plus the motors' (apparent inertia) plus the springs', changes only by the commands' work.
struct FreeElasticArm {
  RigWorldConfig config;
  explicit FreeElasticArm(double damper_scale) {
    config = quietIdeal();
    config.elastic_joints = realistic().elastic_joints;
    config.elastic_joints.damping_Nm_s_rad *= damper_scale;
    config.joint_damping_Nm_s_rad = Eigen::VectorXd::Zero(7);
    config.joint_coulomb_friction_Nm = Eigen::VectorXd::Zero(7);
    config.gravity_World_m_s2.setZero();
  }
  static double energy_J(RigWorld& rig) {
    const hwall::sim::ElasticJointsConfig& e = rig.config().elastic_joints;
    const RigState& s = rig.state();
    double E = rig.skeleton()->computeKineticEnergy();
    for (int j = 0; j < 7; ++j) {
      const double B = e.motor_inertia_kg_m2[j] / (1.0 + e.torque_feedback_gain);
      const double deflection = s.theta_motor_rad[j] - s.q_link_rad[j];
      E += 0.5 * B * s.thetadot_motor_rad_s[j] * s.thetadot_motor_rad_s[j] +
           0.5 * e.stiffness_Nm_rad[j] * deflection * deflection;
    }
    return E;
  }
  // A torque doublet (+tau for 15 ms, -tau for 15 ms: no net impulse, the arm stays near its
  // pose) rings the motors against the links; then zero torque. The mean energy over
  // [t0, t0 + 0.2 s], for t0 = 0.05 s and 1.8 s after the doublet.
  static std::pair<double, double> ringDown(const RigWorldConfig& c) {
    RigWorld rig(c);
    Eigen::VectorXd tau(7);
    tau << 6.0, -6.0, 3.0, -3.0, 1.5, -0.6, 0.6;
    double early = 0.0, late = 0.0;
    int n_early = 0, n_late = 0;
    for (int k = 0; k < 2100; ++k) {
      rig.setJointTorqueCommand(k < 15 ? tau : k < 30 ? Eigen::VectorXd(-tau) : Eigen::VectorXd::Zero(7));
      rig.step();
      const double t = (k - 29) * c.time_step_s;
      if (t >= 0.05 && t < 0.25) { early += energy_J(rig); ++n_early; }
      if (t >= 1.8 && t < 2.0) { late += energy_J(rig); ++n_late; }
    }
    return {early / n_early, late / n_late};
  }
};

TEST(RigElasticJoints, AFreeOscillationWithoutDampingKeepsItsEnergy) {
  // The motor and the link share each step's spring torque (action and reaction), so no
  // energy leaks between them. The former scheme (each side implicit in the spring on its
  // own) damped every motor by K dt, 2 to 10 N m s/rad: this swing lost nearly all of its
  // energy within the 2 s.
  const FreeElasticArm arm(0.0);
  const auto [early_J, late_J] = FreeElasticArm::ringDown(arm.config);
  ASSERT_GT(early_J, 1e-4) << "the doublet rings the joints";
  EXPECT_NEAR(late_J / early_J, 1.0, 0.02) << "energy " << early_J << " J, 1.75 s later " << late_J << " J";
  RecordProperty("energy_kept_ratio", std::to_string(late_J / early_J));
}

TEST(RigElasticJoints, TheConfiguredDampersAreWhatTakesTheEnergy) {
  // With the configured dampers (about 10 % of critical) the same swing decays: the dampers
  // are what takes the energy, and at a tenth of them the decay is much slower (the energy
  // loss scales with D, not with the step).
  const FreeElasticArm full(1.0), tenth(0.1);
  const auto [early_full, late_full] = FreeElasticArm::ringDown(full.config);
  const auto [early_tenth, late_tenth] = FreeElasticArm::ringDown(tenth.config);
  EXPECT_LT(late_full / early_full, 0.05);
  EXPECT_GT(late_tenth / early_tenth, 3.0 * late_full / early_full);
  RecordProperty("energy_kept_ratio_dampers", std::to_string(late_full / early_full));
  RecordProperty("energy_kept_ratio_tenth_dampers", std::to_string(late_tenth / early_tenth));
}

TEST(RigElasticJoints, TheFastestModeStaysWellInsideTheStepsStabilityLimit) {
  // The realistic rig at q0 and at poses across the joint ranges: the fastest motor-spring-link
  // mode (the links' own mass matrix at the pose) has omega dt < 1 at the 1 ms step, half the
  // explicit spring's limit of 2.
  const RigWorldConfig c = realistic();
  RigWorld rig(c);
  double worst = rig.fastestElasticMode_rad_s() * c.time_step_s;
  EXPECT_GT(worst, 0.1);
  std::mt19937 rng(7);
  Eigen::VectorXd q(7);
  for (int sample = 0; sample < 40; ++sample) {
    for (int j = 0; j < 7; ++j) {
      const auto* dof = rig.skeleton()->getDof(rig.armDofIndices()[j]);
      std::uniform_real_distribution<double> u(0.9 * dof->getPositionLowerLimit(), 0.9 * dof->getPositionUpperLimit());
      q[j] = u(rng);
    }
    rig.reset(q);
    worst = std::max(worst, rig.fastestElasticMode_rad_s() * c.time_step_s);
  }
  EXPECT_LT(worst, 1.0) << "the fastest mode's omega dt over the poses";
  RecordProperty("fastest_elastic_mode_omega_dt", std::to_string(worst));
}

TEST(RigElasticJoints, ARigTooStiffForItsStepIsRefusedWithTheFix) {
  RigWorldConfig c = realistic();
  c.elastic_joints.stiffness_Nm_rad *= 100.0;
  try {
    RigWorld rig(c);
    FAIL() << "a spring 100 times stiffer is past the step's limit";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("elastic_joints/stiffness_Nm_rad"), std::string::npos) << e.what();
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
      if (k >= 2) {
        EXPECT_TRUE(s.command_held) << "step " << k;
      }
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
