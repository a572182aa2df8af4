// The stages of HapticController::update() (controller_stages.hpp), each on its own: plain
// structs in, plain structs out, every expected value written out here from the stage's
// documented law. The whole sequence is pinned by test_controller_golden.cpp; the closed loop
// by test_haptic_controller.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hwall/control/controller_stages.hpp"
#include "hwall/control/door.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::Fault;
using hwall::control::Mode;
using hwall::control::RobotState;
namespace st = hwall::control::stages;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const hwall::model::RobotModel& rigModel() {
  static const auto model =
      hwall::model::RobotModel::fromUrdfFile(std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf");
  return model;
}
const hwall::map::ReachabilityLookup& rigMap() {
  static const hwall::map::ReachabilityLookup map(
      hwall::map::readMapFile(std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap"));
  return map;
}

Eigen::VectorXd home() {
  Eigen::VectorXd q(7);
  q << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  return q * (M_PI / 180.0);
}

RobotState restingAt(const Eigen::VectorXd& q, double t_s = 0.001) {
  RobotState s;
  s.t_s = t_s;
  s.q_rad = q;
  s.qdot_rad_s = Eigen::VectorXd::Zero(7);
  s.tau_measured_Nm = Eigen::VectorXd::Zero(7);
  return s;
}

struct Fixture {
  ControllerConfig config;
  st::ControllerModel m = st::makeControllerModel(rigModel(), rigMap(), config);
  st::ControllerData d{config};
  Fixture() { d.resize(7); }
};

TEST(ControllerStages, CheckStateNamesEachBadState) {
  Fixture f;
  const hwall::model::JointLimits& lim = rigModel().limits();
  const RobotState good = restingAt(home(), 1.0);
  EXPECT_EQ(st::checkState(f.m, good, true, 0.5), Fault::kNone);
  RobotState s = good;
  s.qdot_rad_s.resize(6);
  EXPECT_EQ(st::checkState(f.m, s, true, 0.5), Fault::kStateWrongSize);
  s = good;
  s.tau_measured_Nm[3] = kNaN;
  EXPECT_EQ(st::checkState(f.m, s, true, 0.5), Fault::kStateNotFinite);
  EXPECT_EQ(st::checkState(f.m, good, true, 1.0), Fault::kStateTimeGoesBack);
  EXPECT_EQ(st::checkState(f.m, good, false, 1.0), Fault::kNone) << "before start any time is fine";
  s = good;
  s.q_rad[1] = lim.upper_rad[1] + 1e-6;
  EXPECT_EQ(st::checkState(f.m, s, true, 0.5), Fault::kJointPositionLimit);
  s = good;
  s.qdot_rad_s[4] = -1.001 * f.config.velocity_limit_fraction * lim.velocity_rad_s[4];
  EXPECT_EQ(st::checkState(f.m, s, true, 0.5), Fault::kJointVelocityLimit);
  s.qdot_rad_s[4] = -0.999 * f.config.velocity_limit_fraction * lim.velocity_rad_s[4];
  EXPECT_EQ(st::checkState(f.m, s, true, 0.5), Fault::kNone);
}

TEST(ControllerStages, KinematicsPseudoInverseIsDampedRightInverse) {
  Fixture f;
  hwall::model::TickDynamicsSolver solver(rigModel());
  hwall::model::DynamicsData dyn(rigModel());
  RobotState s = restingAt(home());
  s.qdot_rad_s << 0.1, -0.2, 0.3, 0.0, 0.1, 0.2, -0.1;
  ASSERT_TRUE(st::computeKinematics(f.m, solver, s, f.d.kin));
  const st::Kinematics& k = f.d.kin;
  EXPECT_LT((k.V_BasePanel - k.J * s.qdot_rad_s).norm(), 1e-12);
  EXPECT_LT((k.g_Nm - hwall::model::gravityTorques(rigModel(), dyn, s.q_rad)).norm(), 1e-12);
  // J^+ = J^T (J J^T + lambda^2 I)^-1 exactly; so J J^+ = I - lambda^2 (J J^T + lambda^2 I)^-1.
  const Eigen::MatrixXd JJt = k.J * k.J.transpose();
  const Eigen::MatrixXd expected =
      k.J.transpose() * (JJt + f.config.pinv_damping_squared * Eigen::MatrixXd::Identity(6, 6)).inverse();
  ASSERT_EQ(k.jt_pinv.rows(), 7);
  ASSERT_EQ(k.jt_pinv.cols(), 6);
  EXPECT_LT((k.jt_pinv - expected).norm(), 1e-9 * expected.norm());
  EXPECT_LT((k.J * k.jt_pinv - Eigen::MatrixXd::Identity(6, 6)).norm(), 1e-2);
}

TEST(ControllerStages, ContactThresholdDependsOnTheReferenceSpeedAndTheMode) {
  ControllerConfig c;
  EXPECT_EQ(st::contactThreshold(c, Mode::kApproach, 0.0), c.contact_threshold_N);
  EXPECT_EQ(st::contactThreshold(c, Mode::kDoor, 0.0), c.door_contact_threshold_N);
  EXPECT_EQ(st::contactThreshold(c, Mode::kApproach, c.contact_moving_speed_mps), c.contact_threshold_N);
  EXPECT_EQ(st::contactThreshold(c, Mode::kDoor, 1.01 * c.contact_moving_speed_mps), c.contact_threshold_moving_N);
}

// The onset channel (observer.onset_gain_per_s): its f_perp above contact_onset_threshold_N
// starts a contact below contact_threshold_N only while the main estimate confirms it (above
// contact_onset_confirm_N), in APPROACH with the reference at rest, and not when it is off.
TEST(ControllerStages, TheOnsetChannelStartsAContactOnlyConfirmedAndAtRest) {
  Fixture f;
  const auto approachAtRest = [&] {
    f.d = st::ControllerData{f.config};
    f.d.resize(7);
    f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
    f.d.mode = Mode::kApproach;
    f.d.target_active = true;
    f.d.status.reachable = true;
    f.d.target.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
  };
  const double below_N = 0.5 * (f.config.contact_onset_confirm_N + f.config.contact_threshold_N);
  const double onset_N = 1.01 * f.config.contact_onset_threshold_N;
  // Off (the header's default): the channel is not looked at.
  ASSERT_EQ(f.config.observer.onset_gain_per_s, 0.0);
  approachAtRest();
  st::detectContact(f.m, 2.0, below_N, onset_N, f.d);
  EXPECT_FALSE(f.d.in_contact);
  // On: confirmed, a contact; not confirmed (the main estimate at the release threshold), none.
  f.config.observer.onset_gain_per_s = 400.0;
  approachAtRest();
  st::detectContact(f.m, 2.0, below_N, onset_N, f.d);
  EXPECT_TRUE(f.d.in_contact);
  EXPECT_EQ(f.d.mode, Mode::kHold);
  approachAtRest();
  st::detectContact(f.m, 2.0, 0.99 * f.config.contact_onset_confirm_N, 10.0 * onset_N, f.d);
  EXPECT_FALSE(f.d.in_contact);
  approachAtRest();
  st::detectContact(f.m, 2.0, below_N, 0.99 * f.config.contact_onset_threshold_N, f.d);
  EXPECT_FALSE(f.d.in_contact);
  // The reference on its way (faster than contact_moving_speed_mps): only the moving threshold.
  approachAtRest();
  f.d.trajectory.setGoal(Eigen::Vector3d(0.8, 0.3, 0.5), 0.0);
  for (int i = 0; i < 300 && !(f.d.trajectory.state().vel.head<3>().norm() > f.config.contact_moving_speed_mps); ++i)
    f.d.trajectory.step(1e-3);
  ASSERT_GT(f.d.trajectory.state().vel.head<3>().norm(), f.config.contact_moving_speed_mps);
  st::detectContact(f.m, 2.0, below_N, 10.0 * onset_N, f.d);
  EXPECT_FALSE(f.d.in_contact);
  f.config.observer.onset_gain_per_s = 0.0;
}

// Issue 11: an elastic board still settling onto a reference that has stopped showed the onset
// channel 4.4 to 5.8 N with the main estimate at 2.0 to 2.3 N and no hand near it
// (bench_haptic_controller, realistic rig: false contacts with the board at 27, 48 and 59 mm/s).
// While the board itself moves faster than contact_onset_board_speed_mps the channel is not
// watched; the main estimate's threshold still starts a contact.
TEST(ControllerStages, TheOnsetChannelIsNotWatchedWhileTheBoardStillSettles) {
  Fixture f;
  f.config.observer.onset_gain_per_s = 400.0;
  const auto settling = [&](double board_speed_mps) {
    f.d = st::ControllerData{f.config};
    f.d.resize(7);
    f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);  // the reference at rest at its goal
    f.d.mode = Mode::kApproach;
    f.d.target_active = true;
    f.d.status.reachable = true;
    f.d.target.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
    f.d.kin.V_BasePanel.setZero();
    f.d.kin.V_BasePanel[0] = board_speed_mps;  // the board still closing on it, for 0.1 s
    for (int i = 0; i < 100; ++i) st::detectContact(f.m, 1.9 + 1e-3 * i, 0.0, 0.0, f.d);
    ASSERT_FALSE(f.d.in_contact);
  };
  // The bench's false contact: main 2.17 N, onset channel 4.36 N, the board at 27.5 mm/s.
  ASSERT_LT(f.config.contact_onset_board_speed_mps, 0.0275);
  settling(0.0275);
  st::detectContact(f.m, 2.0, 2.17, 4.36, f.d);
  EXPECT_FALSE(f.d.in_contact);
  // The same estimates with the board at rest: a contact (the channel's speed is kept).
  settling(0.5 * f.config.contact_onset_board_speed_mps);
  st::detectContact(f.m, 2.0, 2.17, 4.36, f.d);
  EXPECT_TRUE(f.d.in_contact);
  // The settling board pushed past the main threshold: a contact.
  settling(0.0275);
  st::detectContact(f.m, 2.0, 1.01 * f.config.contact_threshold_N, 4.36, f.d);
  EXPECT_TRUE(f.d.in_contact);
  // A board at rest that the palm's impact has just set moving (one tick at 30 mm/s): the
  // channel is still watched (the gate's speed is low-passed; on the raw speed the true
  // onsets were detected up to 7 ms late instead of 4).
  settling(0.0);
  f.d.kin.V_BasePanel[0] = 0.03;
  st::detectContact(f.m, 2.0, 2.17, 4.36, f.d);
  EXPECT_TRUE(f.d.in_contact);
  f.config.observer.onset_gain_per_s = 0.0;
}

// A door engages only with the board at its leaf: engaging puts the reference on the leaf, so
// a contact met on the way must not (in the soak a false onset of the accelerating elastic arm
// 0.46 m short of the door jumped the reference there: a joint-speed SAFE_STOP). Short of the
// leaf the board stops as a wall's and goes on to the door after the release.
TEST(ControllerStages, DoorEngagesOnlyWithTheBoardAtItsLeaf) {
  Fixture f;
  hwall::control::DoorParams door;
  door.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
  door.p_BaseHinge_m = Eigen::Vector3d(0.8, 0.4, 0.5);
  f.d.door = hwall::control::DoorModel(door);
  f.d.mode = Mode::kDoor;
  f.d.target_active = true;
  f.d.status.reachable = true;
  f.d.target.p_BaseContact_m = door.p_BaseContact_m;
  const double push_N = 1.01 * f.config.door_contact_threshold_N;
  const long release_ticks = std::lround(f.config.release_time_s / f.config.tick_s);

  // The board 0.3 m short of the door, its reference on the way there.
  f.d.kin.X_BasePanel.setIdentity();
  f.d.kin.X_BasePanel.translation() = Eigen::Vector3d(0.5, 0.0, 0.5);
  f.d.trajectory.reset(f.d.kin.X_BasePanel.translation(), 0.0);
  f.d.trajectory.setGoal(door.p_BaseContact_m, 0.0);
  f.d.following = true;
  // Short of the leaf the door's lower threshold does not apply: the board on its way carries
  // the dynamic model's error like a wall's (the gym walk: 2 N fired with the hand 0.24 to
  // 0.34 m away); the wall's threshold does.
  ASSERT_GT(f.config.contact_threshold_N, push_N);
  st::detectContact(f.m, 1.9, push_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact) << "the door's threshold short of the leaf";
  st::detectContact(f.m, 2.0, 1.01 * f.config.contact_threshold_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  EXPECT_FALSE(f.d.door_engaged);
  EXPECT_EQ(f.d.mode, Mode::kDoor);
  EXPECT_FALSE(f.d.following);  // stopped where it was met, not sent to the leaf
  for (long i = 0; i < release_ticks; ++i) st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact);
  EXPECT_TRUE(f.d.following);  // released: on to the door
  EXPECT_EQ(f.d.mode, Mode::kDoor);

  // The board at the leaf (within door_engage_distance_m): the push engages the door.
  f.d.kin.X_BasePanel.translation() =
      door.p_BaseContact_m + Eigen::Vector3d(0.5 * f.config.door_engage_distance_m, 0.0, 0.0);
  // Still settling onto the leaf (the gate's low-passed speed above contact_onset_board_speed_mps):
  // the moving threshold.
  f.d.board_speed_filtered_mps = 2.0 * f.config.contact_onset_board_speed_mps;
  f.d.kin.V_BasePanel.setZero();
  f.d.kin.V_BasePanel[0] = 2.0 * f.config.contact_onset_board_speed_mps;
  st::detectContact(f.m, 3.9, 0.99 * f.config.contact_threshold_moving_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact) << "the door's threshold on a board still settling";
  // Settled at the leaf: the door's threshold.
  f.d.board_speed_filtered_mps = 0.0;
  f.d.kin.V_BasePanel.setZero();
  st::detectContact(f.m, 4.0, push_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  EXPECT_TRUE(f.d.door_engaged);
  // An engaged door that its spring swings shut: the leaf's speed is the reference's, above
  // contact_moving_speed_mps the moving threshold (the soak's re-onsets after each release).
  for (long i = 0; i < release_ticks; ++i) st::detectContact(f.m, 5.0, 0.0, 0.0, f.d);
  ASSERT_FALSE(f.d.in_contact);
  ASSERT_TRUE(f.d.door_engaged);
  for (int i = 0; i < 400; ++i) f.d.door->step(1e-3, 20.0);
  for (int i = 0; i < 50; ++i) f.d.door->step(1e-3, 0.0);
  ASSERT_LT(f.d.door->state().speed_mps, -f.config.contact_moving_speed_mps);
  f.d.kin.X_BasePanel.translation() = f.d.door->X_BasePanel().translation();
  st::detectContact(f.m, 6.0, 0.99 * f.config.contact_threshold_moving_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact) << "the closing leaf's motion read as a hand";
}

TEST(ControllerStages, ContactOnsetHoldsAndReleaseComesAfterTheReleaseTime) {
  Fixture f;
  f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  f.d.mode = Mode::kApproach;
  f.d.target_active = true;
  f.d.status.reachable = true;
  f.d.status.sample_index = 0;
  f.d.target.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
  st::detectContact(f.m, 2.0, 0.99 * f.config.contact_threshold_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact);
  st::detectContact(f.m, 2.001, 1.01 * f.config.contact_threshold_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  EXPECT_EQ(f.d.mode, Mode::kHold);
  EXPECT_EQ(f.d.status.contact_time_s, 2.001);
  // Below the release threshold for release_time_s (counted in ticks), then released.
  const long ticks = std::lround(f.config.release_time_s / f.config.tick_s);
  for (long i = 0; i < ticks - 1; ++i) st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  // A push again (long enough for the low-passed force to pass the threshold): the count restarts.
  for (long i = 0; i < std::lround(5.0 * f.config.release_filter_s / f.config.tick_s); ++i)
    st::detectContact(f.m, 3.0, 2.0 * f.config.release_threshold_N, 0.0, f.d);
  for (long i = 0; i < ticks - 1; ++i) st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact);
  EXPECT_EQ(f.d.mode, Mode::kApproach);
  EXPECT_TRUE(f.d.following);
}

// The gym walk (session 9): after the east wall the observer's f_perp at rest, about 0 N with
// 0.7-0.8 N of white noise per tick, passed release_threshold_N every 30-60 ticks, so 0.25 s
// below it in a row never came: the controller held HOLD for 35 s after the hand had gone and
// the next three touches were not served. The release judges the force low-passed.
TEST(ControllerStages, ANoisyForceAtRestIsReleased) {
  Fixture f;
  f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  f.d.mode = Mode::kApproach;
  f.d.target_active = true;
  f.d.status.reachable = true;
  f.d.target.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
  st::detectContact(f.m, 2.0, 20.0, 0.0, f.d);
  ASSERT_TRUE(f.d.in_contact);
  std::mt19937 rng(14);
  std::normal_distribution<double> noise_N(0.0, 0.8);
  const long ticks = std::lround(2.0 / f.config.tick_s);
  long released_at = -1;
  for (long i = 0; i < ticks && released_at < 0; ++i) {
    st::detectContact(f.m, 3.0, noise_N(rng), 0.0, f.d);
    if (!f.d.in_contact) released_at = i;
  }
  ASSERT_GE(released_at, 0) << "a noisy f_perp about 0 N held the contact for 2 s";
  EXPECT_EQ(f.d.mode, Mode::kApproach);
  // Not before release_time_s below the threshold.
  EXPECT_GE(released_at + 1, std::lround(f.config.release_time_s / f.config.tick_s));
}

TEST(ControllerStages, AStaleTargetIsDroppedAndTheBoardHolds) {
  Fixture f;
  f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  f.d.mode = Mode::kApproach;
  f.d.target_active = true;
  f.d.following = true;
  f.d.last_target_s = 1.0;
  st::watchTarget(f.config, 1.0 + f.config.target_timeout_s, f.d);
  EXPECT_TRUE(f.d.target_active) << "stale only past the timeout";
  st::watchTarget(f.config, 1.0 + f.config.target_timeout_s + 1e-3, f.d);
  EXPECT_FALSE(f.d.target_active);
  EXPECT_EQ(f.d.fault, Fault::kTargetStale);
  EXPECT_EQ(f.d.mode, Mode::kIdle);
  EXPECT_FALSE(f.d.following);
}

TEST(ControllerStages, TheReferenceSlowsAtOnceForTheJointsAndRisesOnlyThroughARePlan) {
  ControllerConfig c;
  const Eigen::VectorXd limit = Eigen::VectorXd::Constant(7, 2.0);
  Eigen::VectorXd qdot = Eigen::VectorXd::Zero(7);
  qdot[2] = -2.0 * c.reference_joint_speed_fraction * 2.0;  // twice the allowed speed
  EXPECT_DOUBLE_EQ(st::referenceTimeScale(c, limit, qdot), 0.5);
  qdot.setZero();
  EXPECT_EQ(st::referenceTimeScale(c, limit, qdot), 1.0);
  hwall::control::BoardTrajectory path(c.motion);
  path.reset(Eigen::Vector3d(0.6, 0.0, 0.5), 0.0);
  path.setGoal(Eigen::Vector3d(0.6, 0.4, 0.5), 0.0);
  for (int i = 0; i < 200; ++i) path.step(c.tick_s);
  const double v_mps = path.state().vel[1];
  ASSERT_GT(v_mps, 0.3);
  EXPECT_EQ(st::stepTimeScale(c, 1.0, 0.4, path), 0.4) << "down at once";
  EXPECT_EQ(path.state().vel[1], v_mps) << "no re-plan on the way down";
  EXPECT_EQ(st::stepTimeScale(c, 0.4, 0.45, path), 0.4) << "a small rise waits";
  EXPECT_EQ(st::stepTimeScale(c, 0.4, 1.0, path), 1.0);
  EXPECT_NEAR(path.state().vel[1], 0.4 * v_mps, 1e-12) << "re-planned from the slowed reference's speed";
  EXPECT_NEAR(path.goal()[1], 0.4, 1e-12);
}

// The soak's SAFE_STOP (seed 4, 195.96 s): the reference had been held at 3 % of its path's
// speed by the separation monitoring while a palm pulled on the board from behind; when the
// palm let go the time scale rose back to 1 within 0.2 s, the reference's speed went from
// 0.03 to 0.55 m/s in 0.15 s (its acceleration stepping up by 3 m/s^2 in one tick), and the
// elastic arm followed at 0.63 m/s into a joint speed SAFE_STOP. Held back or not, the
// reference keeps the motion's acceleration and jerk limits.
TEST(ControllerStages, AReferenceHeldBackGoesBackToFullSpeedWithinItsLimits) {
  struct CartesianFixture {  // straight paths: the limits are per Cartesian axis
    ControllerConfig config = [] {
      ControllerConfig c;
      c.motion.path = hwall::control::BoardPath::kCartesian;
      // The home posture's Jacobian for every tick (the arm does not move here): no joint
      // speed limit on the path, which is the hand's hold alone.
      c.reference_joint_speed_fraction = 100.0;
      return c;
    }();
    st::ControllerModel m = st::makeControllerModel(rigModel(), rigMap(), config);
    st::ControllerData d{config};
    CartesianFixture() { d.resize(7); }
  } f;
  hwall::model::TickDynamicsSolver solver(rigModel());
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(home()), f.d.kin));
  f.d.trajectory.reset(Eigen::Vector3d(0.7, -0.3, 0.4), 0.0);
  f.d.trajectory.setGoal(Eigen::Vector3d(0.7, 0.3, 0.6), 0.0);
  f.d.mode = Mode::kApproach;
  const double dt = f.config.tick_s;
  std::vector<Eigen::Vector3d> v;
  const int hold_from = 150, hold_to = 450;  // held at 3 % for 0.3 s (the hand near)
  for (int k = 0; k < 2000; ++k) {
    f.d.separation_scale = k >= hold_from && k < hold_to ? 0.03 : 1.0;
    st::stepReference(f.m, 0.0, f.d);
    v.push_back(f.d.ref.V.head<3>());
  }
  double accel_max = 0.0, jerk_max = 0.0, speed_after = 0.0;
  for (std::size_t k = hold_to + 1; k + 1 < v.size(); ++k) {
    const Eigen::Vector3d a = (v[k] - v[k - 1]) / dt;
    const Eigen::Vector3d j = (v[k + 1] - 2.0 * v[k] + v[k - 1]) / (dt * dt);
    accel_max = std::max(accel_max, a.cwiseAbs().maxCoeff());
    jerk_max = std::max(jerk_max, j.cwiseAbs().maxCoeff());
    speed_after = std::max(speed_after, v[k].norm());
  }
  EXPECT_GT(speed_after, 0.2) << "it goes on to its goal";
  EXPECT_LE(accel_max, f.config.motion.accel_mps2 * 1.01);
  // The finite differences of a jerk-limited reference: within the limit, but for the jump of
  // the jerk between two quintics (second difference: at most the larger of the two).
  EXPECT_LE(jerk_max, f.config.motion.jerk_mps3 * 1.05);
  EXPECT_LT((f.d.trajectory.state().pos.head<3>() - Eigen::Vector3d(0.7, 0.3, 0.6)).norm(), 1e-9) << "arrived";
}

TEST(ControllerStages, TheReferenceFollowsThePathOrTheEngagedDoorUntilItRestsShut) {
  Fixture f;
  hwall::model::TickDynamicsSolver solver(rigModel());
  hwall::model::DynamicsData dyn(rigModel());
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(home()), f.d.kin));
  // The path: one tick of the trajectory at the time scale, the reference its pose.
  f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  f.d.trajectory.setGoal(Eigen::Vector3d(0.85, 0.0, 0.5), 0.0);
  f.d.mode = Mode::kApproach;
  hwall::control::BoardTrajectory expected(f.config.motion);
  expected.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  expected.setGoal(Eigen::Vector3d(0.85, 0.0, 0.5), 0.0);
  st::stepReference(f.m, 0.0, f.d);
  expected.step(f.config.tick_s * f.d.time_scale);
  EXPECT_EQ(f.d.time_scale, 1.0) << "a slow start asks no joint too much";
  EXPECT_LT((f.d.ref.X_BasePanel.translation() - expected.pose().translation()).norm(), 1e-15);
  EXPECT_LT((f.d.ref.V - expected.twist()).norm(), 1e-15);

  // An engaged door: the reference is the leaf; pushed, it opens; released and shut, it
  // waits for the next push (disengaged).
  hwall::control::DoorParams p;
  p.p_BaseContact_m = Eigen::Vector3d(0.8, 0.0, 0.5);
  p.p_BaseHinge_m = Eigen::Vector3d(0.8, -0.35, 0.5);
  p.width_m = 0.5;
  p.virtual_mass_kg = f.config.door_virtual_mass_kg;
  f.d.door.emplace(p);
  f.d.mode = Mode::kDoor;
  f.d.door_engaged = true;
  f.d.in_contact = true;
  for (int i = 0; i < 200; ++i) st::stepReference(f.m, 10.0, f.d);
  const double open_rad = f.d.door->state().angle_rad;
  EXPECT_GT(open_rad, 0.01);
  EXPECT_LT((f.d.ref.X_BasePanel.translation() - f.d.door->X_BasePanel().translation()).norm(), 1e-12);
  EXPECT_GT(f.d.ref.V.head<3>().norm(), 0.0) << "the leaf's velocity";
  EXPECT_EQ(f.d.ref.A.norm(), 0.0);
  f.d.in_contact = false;
  int ticks = 0;
  while (f.d.door_engaged && ticks < 20000) {
    st::stepReference(f.m, 0.0, f.d);
    ++ticks;
    if (f.d.door_engaged) {
      EXPECT_FALSE(f.d.door->state().angle_rad <= f.config.door_rest_angle_rad &&
                   std::abs(f.d.door->state().rate_rad_s) < f.config.door_rest_rate_rad_s)
          << "at rest but still engaged after " << ticks << " ticks";
    }
  }
  EXPECT_FALSE(f.d.door_engaged) << "the released door never came to rest";
  EXPECT_EQ(f.d.door->state().angle_rad, 0.0) << "reset shut";
}

