// The controller on elastic joints and a delayed command path (issue 11): the stages that
// make it work (linkState, lawPose, boundDelayedDamping) on their own, and the closed loop on
// the realistic rig (launch_ros1/config/sim.yaml) with the demo's controller.yaml, where the
// rigid-arm law of before SAFE_STOPped within a second of starting (the estimated force
// swung +-500 N while IDLE) and never placed the board (co-location 271 mm).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "hwall/control/controller_stages.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/testing/count_allocations.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/controller_config_yaml.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::control::TargetKind;
namespace st = hwall::control::stages;

Eigen::VectorXd stiffness() {
  Eigen::VectorXd K(7);
  K << 10000.0, 10000.0, 6000.0, 6000.0, 4000.0, 2000.0, 2000.0;
  return K;
}

RobotState state(const Eigen::VectorXd& theta, const Eigen::VectorXd& thetadot, const Eigen::VectorXd& tau_J) {
  RobotState s;
  s.t_s = 0.0;
  s.q_rad = theta;
  s.qdot_rad_s = thetadot;
  s.tau_measured_Nm = tau_J;
  return s;
}

TEST(ControllerElastic, LinkStateIsMotorPositionLessTheSpringDeflection) {
  ControllerConfig c;
  c.joint_stiffness_Nm_per_rad = stiffness();
  c.link_velocity_observer_rad_s = 0.0;  // the filtered derivative (the observer: the next test)
  st::ControllerData d(c);
  d.resize(7);
  const Eigen::VectorXd theta = Eigen::VectorXd::LinSpaced(7, 0.1, 0.7);
  Eigen::VectorXd tau(7);
  tau << 40.0, -60.0, 10.0, 20.0, -2.0, 1.0, 0.5;
  st::linkState(c, state(theta, Eigen::VectorXd::Zero(7), tau), 1e-3, true, d);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(d.link.q_rad[i], theta[i] - tau[i] / c.joint_stiffness_Nm_per_rad[i], 1e-15);
  EXPECT_TRUE(d.link.qdot_rad_s.isZero());  // a restart: no torque rate yet

  // A torque ramp: the link's velocity is the motor's less K^-1 d(tau)/dt (low-passed), so
  // after many filter time constants it is that exactly.
  const Eigen::VectorXd thetadot = Eigen::VectorXd::Constant(7, 0.2);
  const Eigen::VectorXd rate_Nm_s = Eigen::VectorXd::Constant(7, 100.0);
  for (int k = 1; k <= 200; ++k)
    st::linkState(c, state(theta, thetadot, tau + rate_Nm_s * (k * 1e-3)), 1e-3, false, d);
  for (int i = 0; i < 7; ++i)
    EXPECT_NEAR(d.link.qdot_rad_s[i], 0.2 - 100.0 / c.joint_stiffness_Nm_per_rad[i], 1e-9);
  // Motor damping (the default) acts on the motor velocity.
  EXPECT_TRUE(d.qdot_damped_rad_s.isApprox(thetadot));
}