// The impedance door's force loop (door_force_*): the law's force along the leaf's normal is
// lowered by door_force_gain times f_perp - f_law through a first-order low-pass, bounded by
// the limit times the authority; a push under release_threshold_N counts as no error; an
// invalid estimate keeps the correction; off the loop (not in contact) it is reset.
TEST(ControllerStages, TheDoorForceLoopTakesTheHandsExcessOffTheLawBounded) {
  Fixture f;
  f.config.door_force_gain = 2.0;
  f.config.door_force_limit_N = 5.0;
  f.config.door_force_filter_s = 0.004;  // 1 ms ticks: a quarter of the way each tick
  f.d.dt_s = 1e-3;
  f.d.status.wrench.valid = true;
  // The hand pushes 2 N more than the law: the filtered error 0.5 N, the correction 1 N.
  EXPECT_NEAR(st::doorForceCorrection(f.config, 12.0, 10.0, 1.0, f.d), 1.0, 1e-12);
  EXPECT_NEAR(f.d.door_force_error_N, 0.5, 1e-12);
  // Next tick: 0.5 + 0.25 (2 - 0.5) = 0.875 N of error.
  EXPECT_NEAR(st::doorForceCorrection(f.config, 12.0, 10.0, 1.0, f.d), 1.75, 1e-12);
  // Half the authority: half the limit.
  for (int i = 0; i < 100; ++i) st::doorForceCorrection(f.config, 20.0, 10.0, 0.5, f.d);
  EXPECT_NEAR(f.d.door_force_error_N, 10.0, 1e-9);
  EXPECT_EQ(f.d.door_force_correction_N, 2.5);
  for (int i = 0; i < 100; ++i) st::doorForceCorrection(f.config, 20.0, 10.0, 1.0, f.d);
  EXPECT_EQ(f.d.door_force_correction_N, 5.0);
  // Pushing less than the law: the correction turns negative (the board pushes on).
  for (int i = 0; i < 100; ++i) st::doorForceCorrection(f.config, 9.0, 10.0, 1.0, f.d);
  EXPECT_NEAR(f.d.door_force_correction_N, -2.0, 1e-9);
  // A push under release_threshold_N is a hand letting go: no error, the correction decays.
  for (int i = 0; i < 100; ++i) st::doorForceCorrection(f.config, 0.5 * f.config.release_threshold_N, 10.0, 1.0, f.d);
  EXPECT_NEAR(f.d.door_force_correction_N, 0.0, 1e-9);
  // An invalid estimate (or a NaN) says nothing of the hand: the correction stays.
  for (int i = 0; i < 100; ++i) st::doorForceCorrection(f.config, 20.0, 10.0, 1.0, f.d);
  f.d.status.wrench.valid = false;
  EXPECT_EQ(st::doorForceCorrection(f.config, 0.0, 10.0, 1.0, f.d), 5.0);
  f.d.status.wrench.valid = true;
  EXPECT_EQ(st::doorForceCorrection(f.config, kNaN, 10.0, 1.0, f.d), 5.0);

  // In stepReference: an engaged impedance door under the hand pushes back with the law less
  // the correction along the leaf's normal; the authority is 0 while the door is shut (a
  // palm's knock is not compensated); released, the loop is reset.
  hwall::model::TickDynamicsSolver solver(rigModel());
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(home()), f.d.kin));
  f.config.door_impedance = 1;
  f.config.door_force_filter_s = 0.0;
  hwall::control::DoorParams p;
  p.p_BaseContact_m = f.d.kin.X_BasePanel.translation();
  const Eigen::Vector3d n_Base = f.d.kin.X_BasePanel.linear().col(2);
  p.closed_yaw_rad = std::atan2(n_Base.y(), n_Base.x());
  // The hinge 0.35 m along the board's plane (horizontal, normal to n).
  p.p_BaseHinge_m = p.p_BaseContact_m + 0.35 * Eigen::Vector3d(-n_Base.y(), n_Base.x(), 0.0).normalized();
  p.width_m = 0.5;
  p.stiffness_N_per_m = 150.0;
  p.damping_Ns_per_m = 5.0;
  f.d.door.emplace(p);
  f.d.mode = Mode::kDoor;
  f.d.door_engaged = true;
  f.d.in_contact = true;
  f.d.door_force_correction_N = 0.0;
  f.d.door_force_error_N = 0.0;
  const st::ControllerModel m = st::makeControllerModel(rigModel(), rigMap(), f.config);
  st::stepReference(m, 4.0, f.d);
  EXPECT_EQ(f.d.door->state().angle_rad, 0.0) << "the board is on the closed leaf";
  EXPECT_EQ(f.d.door_force_correction_N, 0.0) << "a shut door's knock is not taken off the law";
  ASSERT_GT(f.d.door_free_axis.norm(), 0.5);
  EXPECT_NEAR(f.d.door_F.head<3>().dot(f.d.door_free_axis), f.d.door->lawForce_N(), 1e-12);
  // Open for a second, the board 5 cm into the swing: the full authority. The law 7.5 N, the
  // push 1 N more: the correction 2 N off it.
  f.d.door->follow(1.0, 0.05 / f.d.door->radius_m(), 0.0);
  f.d.kin.X_BasePanel = f.d.door->X_BasePanel();
  st::stepReference(m, 8.5, f.d);
  EXPECT_NEAR(f.d.door->lawForce_N(), 7.5, 1e-6);
  EXPECT_NEAR(f.d.door_force_correction_N, 2.0 * (8.5 - f.d.door->lawForce_N()), 1e-3);
  EXPECT_NEAR(f.d.door_F.head<3>().dot(f.d.door_free_axis), f.d.door->lawForce_N() - f.d.door_force_correction_N, 1e-12);
  // Released: the loop is reset.
  f.d.in_contact = false;
  st::stepReference(m, 0.0, f.d);
  EXPECT_EQ(f.d.door_force_correction_N, 0.0);
  EXPECT_EQ(f.d.door_force_error_N, 0.0);
}

// The impedance door's motor friction compensation (door_friction_*): f_c sat(v / v_s) per
// joint on the damped (motor) velocity, weighted by the push from release_threshold_N (none)
// to door_contact_threshold_N (all); nothing unless the door is impedance-rendered.
TEST(ControllerStages, TheDoorFrictionCompensationIsBoundedRampedAndOnlyUnderAPush) {
  Fixture f;
  f.config.door_friction_coulomb_Nm = Eigen::VectorXd::Constant(7, 0.2);
  f.config.door_friction_speed_rad_s = 0.01;
  f.d.tau = Eigen::VectorXd::Zero(7);
  f.d.qdot_damped_rad_s = Eigen::VectorXd::Zero(7);
  f.d.qdot_damped_rad_s << 0.1, -0.1, 0.005, -0.0025, 0.0, 1.0, -1.0;
  f.d.status.wrench.valid = true;
  f.d.f_perp_N = f.config.door_contact_threshold_N;
  st::addDoorFrictionCompensation(f.config, f.d);
  EXPECT_EQ(f.d.tau.norm(), 0.0) << "not an impedance-rendered door";
  f.d.door_free_axis = Eigen::Vector3d::UnitX();
  st::addDoorFrictionCompensation(f.config, f.d);
  Eigen::VectorXd expected(7);
  expected << 0.2, -0.2, 0.1, -0.05, 0.0, 0.2, -0.2;
  EXPECT_LT((f.d.tau - expected).norm(), 1e-12);
  // Half-way between the release and the door's contact threshold: half of it.
  f.d.tau.setZero();
  f.d.f_perp_N = 0.5 * (f.config.release_threshold_N + f.config.door_contact_threshold_N);
  st::addDoorFrictionCompensation(f.config, f.d);
  EXPECT_LT((f.d.tau - 0.5 * expected).norm(), 1e-12);
  // No push (or no estimate), or a compensation of another size: nothing.
  f.d.tau.setZero();
  f.d.f_perp_N = f.config.release_threshold_N;
  st::addDoorFrictionCompensation(f.config, f.d);
  f.d.f_perp_N = 10.0;
  f.d.status.wrench.valid = false;
  st::addDoorFrictionCompensation(f.config, f.d);
  f.d.status.wrench.valid = true;
  f.config.door_friction_coulomb_Nm = Eigen::VectorXd::Constant(6, 0.2);
  st::addDoorFrictionCompensation(f.config, f.d);
  EXPECT_EQ(f.d.tau.norm(), 0.0);
}