// The links oscillate on their springs (every joint 2 mrad at 12 Hz about a pose, the elastic
// arm's own modes are 5 to 30 Hz) with no external force: the sensors read exactly the links'
// dynamics, tau_J = M qdd + C qdot + g. The link-side state observer (driven by tau_J,
// corrected by theta - K^-1 tau_J) follows the true link velocity; the filtered derivative
// thetadot - K^-1 d(tau_J)/dt lags it, and the momentum observer read that lag as a push on a
// free board (bench_observer_free: up to 7 N at rest, 19 N in the onset channel).
TEST(ControllerElastic, TheLinkObserverFollowsTheLinksOscillationWhereTheFilteredDerivativeLags) {
  const auto model = hwall::model::RobotModel::fromUrdfFile(std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf");
  hwall::model::TickDynamicsSolver truth(model);
  hwall::model::TickDynamics at;
  at.resize(7);
  Eigen::VectorXd q0(7);
  q0 << 0.1, 0.5, -0.1, -1.4, 0.1, 0.8, 0.0;
  const double omega = 2.0 * M_PI * 12.0, amplitude = 2e-3;
  // The true link at t: q, qdot and the sensors' tau_J.
  const auto link = [&](double t, Eigen::VectorXd& q, Eigen::VectorXd& qdot, Eigen::VectorXd& tau) {
    q = q0 + Eigen::VectorXd::Constant(7, amplitude * std::sin(omega * t));
    qdot = Eigen::VectorXd::Constant(7, amplitude * omega * std::cos(omega * t));
    const Eigen::VectorXd qdd = Eigen::VectorXd::Constant(7, -amplitude * omega * omega * std::sin(omega * t));
    ASSERT_TRUE(truth.compute(q, qdot, at));
    tau = at.M_kg_m2 * qdd + at.coriolis_Nm + at.gravity_Nm;
  };
  const auto worstError = [&](double w_rad_s) {
    ControllerConfig c;
    c.joint_stiffness_Nm_per_rad = stiffness();
    c.link_rate_filter_s = 0.003;  // controller.yaml's
    c.link_velocity_observer_rad_s = w_rad_s;
    st::ControllerData d(c);
    d.resize(7);
    hwall::model::TickDynamicsSolver solver(model);
    const double dt = 1e-3, h = 1e-6;
    double worst = 0.0;
    for (int k = 0; k <= 600; ++k) {
      const double t = k * dt;
      Eigen::VectorXd q, qdot, tau, q_a, qdot_a, tau_a, q_b, qdot_b, tau_b;
      link(t, q, qdot, tau);
      link(t + h, q_a, qdot_a, tau_a);
      link(t - h, q_b, qdot_b, tau_b);
      const Eigen::VectorXd K = c.joint_stiffness_Nm_per_rad;
      const Eigen::VectorXd theta = q + tau.cwiseQuotient(K);
      const Eigen::VectorXd thetadot = qdot + ((tau_a - tau_b) / (2.0 * h)).cwiseQuotient(K);
      RobotState s = state(theta, thetadot, tau);
      s.t_s = t;
      st::linkState(c, s, dt, k == 0, d);
      // The tick's dynamics at the link state (computeKinematics does this in update()).
      EXPECT_TRUE(solver.compute(d.link.q_rad, d.link.qdot_rad_s, d.kin.rigid));
      EXPECT_LT((d.link.q_rad - q).cwiseAbs().maxCoeff(), 1e-12);
      if (t >= 0.2) worst = std::max(worst, (d.link.qdot_rad_s - qdot).cwiseAbs().maxCoeff());
    }
    return worst;
  };
  const double link_speed_rad_s = amplitude * omega;  // 0.15 rad/s
  const double observer_error = worstError(150.0);
  const double derivative_error = worstError(0.0);
  // The observer's error is its explicit step's (the acceleration of this sample over the last
  // period: about omega dt / 2 of the speed, 4 % at 12 Hz); the derivative's is its lag, half
  // the speed.
  EXPECT_LT(observer_error, 0.06 * link_speed_rad_s) << "derivative's " << derivative_error;
  EXPECT_GT(derivative_error, 5.0 * observer_error);
}

TEST(ControllerElastic, RigidJointsUseTheStateAsReported) {
  ControllerConfig c;  // no joint stiffness
  st::ControllerData d(c);
  d.resize(7);
  const Eigen::VectorXd theta = Eigen::VectorXd::LinSpaced(7, 0.1, 0.7);
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(7, 30.0);
  st::linkState(c, state(theta, Eigen::VectorXd::Constant(7, 0.3), tau), 1e-3, true, d);
  EXPECT_EQ(d.link.q_rad, theta);
  EXPECT_EQ(d.link.qdot_rad_s, Eigen::VectorXd::Constant(7, 0.3));
}

TEST(ControllerElastic, DelayedDampingIsBoundedPerJointAndStaysPassive) {
  ControllerConfig c;
  c.loop_delay_s = 0.003;
  c.damping_phase_lag_rad = 0.6;
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(7, 7);
  M.diagonal() << 2.0, 2.0, 1.0, 1.0, 0.1, 0.05, 0.02;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(7, 7);
  Eigen::MatrixXd D = 50.0 * A * A.transpose() + 5.0 * Eigen::MatrixXd::Identity(7, 7);
  const Eigen::MatrixXd D_before = D;
  Eigen::VectorXd scale(7);
  st::boundDelayedDamping(c, M, D, scale);
  for (int i = 0; i < 7; ++i) {
    const double bound = 0.6 * M(i, i) / 0.003;
    EXPECT_LE(D(i, i), bound * (1.0 + 1e-12)) << "joint " << i;
    if (D_before(i, i) <= bound) {
      EXPECT_EQ(scale[i], 1.0);  // braces: gtest's macro is an if/else (-Wdangling-else)
    }
  }
  EXPECT_TRUE(D.isApprox(D.transpose()));
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(D).eigenvalues().minCoeff(), -1e-9);

  // With elastic joints and motor damping the bound's inertia is the motor's.
  c.joint_stiffness_Nm_per_rad = stiffness();
  c.motor_inertia_kg_m2 = Eigen::VectorXd::Constant(7, 0.075);
  D = D_before;
  st::boundDelayedDamping(c, M, D, scale);
  for (int i = 0; i < 7; ++i) EXPECT_LE(D(i, i), 0.6 * 0.075 / 0.003 * (1.0 + 1e-12));

  // No delay: no bound.
  c.loop_delay_s = 0.0;
  D = D_before;
  st::boundDelayedDamping(c, M, D, scale);
  EXPECT_EQ(D, D_before);
}