TEST(ControllerStages, PastTheForceLimitTheReferenceBacksOffAlongTheNormal) {
  ControllerConfig c;
  Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.1, 0.5), 0.3);
  const Eigen::Isometry3d X0 = X;
  const Eigen::Vector3d n = X0.linear().col(2);
  double yield_m = 0.0;
  st::applyForceLimit(c, c.tick_s, false, 2.0 * c.force_limit_N, yield_m, X);
  EXPECT_EQ(yield_m, 0.0) << "out of contact nothing yields";
  const double excess_N = 10.0;
  st::applyForceLimit(c, c.tick_s, true, c.force_limit_N + excess_N, yield_m, X);
  const double step_m = c.yield_rate_per_s * c.tick_s * excess_N / c.hold_stiffness_N_per_m;
  EXPECT_DOUBLE_EQ(yield_m, step_m);
  EXPECT_LT((X.translation() - (X0.translation() - step_m * n)).norm(), 1e-15);
  X = X0;
  st::applyForceLimit(c, c.tick_s, true, c.force_limit_N - 1000.0, yield_m, X);
  EXPECT_EQ(yield_m, 0.0) << "comes back, but not past where it was";
  EXPECT_EQ(X.translation(), X0.translation());
}

TEST(ControllerStages, ImpedanceGainsAndPoseError) {
  ControllerConfig c;
  const st::ImpedanceGains hold = st::impedanceGains(c, true);
  const st::ImpedanceGains approach = st::impedanceGains(c, false);
  EXPECT_EQ(hold.K(0, 0), c.hold_stiffness_N_per_m);
  EXPECT_EQ(hold.K(5, 5), c.hold_rot_stiffness_Nm_per_rad);
  EXPECT_EQ(approach.K(1, 1), c.approach_stiffness_N_per_m);
  EXPECT_DOUBLE_EQ(approach.D(2, 2), 2.0 * c.damping_ratio * std::sqrt(c.approach_stiffness_N_per_m * c.effective_mass_kg));
  EXPECT_DOUBLE_EQ(hold.D(3, 3), 2.0 * c.damping_ratio * std::sqrt(c.hold_rot_stiffness_Nm_per_rad * c.effective_inertia_kg_m2));
  EXPECT_EQ((hold.K - Eigen::Matrix<double, 6, 6>(hold.K.diagonal().asDiagonal())).norm(), 0.0);

  const Eigen::Isometry3d X = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.1);
  const Eigen::Isometry3d X_ref = hwall::control::boardPose(Eigen::Vector3d(0.81, -0.02, 0.5), 0.25);
  const st::Vector6d e = st::poseError(X_ref, X);
  EXPECT_LT((e.head<3>() - Eigen::Vector3d(0.01, -0.02, 0.0)).norm(), 1e-15);
  EXPECT_LT((e.tail<3>() - Eigen::Vector3d(0.0, 0.0, 0.15)).norm(), 1e-12) << "a yaw error about z";
}

TEST(ControllerStages, TheColocationIntegralRunsOnlyFreeAndNearAndIsBounded) {
  ControllerConfig c;
  const st::ImpedanceGains g = st::impedanceGains(c, false);
  st::Vector6d e;
  e << 0.001, 0.0, 0.0, 0.0, 0.0, 0.002;
  st::Vector6d integral = st::Vector6d::Zero();
  st::integrateColocation(c, c.tick_s, true, g.K, e, integral);
  EXPECT_EQ(integral.norm(), 0.0) << "frozen in contact";
  st::Vector6d far = e;
  far[1] = c.integral_zone_m;
  st::integrateColocation(c, c.tick_s, false, g.K, far, integral);
  EXPECT_EQ(integral.norm(), 0.0) << "far from the reference";
  st::integrateColocation(c, c.tick_s, false, g.K, e, integral);
  EXPECT_DOUBLE_EQ(integral[0], c.integral_gain_per_s * c.tick_s * c.approach_stiffness_N_per_m * 0.001);
  EXPECT_DOUBLE_EQ(integral[5], c.integral_gain_per_s * c.tick_s * c.approach_rot_stiffness_Nm_per_rad * 0.002);
  for (int i = 0; i < 100000; ++i) st::integrateColocation(c, c.tick_s, false, g.K, e, integral);
  EXPECT_NEAR(integral.head<3>().norm(), c.integral_limit_N, 1e-9);
  EXPECT_NEAR(integral.tail<3>().norm(), c.integral_limit_Nm, 1e-9);
}