// The closed loop of the demo: sim.yaml's realistic rig, controller.yaml, the shipped map.
// The door both door tests push: hinge 0.4 m to the right of the contact, in the plane of the
// front wall (yaw 0), a soft 150 N/m closer.
HapticTarget doorAtTheFrontWall() {
  HapticTarget door;
  door.kind = TargetKind::kDoor;
  door.target_id = 7;
  door.wall_yaw_rad = 0.0;
  door.p_BaseContact_m = Eigen::Vector3d(0.90, 0.15, 0.40);
  door.p_BaseHinge_m = Eigen::Vector3d(0.90, -0.25, 0.40);
  door.door_width_m = 0.8;
  door.door_stiffness_N_per_m = 150.0;
  door.door_damping_Ns_per_m = 5.0;
  return door;
}

hwall::sim::ClosedLoopConfig demoLoop() {
  hwall::sim::RigWorldConfig base;
  base.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  hwall::sim::ClosedLoopConfig config;
  config.rig = hwall::sim::loadRigWorldConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim.yaml", base);
  config.controller =
      hwall::sim::loadControllerConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/controller.yaml");
  config.map_path = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
  config.target_period_s = 0.01;
  return config;
}

TEST(ControllerElastic, RealisticRigPlacesTheBoardWithoutASafeStopOrAFalseContact) {
  const hwall::sim::ClosedLoopConfig config = demoLoop();
  ASSERT_TRUE(config.rig.elastic_joints.enabled);
  ASSERT_TRUE(config.rig.command_link.enabled);
  hwall::sim::ClosedLoop loop(config);
  // IDLE for a second: the old law reached SAFE_STOP here, its estimate swinging +-500 N.
  double f_max_N = 0.0;
  for (int k = 0; k < 1000; ++k) {
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop) << "at t = " << loop.time_s();
    if (k > 200 && loop.status().wrench.valid) f_max_N = std::max(f_max_N, std::abs(loop.status().wrench.normal_force_N));
  }
  EXPECT_LT(f_max_N, config.controller.contact_threshold_N);

  // A static wall of the benchmark's grid (yaw 0, z_base 0.30 m): the board gets there and
  // waits, no contact without a hand.
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.wall_yaw_rad = 0.0;
  wall.sample_index = -1;
  wall.p_BaseContact_m = Eigen::Vector3d(0.82, 0.25, 0.30);
  loop.streamTarget(wall);
  for (int k = 0; k < 3000; ++k) {
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop) << "at t = " << loop.time_s();
    ASSERT_NE(loop.status().mode, Mode::kHold) << "a false contact at t = " << loop.time_s();
  }
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 2e-3);
}