TEST(ControllerStages, JointLimitTorquesBrakeSpringAndDamper) {
  ControllerConfig c;
  const hwall::model::JointLimits& lim = rigModel().limits();
  RobotState s = restingAt(home());
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(7);
  st::addJointLimitTorques(c, lim, s, tau);
  EXPECT_EQ(tau.norm(), 0.0) << "mid-range and at rest: nothing";
  // Joint 0 fast (past the brake), joint 2 in the lower zone moving toward the limit, joint 6
  // in the upper zone moving away from it.
  s.qdot_rad_s[0] = 0.8 * lim.velocity_rad_s[0];
  s.q_rad[2] = lim.lower_rad[2] + 0.05;
  s.qdot_rad_s[2] = -0.1;
  s.q_rad[6] = lim.upper_rad[6] - 0.1;
  s.qdot_rad_s[6] = -0.2;
  tau.setZero();
  st::addJointLimitTorques(c, lim, s, tau);
  EXPECT_NEAR(tau[0], -c.joint_speed_brake_Nm_s_per_rad * (0.8 - c.joint_speed_brake_fraction) * lim.velocity_rad_s[0], 1e-9);
  EXPECT_NEAR(tau[2], c.joint_limit_stiffness_Nm_per_rad * (c.joint_limit_zone_rad - 0.05) +
                         (c.joint_limit_zone_rad - 0.05) / c.joint_limit_zone_rad * c.joint_limit_damping_Nm_s_per_rad * 0.1, 1e-9)
      << "the damper grows with the depth into the zone";
  EXPECT_NEAR(tau[6], -c.joint_limit_stiffness_Nm_per_rad * (c.joint_limit_zone_rad - 0.1), 1e-9) << "no damper moving away";
}

// A joint that enters a limit's zone fast (A4 at 0.9 rad/s, bench_quick_users seed 14 user 8)
// must not get a step in its command at the zone's edge: a step of 45 N m in one tick was
// rate-limited by the drives and read by the observer as a 24 N push, a false collision stop.
TEST(ControllerStages, JointLimitDamperHasNoStepAtTheZonesEdge) {
  ControllerConfig c;
  const hwall::model::JointLimits& lim = rigModel().limits();
  RobotState s = restingAt(home());
  const int j = 3;
  s.qdot_rad_s[j] = 0.9;
  const auto tauAt = [&](double to_upper_rad) {
    s.q_rad[j] = lim.upper_rad[j] - to_upper_rad;
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(7);
    st::addJointLimitTorques(c, lim, s, tau);
    return tau[j];
  };
  // One tick at 0.9 rad/s moves the joint 0.9 mrad: across the edge, the command may change
  // by no more than the spring's and a ramped damper's share of that (well under 1 N m).
  const double step_Nm = std::abs(tauAt(c.joint_limit_zone_rad - 0.0009) - tauAt(c.joint_limit_zone_rad + 0.0009));
  EXPECT_LT(step_Nm, 2.0) << "the damper switched on at the zone's edge";
  // At the limit the damper brakes in full (the joint must not run past it).
  EXPECT_NEAR(tauAt(0.0), -c.joint_limit_stiffness_Nm_per_rad * c.joint_limit_zone_rad - c.joint_limit_damping_Nm_s_per_rad * 0.9,
              1e-9);
}

TEST(ControllerStages, ClampTorqueSaysWhetherItClamped) {
  const Eigen::VectorXd limit = Eigen::VectorXd::Constant(3, 10.0);
  Eigen::VectorXd tau(3);
  tau << 9.0, -9.0, 0.0;
  EXPECT_FALSE(st::clampTorque(limit, tau));
  tau << 11.0, -12.0, 3.0;
  EXPECT_TRUE(st::clampTorque(limit, tau));
  EXPECT_EQ(tau, Eigen::Vector3d(10.0, -10.0, 3.0));
}

TEST(ControllerStages, BoardArrivedHasHysteresis) {
  ControllerConfig c;
  const Eigen::Isometry3d X_ref = hwall::control::boardPose(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  const auto at = [&](double dx_m) {
    Eigen::Isometry3d X = X_ref;
    X.translation().x() += dx_m;
    return X;
  };
  const st::Vector6d still = st::Vector6d::Zero();
  const double between_m = 0.5 * (c.arrived_position_m + c.arrived_position_leave_m);
  EXPECT_TRUE(st::boardArrived(c, false, true, Mode::kApproach, X_ref, at(0.9 * c.arrived_position_m), still));
  EXPECT_FALSE(st::boardArrived(c, false, true, Mode::kApproach, X_ref, at(between_m), still)) << "not yet";
  EXPECT_TRUE(st::boardArrived(c, true, true, Mode::kApproach, X_ref, at(between_m), still)) << "stays";
  EXPECT_FALSE(st::boardArrived(c, true, true, Mode::kApproach, X_ref, at(1.1 * c.arrived_position_leave_m), still));
  st::Vector6d moving = st::Vector6d::Zero();
  moving[1] = 0.5 * (c.arrived_speed_mps + c.arrived_speed_leave_mps);
  EXPECT_FALSE(st::boardArrived(c, false, true, Mode::kHold, X_ref, X_ref, moving));
  EXPECT_TRUE(st::boardArrived(c, true, true, Mode::kHold, X_ref, X_ref, moving));
  EXPECT_FALSE(st::boardArrived(c, true, false, Mode::kHold, X_ref, X_ref, still)) << "the reference still moves";
  EXPECT_FALSE(st::boardArrived(c, true, true, Mode::kIdle, X_ref, X_ref, still)) << "nowhere to arrive in IDLE";
}

TEST(ControllerStages, SafeStopHoldsTheLastGoodPosture) {
  Fixture f;
  hwall::model::DynamicsData dyn(rigModel());
  hwall::model::TickDynamicsSolver solver(rigModel());
  f.d.q_good = home();
  f.d.gravity_good = Eigen::VectorXd::Constant(7, 1.5);
  st::enterSafeStop(f.d, Fault::kStateNotFinite);
  EXPECT_EQ(f.d.mode, Mode::kSafeStop);
  EXPECT_EQ(f.d.q_hold, home());
  st::safeStopTorque(f.m, f.d, restingAt(home()), false);
  EXPECT_EQ(f.d.tau, f.d.gravity_good) << "an unusable state: the last good gravity torque";
  // At the hold posture and at rest: gravity alone; displaced: M w^2 dq on top.
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(home()), f.d.kin));  // the hold uses this state's M, g
  st::safeStopTorque(f.m, f.d, restingAt(home()), true);
  const Eigen::VectorXd g = hwall::model::gravityTorques(rigModel(), dyn, home());
  EXPECT_LT((f.d.tau - g).norm(), 1e-9);
  Eigen::VectorXd q = home();
  q[3] += 0.01;
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(q), f.d.kin));
  st::safeStopTorque(f.m, f.d, restingAt(q), true);
  const double w = f.config.safe_stop_bandwidth_rad_s;
  Eigen::VectorXd dq = Eigen::VectorXd::Zero(7);
  dq[3] = -0.01;
  const Eigen::VectorXd expected = hwall::model::massMatrix(rigModel(), dyn, q) * (w * w * dq) +
                                   hwall::model::gravityTorques(rigModel(), dyn, q);
  EXPECT_LT((f.d.tau - expected).norm(), 1e-9);
  // A second fault keeps the first hold.
  f.d.q_good = q;
  st::enterSafeStop(f.d, Fault::kJointVelocityLimit);
  EXPECT_EQ(f.d.q_hold, home());
}

TEST(ControllerStages, JointTorquesAtRestOnTheReferenceAreGravity) {
  Fixture f;
  hwall::model::TickDynamicsSolver solver(rigModel());
  hwall::model::DynamicsData dyn(rigModel());
  const RobotState s = restingAt(home());
  ASSERT_TRUE(st::computeKinematics(f.m, solver, s, f.d.kin));
  f.d.posture = home();
  st::jointTorques(f.m, s, st::Vector6d::Zero(), false, f.d);
  EXPECT_LT((f.d.tau - f.d.kin.g_Nm).norm(), 1e-12);
  // A wrench maps through J^T; joint damping all joints (damp_all) adds -d qdot.
  st::Vector6d F = st::Vector6d::Zero();
  F[0] = 10.0;
  RobotState moving = s;
  moving.qdot_rad_s[1] = 0.2;
  ASSERT_TRUE(st::computeKinematics(f.m, solver, moving, f.d.kin));  // C qdot of this state
  // The damping acts on d.qdot_damped_rad_s (linkState's: here a rigid robot, the state's).
  f.d.qdot_damped_rad_s = moving.qdot_rad_s;
  st::jointTorques(f.m, moving, F, true, f.d);
  f.d.posture = home();
  const Eigen::VectorXd N_posture =
      (Eigen::MatrixXd::Identity(7, 7) - f.d.kin.J.transpose() * f.d.kin.jt_pinv.transpose()) *
      (-f.config.posture_damping_Nm_s_per_rad * moving.qdot_rad_s);
  const Eigen::VectorXd expected = f.d.kin.J.transpose() * F + N_posture + f.d.kin.g_Nm +
                                   hwall::model::coriolisTorques(rigModel(), dyn, moving.q_rad, moving.qdot_rad_s) -
                                   f.config.joint_damping_Nm_s_per_rad * moving.qdot_rad_s;
  EXPECT_LT((f.d.tau - expected).norm(), 1e-9);
}