// The touch session's move from touch 3 to touch 4 (bench_haptic_controller, realistic rig):
// from (0.695, 0.186, 0.30) m, wall yaw 15 deg, to (0.624, -0.360, 0.60) m, yaw -30 deg, at
// the path's 1 m/s. The law's feed-forward D_Cart V_ref beside its delay-bounded damping
// -D_joint qdot pushed the board along the path by (J^T D_Cart J - D_joint) qdot: it ran
// 29 mm ahead of its reference at 1.15 m/s, overshot the path's end into a false contact,
// HOLD's gains on a 38 mm error clamped J1-J3's torques (-167/-125/-105 N m) and a joint
// speed SAFE_STOP followed. The bounded damping on qdot - J^+ V_ref pushes nothing.
TEST(ControllerElastic, RealisticRigApproachAcrossTheWorkspaceTracksItsReferenceWithoutASafeStop) {
  const hwall::sim::ClosedLoopConfig config = demoLoop();
  hwall::sim::ClosedLoop loop(config);
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.sample_index = -1;
  wall.wall_yaw_rad = 15.0 * M_PI / 180.0;
  wall.p_BaseContact_m = Eigen::Vector3d(0.695, 0.186, 0.30);
  double lag_max_m = 0.0, tau_max_Nm = 0.0;
  for (int k = 0; k < 7000; ++k) {
    if (k == 500) loop.streamTarget(wall);
    if (k == 3500) {
      wall.target_id = 2;
      wall.wall_yaw_rad = -30.0 * M_PI / 180.0;
      wall.p_BaseContact_m = Eigen::Vector3d(0.624, -0.360, 0.60);
      loop.streamTarget(wall);
    }
    loop.tick();
    ASSERT_NE(loop.status().mode, Mode::kSafeStop) << "at t = " << loop.time_s();
    ASSERT_NE(loop.status().mode, Mode::kHold) << "a false contact at t = " << loop.time_s();
    if (k > 3500) {
      lag_max_m = std::max(lag_max_m, (loop.status().X_BasePanelRef.translation() - loop.status().X_BasePanel.translation()).norm());
      tau_max_Nm = std::max(tau_max_Nm, loop.torqueCommand_Nm().cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(lag_max_m, 0.01) << "the board left its reference along the path";
  EXPECT_LT(tau_max_Nm, 80.0);
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 2e-3);
}

// The door on the realistic rig (issue 11): the benchmark's door (bench_haptic_controller),
// a tap as a palm's arrival gives (15 N for 20 ms), then a steady 12 N push for 6 s, then
// nothing for 4 s. With the door as an admittance driven by the observer's f_perp (door_impedance 0,
// the rigid arm's rendering) the tap engaged the door and the estimate ran away to a joint
// speed SAFE_STOP within 50 ms (the observer read +12 N over the push as the joint springs
// wound up). Rendered as an impedance on the measured board the door yields to the push
// (k dx within 15 % of it at rest: the rig's motor friction, below) and closes again. Both take about a second: the rig's motors
// carry a damping of K dt per joint (the simulator's split step, docs/controller.md "Doors"),
// about 150 N s/m at the board along the swing.
void runDoorPushes(hwall::sim::ClosedLoopConfig config, double& max_angle_after_tap_rad, double& push_dx_m,
                   double& closed_angle_rad, bool& safe_stop) {
  using hwall::sim::FaultKind;
  using hwall::sim::ScriptedFault;
  config.faults.faults.push_back(ScriptedFault{FaultKind::kBoardPush, 3.0005, 0.02, -1, 15.0});
  config.faults.faults.push_back(ScriptedFault{FaultKind::kBoardPush, 4.5005, 6.0, -1, 12.0});
  hwall::sim::ClosedLoop loop(config);
  const HapticTarget door = doorAtTheFrontWall();
  loop.streamTarget(door);
  max_angle_after_tap_rad = 0.0;
  push_dx_m = 0.0;
  closed_angle_rad = 0.0;
  safe_stop = false;
  const Eigen::Vector3d r0 = door.p_BaseContact_m - door.p_BaseHinge_m;
  while (loop.time_s() < 14.5) {
    loop.tick();
    if (loop.status().mode == Mode::kSafeStop) {
      safe_stop = true;
      return;
    }
    // The true board's angle about the hinge (opening: about +z here, the contact moves along -x).
    Eigen::Vector3d r = loop.truth().X_BasePanel.translation() - door.p_BaseHinge_m;
    r.z() = 0.0;
    const double angle = std::atan2(r0.cross(r).z(), r0.head<2>().dot(r.head<2>()));
    const double t = loop.time_s();
    if (t > 3.0 && t < 4.5) max_angle_after_tap_rad = std::max(max_angle_after_tap_rad, angle);
    if (t > 10.45 && t < 10.5) push_dx_m = r0.head<2>().norm() * angle;
    if (t > 14.4) closed_angle_rad = angle;
  }
}

TEST(ControllerElastic, RealisticRigDoorYieldsToAPushAndClosesWithoutRunningAway) {
  hwall::sim::ClosedLoopConfig config = demoLoop();
  ASSERT_EQ(config.controller.door_impedance, 1);
  double tap_rad = 0.0, push_dx_m = 0.0, closed_rad = 0.0;
  bool safe_stop = false;
  runDoorPushes(config, tap_rad, push_dx_m, closed_rad, safe_stop);
  ASSERT_FALSE(safe_stop);
  EXPECT_LT(tap_rad, 0.05) << "a 20 ms tap swung the door open";
  // Within 5 % (issue 11's door target): without the door's motor friction compensation and
  // force loop (door_friction_coulomb_Nm, door_force_*) the rig's motor friction
  // (joint_coulomb_friction_Nm on the motors, before the torque sensors) held back 1.45 N of
  // the 12 (k dx 10.55 N after 6 s, 12 % short). Without the door's free axis the hold
  // stiffness would leave k dx near 0.
  EXPECT_NEAR(150.0 * push_dx_m, 12.0, 0.05 * 12.0) << "k dx at rest against the 12 N push";
  EXPECT_LT(std::abs(closed_rad), 0.02) << "the door did not close after the push";
  const double with_dx_m = push_dx_m;

  // The same push with neither: the friction's shortfall this test guards against.
  hwall::sim::ClosedLoopConfig bare = config;
  bare.controller.door_force_gain = 0.0;
  bare.controller.door_friction_coulomb_Nm.resize(0);
  runDoorPushes(bare, tap_rad, push_dx_m, closed_rad, safe_stop);
  ASSERT_FALSE(safe_stop);
  EXPECT_LT(150.0 * push_dx_m, 0.95 * 12.0) << "the rig's motor friction no longer holds the bare door back: revisit the test";
  EXPECT_GT(with_dx_m, push_dx_m);

  // The admittance on this rig: the SAFE_STOP this test guards against.
  config.controller.door_impedance = 0;
  runDoorPushes(config, tap_rad, push_dx_m, closed_rad, safe_stop);
  EXPECT_TRUE(safe_stop) << "the admittance door no longer runs away on the elastic rig: revisit door_impedance";
}

// The soak's door release (bench_soak seed 4, 120 s: a SAFE_STOP in the touch after a door).
// After the hand let go, the spring swings the released door shut and the board follows the leaf
// at the closer's speed (0.15 m/s). The door's 2 N onset threshold took the leaf's motion for a
// reference at rest: the observer's model error re-started the contact within 50 ms of the release,
// so the door closed as an impedance, the board free along its normal, and ran 9 mm past the frame;
// the frame's stop from 0.15 m/s within a tick read 12 to 26 N (a false collision). The next
// target came while the board was still "in contact" with the closing door and waited for it.
// Now: one onset per push, the board stays at the frame, no collision, the next wall is served.
TEST(ControllerElastic, RealisticRigReleasedDoorClosesWithoutANewContactAndHandsOverToAWall) {
  hwall::sim::ClosedLoopConfig config = demoLoop();
  using hwall::sim::FaultKind;
  using hwall::sim::ScriptedFault;
  config.faults.faults.push_back(ScriptedFault{FaultKind::kBoardPush, 3.0005, 2.5, -1, 14.0});
  hwall::sim::ClosedLoop loop(config);
  const HapticTarget door = doorAtTheFrontWall();
  loop.streamTarget(door);
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 8;
  wall.sample_index = -1;
  wall.wall_yaw_rad = 15.0 * M_PI / 180.0;
  wall.p_BaseContact_m = Eigen::Vector3d(0.695, 0.186, 0.30);
  int onsets_after_release = 0, collisions = 0;
  double last_onset_s = loop.status().contact_time_s, max_open_rad = 0.0, past_frame_max_m = 0.0;
  bool wall_sent = false;
  while (loop.time_s() < 11.0) {
    if (!wall_sent && loop.time_s() >= 8.0) {
      loop.streamTarget(wall);
      wall_sent = true;
    }
    loop.tick();
    const auto& st = loop.status();
    ASSERT_NE(st.mode, Mode::kSafeStop) << "at t = " << loop.time_s();
    if (st.contact_time_s != last_onset_s) {
      last_onset_s = st.contact_time_s;
      if (loop.time_s() > 5.5005) ++onsets_after_release;
    }
    if (st.collision) ++collisions;
    max_open_rad = std::max(max_open_rad, st.door_angle_rad);
    if (!wall_sent && loop.time_s() > 5.5) {
      // The board's centre past the closed leaf's plane toward the user.
      past_frame_max_m = std::max(past_frame_max_m, loop.truth().X_BasePanel.translation().x() - door.p_BaseContact_m.x());
    }
  }
  ASSERT_GT(max_open_rad, 0.1) << "the push did not open the door";
  EXPECT_EQ(onsets_after_release, 0) << "the released door's swing read as a new contact";
  EXPECT_EQ(collisions, 0) << "ticks with a collision reaction: the frame stopped the board from the closer's speed";
  EXPECT_LT(past_frame_max_m, 0.002) << "the closing board ran past the door's frame";
  EXPECT_EQ(loop.status().mode, Mode::kApproach);
  EXPECT_LT((loop.truth().X_BasePanel.translation() - wall.p_BaseContact_m).norm(), 2e-3) << "the next wall was not served";
}

// The elastic-joint path (linkState, lawPose, the damping bound, the gain ramp) allocates
// nothing in update(), with the demo's controller.yaml.
TEST(ControllerElastic, UpdateWithTheDemosConfigDoesNotAllocate) {
  const hwall::sim::ClosedLoopConfig config = demoLoop();
  const auto model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  hwall::control::HapticController controller(model, map, config.controller);
  Eigen::VectorXd theta(7);
  theta << 0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0;
  RobotState s = state(theta, Eigen::VectorXd::Zero(7), Eigen::VectorXd::Constant(7, 1.0));
  controller.start(s);
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 1;
  wall.p_BaseContact_m = Eigen::Vector3d(0.82, 0.25, 0.30);
  const hwall::control::PreparedTarget prepared = controller.prepareTarget(wall);
  g_allocations = 0;
  g_count_allocations = true;
  controller.applyTarget(prepared, 0.0);
  for (int k = 1; k <= 100; ++k) {
    s.t_s = k * 1e-3;
    s.qdot_rad_s.setConstant(0.01);
    s.tau_measured_Nm.setConstant(1.0 + 0.1 * k);
    controller.update(s);
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_NE(controller.status().mode, Mode::kSafeStop);
}

}  // namespace