// The measured period: integrated as measured up to max_period_s; above, a gap: a bounded
// step. The deadline monitor counts late periods and gaps.
TEST(ControllerStages, StepPeriodIntegratesTheMeasuredPeriodAndBoundsAGap) {
  Fixture f;
  const ControllerConfig& c = f.config;
  EXPECT_FALSE(st::stepPeriod(c, 1.2e-3, f.d));
  EXPECT_EQ(f.d.dt_s, 1.2e-3);
  EXPECT_EQ(f.d.status.timing.late_periods, 0u);
  EXPECT_FALSE(st::stepPeriod(c, 0.5 * (c.late_period_s + c.max_period_s), f.d));
  EXPECT_EQ(f.d.dt_s, 0.5 * (c.late_period_s + c.max_period_s));
  EXPECT_EQ(f.d.status.timing.late_periods, 1u);
  EXPECT_EQ(f.d.status.timing.gaps, 0u);
  EXPECT_TRUE(st::stepPeriod(c, 0.5, f.d)) << "a gap";
  EXPECT_EQ(f.d.dt_s, c.max_period_s) << "a bounded step";
  EXPECT_EQ(f.d.status.timing.period_s, 0.5);
  EXPECT_EQ(f.d.status.timing.period_max_s, 0.5);
  EXPECT_EQ(f.d.status.timing.late_periods, 2u);
  EXPECT_EQ(f.d.status.timing.gaps, 1u);
  EXPECT_FALSE(st::stepPeriod(c, c.tick_s, f.d));
  EXPECT_EQ(f.d.status.timing.period_max_s, 0.5);
}

TEST(ControllerStages, UpdateWorkAboveTheBudgetIsADeadlineMiss) {
  ControllerConfig c;
  hwall::control::TickTiming timing;
  st::noteUpdateWork(c, 0.5 * c.update_work_budget_s, timing);
  EXPECT_EQ(timing.deadline_misses, 0u);
  EXPECT_EQ(timing.update_work_s, 0.5 * c.update_work_budget_s);
  st::noteUpdateWork(c, 2.0 * c.update_work_budget_s, timing);
  EXPECT_EQ(timing.deadline_misses, 1u);
  st::noteUpdateWork(c, kNaN, timing);  // not a measurement
  st::noteUpdateWork(c, -1.0, timing);
  EXPECT_EQ(timing.deadline_misses, 1u);
  EXPECT_EQ(timing.update_work_s, 2.0 * c.update_work_budget_s);
  EXPECT_EQ(timing.update_work_max_s, 2.0 * c.update_work_budget_s);
}

// bench_quick_users seed 14, user 3: the separation monitoring held a late board's path at a few
// percent of its speed under the palm (time scale about 0.05) when a contact began; the stop was
// braked from the path's own 0.5 m/s, its end 90 mm on, and with the hand's hold lifted in
// contact the reference ran there at full speed in HOLD. A contact stops the reference as it
// runs: from its slowed speed, within a few millimetres, never faster.
TEST(ControllerStages, AContactStopsAPathHeldBackForTheHandFromItsSlowedSpeed) {
  Fixture f;
  hwall::model::TickDynamicsSolver solver(rigModel());
  ASSERT_TRUE(st::computeKinematics(f.m, solver, restingAt(home()), f.d.kin));
  const Eigen::Vector3d start(0.6, -0.3, 0.5), goal(0.6, 0.4, 0.5);
  f.d.trajectory.reset(start, 0.0);
  f.d.trajectory.setGoal(goal, 0.0);
  f.d.mode = Mode::kApproach;
  f.d.target_active = true;
  f.d.status.reachable = true;
  f.d.target.p_BaseContact_m = goal;
  for (int i = 0; i < 300; ++i) f.d.trajectory.step(f.config.tick_s);
  const double path_speed_mps = f.d.trajectory.state().vel.head<3>().norm();
  ASSERT_GT(path_speed_mps, 0.3);
  f.d.time_scale = 0.05;  // held back for the hand
  const double running_mps = path_speed_mps * f.d.time_scale;
  ASSERT_LT(running_mps, f.config.contact_moving_speed_mps) << "the jerk-limited stop's case, not the stop at the board";
  const Eigen::Vector3d p_contact = f.d.trajectory.state().pos.head<3>();
  st::detectContact(f.m, 2.0, 2.0 * f.config.contact_threshold_moving_N, 0.0, f.d);
  ASSERT_TRUE(f.d.in_contact);
  EXPECT_EQ(f.d.mode, Mode::kHold);
  double speed_max_mps = 0.0;
  for (int i = 0; i < 1000; ++i) {
    f.d.separation_scale = 1.0;  // in contact the separation monitoring does not hold the path
    f.d.lead_scale = 1.0;
    st::stepReference(f.m, 0.0, f.d);
    speed_max_mps = std::max(speed_max_mps, f.d.ref.V.head<3>().norm());
  }
  EXPECT_TRUE(f.d.trajectory.arrived()) << "stopped";
  EXPECT_LE(speed_max_mps, running_mps * 1.01) << "never faster than it ran at the contact";
  // From 0.015 m/s the jerk-limited brake runs on a few millimetres (from 0.5 m/s: 90 mm).
  EXPECT_LT((f.d.trajectory.state().pos.head<3>() - p_contact).norm(), 0.005);
}

// The release time counts the measured periods, not ticks: at 2 ms periods half the ticks.
TEST(ControllerStages, TheReleaseTimeIsStateTimeNotTicks) {
  Fixture f;
  f.d.trajectory.reset(Eigen::Vector3d(0.8, 0.0, 0.5), 0.0);
  f.d.mode = Mode::kApproach;
  f.d.target_active = true;
  f.d.status.reachable = true;
  st::detectContact(f.m, 2.0, 1.01 * f.config.contact_threshold_N, 0.0, f.d);
  ASSERT_TRUE(f.d.in_contact);
  f.d.dt_s = 2.0 * f.config.tick_s;
  const long ticks = std::lround(f.config.release_time_s / f.d.dt_s);
  for (long i = 0; i < ticks - 1; ++i) st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_TRUE(f.d.in_contact);
  st::detectContact(f.m, 3.0, 0.5 * f.config.release_threshold_N, 0.0, f.d);
  EXPECT_FALSE(f.d.in_contact);
}

}  // namespace
