// The simulated user: the minimum-jerk profile against its closed form, and the palm's
// spring-damper in a small DART world of its own (a fixed box named board_link as the board):
// a scripted push produces the scripted contact force on the board; a push where no board is
// meets empty air and stops at the travel limit; a reach in air lands on its target with a
// human-like bell-shaped speed; the example scenarios run; the forearm's collision body stops a
// board that slides toward a palm which went through the wall, and stays off a board the palm
// touches.
#include <gtest/gtest.h>

#include <dart/collision/CollisionResult.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/CapsuleShape.hpp>
#include <dart/dynamics/PrismaticJoint.hpp>
#include <dart/dynamics/RevoluteJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/simulation/World.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "hwall/sim/minimum_jerk.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace {

using hwall::sim::SimulatedUser;

// ---- minimum jerk -------------------------------------------------------------------------

TEST(MinimumJerk, EndpointsAtRestAndPeakSpeedAnalytic) {
  const double T = 0.7;
  const auto start = hwall::sim::minimumJerk(0.0, T);
  const auto end = hwall::sim::minimumJerk(T, T);
  EXPECT_DOUBLE_EQ(start.s, 0.0);
  EXPECT_DOUBLE_EQ(end.s, 1.0);
  EXPECT_DOUBLE_EQ(start.ds_dt, 0.0);
  EXPECT_DOUBLE_EQ(end.ds_dt, 0.0);
  // Just inside the ends too (the polynomial, not the clamp): speed ~ 30 tau^2 / T.
  EXPECT_NEAR(hwall::sim::minimumJerk(1e-4, T).ds_dt, 30.0 * std::pow(1e-4 / T, 2) / T, 1e-9);
  EXPECT_NEAR(hwall::sim::minimumJerk(T - 1e-4, T).ds_dt, 30.0 * std::pow(1e-4 / T, 2) / T, 1e-9);
  const double e = 1e-4 / T;  // s'' = 60 tau (1 - tau) (1 - 2 tau) / T^2
  EXPECT_NEAR(hwall::sim::minimumJerk(T - 1e-4, T).d2s_dt2, -60.0 * (1 - e) * e * (1 - 2 * e) / (T * T), 1e-12);
  // Peak at the middle, 1.875 D / T; symmetric; half way at half time.
  const Eigen::Vector3d a(0.1, -0.2, 1.0), b(0.6, 0.1, 1.3);
  const double D = (b - a).norm();
  const auto mid = hwall::sim::minimumJerk<3>(a, b, 0.5 * T, T);
  EXPECT_NEAR(mid.v.norm(), hwall::sim::minimumJerkPeakSpeed(D, T), 1e-12);
  EXPECT_NEAR(mid.v.norm(), 1.875 * D / T, 1e-12);
  EXPECT_NEAR((mid.p - 0.5 * (a + b)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(mid.a.norm(), 0.0, 1e-9);
  double peak = 0.0;
  for (int k = 0; k <= 1000; ++k) peak = std::max(peak, hwall::sim::minimumJerk<3>(a, b, k * T / 1000, T).v.norm());
  EXPECT_NEAR(peak, 1.875 * D / T, 1e-9);
}

TEST(MinimumJerk, DerivativesMatchFiniteDifferences) {
  const double T = 0.55, h = 1e-6;
  for (double t = 0.01; t < T; t += 0.037) {
    const auto m = hwall::sim::minimumJerk(t, T);
    const auto mp = hwall::sim::minimumJerk(t + h, T);
    const auto mm = hwall::sim::minimumJerk(t - h, T);
    EXPECT_NEAR(m.ds_dt, (mp.s - mm.s) / (2 * h), 1e-6) << t;
    EXPECT_NEAR(m.d2s_dt2, (mp.ds_dt - mm.ds_dt) / (2 * h), 1e-4) << t;
  }
}

// ---- palm spring-damper in a DART world ----------------------------------------------------

// A world with a fixed 5 mm board (named like the rig's) whose front face is at x = face_x.
dart::simulation::WorldPtr makeWorld(bool with_board, double face_x = 0.90) {
  auto world = dart::simulation::World::create("test_user");
  world->setTimeStep(1e-3);
  if (with_board) {
    auto skel = dart::dynamics::Skeleton::create("rig");
    auto pair = skel->createJointAndBodyNodePair<dart::dynamics::WeldJoint>(nullptr);
    pair.second->setName("board_link");
    auto shape = std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(0.005, 0.40, 0.30));
    pair.second->createShapeNodeWith<dart::dynamics::VisualAspect, dart::dynamics::CollisionAspect,
                                     dart::dynamics::DynamicsAspect>(shape);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() << face_x - 0.0025, 0.1, 1.25;
    pair.first->setTransformFromParentBodyNode(X);
    world->addSkeleton(skel);
  }
  return world;
}

// Reach to 1 cm behind the board face (the hand aims at the wall), then push with a profile.
const char* kPushScenario = R"(
start: {x_m: 1.35, y_m: 0.0, yaw_deg: 180}
palm: {stiffness_N_per_m: 600, damping_Ns_per_m: 40}
actions:
  - stand: {duration_s: 0.2}
  - reach: {to: [0.89, 0.1, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.7}
  - push: {force_N: [[0.0, 0.0], [0.4, 20.0], [1.4, 20.0], [1.8, 35.0], [2.6, 35.0]], max_travel_m: 0.10}
  - release: {distance_m: 0.15, duration_s: 0.5}
)";

struct PushRun {
  double mean_fx_20 = 0, mean_fx_35 = 0, max_lateral = 0;  // max_lateral: |f_t| / f_n
  int contact_steps_20 = 0, steps_20 = 0;
};

void stepTo(dart::simulation::World& world, SimulatedUser& user, double t_end,
            const std::function<void(const hwall::sim::UserTruth&)>& each = nullptr) {
  while (world.getTime() < t_end - 1e-9) {
    user.preStep(world.getTime());
    world.step();
    user.postStep(world);
    if (each) each(user.truth());
  }
}

TEST(SimulatedUser, PushProducesTheScriptedContactForceOnTheBoard) {
  auto world = makeWorld(true);
  SimulatedUser user(hwall::sim::parseScenarioString(kPushScenario, "push"));
  user.addTo(*world);
  const double push_start = 0.9;
  PushRun run;
  int n20 = 0, n35 = 0;
  stepTo(*world, user, user.scenario().duration_s(), [&](const hwall::sim::UserTruth& truth) {
    const double t = truth.t_s - push_start;
    const bool steady20 = t > 0.9 && t < 1.4;  // 0.5 s after the ramp ends
    const bool steady35 = t > 2.1 && t < 2.6;
    if (steady20) {
      ++run.steps_20;
      run.contact_steps_20 += truth.in_contact;
      run.mean_fx_20 += truth.f_World_onBoard.x();
      ++n20;
    }
    if (steady35) {
      run.mean_fx_35 += truth.f_World_onBoard.x();
      ++n35;
    }
    if (steady20 || steady35) {
      run.max_lateral = std::max(run.max_lateral, truth.f_World_onBoard.tail<2>().norm() / -truth.f_World_onBoard.x());
    }
  });
  run.mean_fx_20 /= n20;
  run.mean_fx_35 /= n35;
  // The palm pushes along -x: the board feels -20 N then -35 N in x, as scripted, 3 %.
  EXPECT_EQ(run.contact_steps_20, run.steps_20);
  EXPECT_NEAR(run.mean_fx_20, -20.0, 0.6);
  EXPECT_NEAR(run.mean_fx_35, -35.0, 1.05);
  // Tangential force: static friction holding the palm where it landed against the lateral
  // spring (the reach lags its target by millimetres); a small fraction of the push.
  EXPECT_LT(run.max_lateral, 0.2);
  // After the release the hand has left the board, and stays off it.
  EXPECT_FALSE(user.truth().in_contact);
  stepTo(*world, user, world->getTime() + 0.5);
  EXPECT_FALSE(user.truth().in_contact);
  EXPECT_NEAR(user.truth().v_WorldPalm.norm(), 0.0, 0.01);
  EXPECT_GT(user.truth().X_WorldPalm.translation().x(), 0.9 + 0.10);
}

TEST(SimulatedUser, TheForearmStaysOffABoardThePalmPushes) {
  auto world = makeWorld(true);
  SimulatedUser user(hwall::sim::parseScenarioString(kPushScenario, "push"));
  user.addTo(*world);
  int palm_steps = 0, forearm_steps = 0;
  stepTo(*world, user, user.scenario().duration_s(), [&](const hwall::sim::UserTruth& truth) {
    palm_steps += truth.in_contact;
    forearm_steps += truth.forearm_on_board;
  });
  EXPECT_GT(palm_steps, 1000);
  EXPECT_EQ(forearm_steps, 0);
}

// A hanging arm is like the rest of the body: a board where the forearm hangs passes through
// it. (The forearm's collision was once switched on its shapes' CollisionAspect, which DART's
// constraint solver ignores: it collided while hanging too, and the robot sweeping past a user
// struck it, bench_haptic_controller's false contact at 0.73 m/s.)
TEST(SimulatedUser, AHangingForearmDoesNotCollide) {
  auto world = dart::simulation::World::create("hanging forearm");
  world->setTimeStep(1e-3);
  SimulatedUser user(hwall::sim::parseScenarioString(R"(
start: {x_m: 1.35, y_m: 0.0, yaw_deg: 180}
actions:
  - stand: {duration_s: 2.0}
)", "hanging"));
  user.addTo(*world);
  stepTo(*world, user, 0.01);
  // A fixed 5 mm board across the hanging forearm's collision body at its middle (normal along
  // the forearm; a thin plate, as DART's FCL meshes a box: a sphere wholly inside one meets no face).
  const Eigen::Isometry3d X_WorldForearm = user.forearmBody()->getWorldTransform();
  auto skel = dart::dynamics::Skeleton::create("rig");
  dart::dynamics::WeldJoint::Properties joint;
  joint.mT_ParentBodyToJoint = X_WorldForearm;
  auto pair = skel->createJointAndBodyNodePair<dart::dynamics::WeldJoint>(nullptr, joint);
  pair.second->setName("board_link");
  pair.second->createShapeNodeWith<dart::dynamics::VisualAspect, dart::dynamics::CollisionAspect,
                                   dart::dynamics::DynamicsAspect>(
      std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(0.3, 0.3, 0.005)));
  world->addSkeleton(skel);
  int forearm_steps = 0, steps = 0;
  stepTo(*world, user, 2.0, [&](const hwall::sim::UserTruth& truth) {
    forearm_steps += truth.forearm_on_board;
    ++steps;
  });
  EXPECT_GT(steps, 1000);
  EXPECT_EQ(forearm_steps, 0) << "the hanging forearm collided with the board";
  // Not pushed out of the box either: it stays where the body is posed.
  EXPECT_LT((user.forearmBody()->getWorldTransform().translation() - X_WorldForearm.translation()).norm(), 0.01);
}

// The palm reaches 1 cm past where a board's face will be and pushes on into empty air (5 cm
// through); then a board (5 mm thick, on a sideways slide driven at 0.1 m/s with at most 15 N,
// like an arm that stops at a collision threshold) comes in from the user's right toward the
// palm. The forearm crosses the board's plane in its way: the board meets it and stops there.
// Before the forearm had a collision body the board slid through it and in front of the whole
// hand (the soak's palm behind the board).
TEST(SimulatedUser, ABoardSlidingTowardAPalmThroughTheWallMeetsTheForearm) {
  constexpr double kNoContact = 1e9;
  auto world = dart::simulation::World::create("forearm");
  world->setTimeStep(1e-3);
  auto skel = dart::dynamics::Skeleton::create("rig");
  dart::dynamics::PrismaticJoint::Properties joint;
  joint.mAxis = Eigen::Vector3d::UnitY();
  joint.mT_ParentBodyToJoint.translation() << 0.90 - 0.0025, 0.1 + 0.45, 1.25;  // 0.45 m out to +y
  auto pair = skel->createJointAndBodyNodePair<dart::dynamics::PrismaticJoint>(nullptr, joint);
  pair.second->setName("board_link");
  auto shape = std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(0.005, 0.40, 0.30));
  pair.second->createShapeNodeWith<dart::dynamics::VisualAspect, dart::dynamics::CollisionAspect,
                                   dart::dynamics::DynamicsAspect>(shape);
  pair.second->setMass(1.0);
  pair.second->setGravityMode(false);
  pair.first->setActuatorType(dart::dynamics::Joint::SERVO);
  pair.first->setForceLowerLimit(0, -15.0);
  pair.first->setForceUpperLimit(0, 15.0);
  world->addSkeleton(skel);
  const char* yaml = R"(
start: {x_m: 1.35, y_m: 0.0, yaw_deg: 180}
palm: {stiffness_N_per_m: 600, damping_Ns_per_m: 40}
actions:
  - stand: {duration_s: 0.2}
  - reach: {to: [0.89, 0.1, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.7}
  - push: {force_N: [[0.0, 0.0], [0.3, 10.0]], max_travel_m: 0.04}
  - hold: {duration_s: 6.0}
)";
  SimulatedUser user(hwall::sim::parseScenarioString(yaml, "through the wall"));
  user.addTo(*world);
  pair.first->setCommand(0, 0.0);
  stepTo(*world, user, 1.5);
  ASSERT_FALSE(user.truth().in_contact);
  ASSERT_LT(user.truth().X_WorldPalm.translation().x(), 0.90 - 0.04) << "the palm did not go through the wall";
  double edge_at_forearm_y = kNoContact;  // the board's leading (-y) edge when the forearm first met it
  double edge_y = 0.0, f_forearm_sum_N = 0.0;
  int f_forearm_n = 0;
  while (world->getTime() < 6.0) {
    pair.first->setCommand(0, -0.1);
    user.preStep(world->getTime());
    world->step();
    user.postStep(*world);
    edge_y = 0.1 + 0.45 + pair.first->getPosition(0) - 0.2;
    if (user.truth().forearm_on_board && edge_at_forearm_y == kNoContact) edge_at_forearm_y = edge_y;
    if (world->getTime() > 5.0) {
      f_forearm_sum_N += user.truth().f_World_forearmOnBoard.y();
      ++f_forearm_n;
    }
  }
  ASSERT_NE(edge_at_forearm_y, kNoContact) << "the board never met the forearm";
  EXPECT_FALSE(user.truth().in_contact);
  // Held there: on by no more than the forearm's give (15 N on the palm's 600 N/m spring, 25 mm)
  // and the round of its outline (the first touch is on its curved side; the wrist's radius,
  // 22 mm), with the drive's 15 N on the forearm (the old forearm let it slide on to the end
  // of its run, 0.17 m past the palm).
  EXPECT_LT(edge_at_forearm_y - edge_y, 0.025 + 0.5 * 0.045);
  EXPECT_GT(f_forearm_sum_N / f_forearm_n, 10.0) << "the forearm does not hold the board back";
  // The wrist is narrower than the palm: the board stops at the wrist, over part of the palm
  // at most (a release then pulls it from behind: the controller's collision reaction yields).
  EXPECT_GT(edge_y, user.truth().X_WorldPalm.translation().y() - 0.5 * 0.085);
}

TEST(SimulatedUser, ContactWrenchAgreesWithThePalmsConstraintImpulse) {
  // Two independent readings of the same contact: DART's per-contact forces (the truth) and
  // the total constraint impulse on the palm body over the step.
  auto world = makeWorld(true);
  SimulatedUser user(hwall::sim::parseScenarioString(kPushScenario, "push"));
  user.addTo(*world);
  stepTo(*world, user, 0.9 + 1.2);
  ASSERT_TRUE(user.truth().in_contact);
  const Eigen::Vector6d impulse = user.palmBody()->getConstraintImpulse();  // body frame, [angular; linear]
  const Eigen::Vector3d f_onPalm = user.palmBody()->getWorldTransform().linear() * impulse.tail<3>() / world->getTimeStep();
  EXPECT_NEAR((f_onPalm + user.truth().f_World_onBoard).norm(), 0.0, 0.05 * 20.0);
  // The centre of pressure lies on the board face, within the palm.
  EXPECT_NEAR(user.truth().p_World_contact.x(), 0.90, 2e-3);
  EXPECT_NEAR(user.truth().p_World_contact.y(), 0.10, 0.05);
  EXPECT_NEAR(user.truth().p_World_contact.z(), 1.25, 0.06);
}

TEST(SimulatedUser, PushIntoEmptyAirStopsAtTheTravelLimit) {
  auto world = makeWorld(false);
  SimulatedUser user(hwall::sim::parseScenarioString(kPushScenario, "push"));
  user.addTo(*world);
  stepTo(*world, user, 0.9 + 1.4);
  EXPECT_FALSE(user.truth().in_contact);
  // Travel limit 0.10 m beyond the reach target, plus the travel spring's give F / k.
  const double expected_x = 0.89 - 0.10 - 20.0 / 600.0;
  EXPECT_NEAR(user.truth().X_WorldPalm.translation().x(), expected_x, 0.01);
  EXPECT_NEAR(user.truth().v_WorldPalm.norm(), 0.0, 0.01);
}

TEST(SimulatedUser, ReachInAirLandsOnTargetWithABellShapedSpeed) {
  const char* yaml = R"(
start: {x_m: 1.4, y_m: 0.0, yaw_deg: 180}
actions:
  - stand: {duration_s: 0.3}
  - reach: {to: [0.95, 0.15, 1.3], palm_normal: [-1, 0, 0], duration_s: 0.6}
  - hold: {duration_s: 0.6}
)";
  auto world = makeWorld(false);
  SimulatedUser user(hwall::sim::parseScenarioString(yaml, "reach"));
  user.addTo(*world);
  stepTo(*world, user, 0.3);
  const Eigen::Vector3d p0 = user.truth().X_WorldPalm.translation();
  double peak = 0.0, t_peak = 0.0;
  stepTo(*world, user, 1.5, [&](const hwall::sim::UserTruth& truth) {
    if (truth.v_WorldPalm.norm() > peak) {
      peak = truth.v_WorldPalm.norm();
      t_peak = truth.t_s;
    }
  });
  const Eigen::Vector3d target(0.95, 0.15, 1.3);
  EXPECT_NEAR((user.truth().X_WorldPalm.translation() - target).norm(), 0.0, 0.005);
  // Palm normal as asked, fingers up.
  EXPECT_NEAR(user.truth().X_WorldPalm.linear().col(2).dot(Eigen::Vector3d(-1, 0, 0)), 1.0, 1e-3);
  EXPECT_NEAR(user.truth().X_WorldPalm.linear().col(1).z(), 1.0, 1e-3);
  // The spring lags the minimum-jerk target a little: the peak is near 1.875 D / T, near mid-reach.
  const double D = (target - p0).norm();
  EXPECT_NEAR(peak, 1.875 * D / 0.6, 0.15 * 1.875 * D / 0.6);
  EXPECT_NEAR(t_peak, 0.3 + 0.3, 0.08);
}

// The forearms the camera sees end at the wrist: the tip of each forearm capsule's cap is the
// middle of its palm box's wrist-side face, and its cylinder starts where the upper arm's
// ends (the elbow). Checked along a reach and at rest, for the active (right) palm and the idle
// (left) one. (The cylinder once ran to the wrist and its cap, the forearm's radius long,
// stuck through the palm: the depth camera saw forearm where the palm is.)
TEST(SimulatedUser, EachForearmCapsuleEndsAtItsWristAndStartsAtItsElbow) {
  const char* yaml = R"(
start: {x_m: 1.4, y_m: 0.0, yaw_deg: 180}
actions:
  - stand: {duration_s: 0.2}
  - reach: {to: [0.95, 0.15, 1.3], palm_normal: [-1, 0, 0], duration_s: 0.6}
  - hold: {duration_s: 0.2}
)";
  auto world = makeWorld(false);
  SimulatedUser user(hwall::sim::parseScenarioString(yaml, "reach"));
  user.addTo(*world);
  const hwall::sim::UserBodyParams& b = user.scenario().body;
  // A capsule's points farthest along its axis either way: its cylinder's ends +- its radius.
  struct Ends {
    Eigen::Vector3d cylinder_lo, cylinder_hi, tip_hi;
  };
  auto ends = [](const dart::dynamics::BodyNode* body) {
    const auto* node = body->getShapeNode(0);
    const auto* c = static_cast<const dart::dynamics::CapsuleShape*>(node->getShape().get());
    const Eigen::Isometry3d X = node->getWorldTransform();
    const Eigen::Vector3d z = X.linear().col(2);
    return Ends{X.translation() - 0.5 * c->getHeight() * z, X.translation() + 0.5 * c->getHeight() * z,
                X.translation() + (0.5 * c->getHeight() + c->getRadius()) * z};
  };
  const auto& body = user.bodySkeleton();
  int checked = 0;
  double max_along_reach_m = 0.0;
  while (world->getTime() < user.scenario().duration_s() - 1e-9) {
    user.preStep(world->getTime());  // poses the body's shapes at the palms as they are now
    for (const bool right : {true, false}) {
      // The wrist: the middle of the palm box's wrist-side face (palm y is along the fingers).
      const Eigen::Isometry3d X_WorldBox = right ? user.palmBody()->getShapeNode(0)->getWorldTransform()
                                                 : body->getBodyNode("user_palm_l")->getShapeNode(0)->getWorldTransform();
      const Eigen::Vector3d wrist = X_WorldBox * Eigen::Vector3d(0.0, -0.5 * b.palm_length_m, 0.0);
      const Ends fore = ends(body->getBodyNode(right ? "user_forearm_r" : "user_forearm_l"));
      const Ends upper = ends(body->getBodyNode(right ? "user_upper_arm_r" : "user_upper_arm_l"));
      ASSERT_LT((fore.tip_hi - wrist).norm(), 1e-9) << (right ? "right" : "left") << " at t " << world->getTime();
      ASSERT_LT((fore.cylinder_lo - upper.cylinder_hi).norm(), 1e-9) << (right ? "right" : "left");
      // The forearm comes to the wrist from the wrist's side (elbow to wrist is toward the
      // fingers): its tip is its farthest point that way, on the box's wrist-side face.
      const Eigen::Vector3d axis_Box = X_WorldBox.linear().transpose() * (fore.tip_hi - fore.cylinder_hi).normalized();
      ASSERT_GT(axis_Box.y(), 0.0) << (right ? "right" : "left");
      ++checked;
    }
    max_along_reach_m = std::max(max_along_reach_m, 1.4 - user.truth().X_WorldPalm.translation().x());
    world->step();
    user.postStep(*world);
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(max_along_reach_m, 0.4);  // the reach happened: the palm went out 0.45 m
}

TEST(SimulatedUser, WalkTurnAndLookMoveTheBodyAndHead) {
  const char* yaml = R"(
start: {x_m: 3.0, y_m: 1.0, yaw_deg: 180}
actions:
  - walk: {to: [2.0, 0.0], speed_mps: 1.4}
  - turn: {yaw_deg: 90, duration_s: 0.5}
  - look: {at: [2.0, 3.0, 0.6], duration_s: 0.4}
)";
  auto world = makeWorld(false);
  SimulatedUser user(hwall::sim::parseScenarioString(yaml, "walk"));
  user.addTo(*world);
  const double walk_T = std::sqrt(2.0) / 1.4;
  EXPECT_NEAR(user.scenario().actions[0].duration_s, walk_T, 1e-12);
  double peak_speed = 0.0;
  Eigen::Vector3d last = user.truth().X_WorldPelvis.translation();
  stepTo(*world, user, user.scenario().duration_s() + 0.01, [&](const hwall::sim::UserTruth& truth) {
    peak_speed = std::max(peak_speed, (truth.X_WorldPelvis.translation() - last).norm() / 1e-3);
    last = truth.X_WorldPelvis.translation();
  });
  EXPECT_NEAR(peak_speed, 1.875 * 1.4, 0.01);
  EXPECT_NEAR((user.truth().X_WorldPelvis.translation() - Eigen::Vector3d(2.0, 0.0, 0.0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(user.truth().X_WorldPelvis.linear().col(0).y(), 1.0, 1e-9);  // facing +y
  // The head looks at the point: its x axis points there (within its pitch limit).
  const Eigen::Vector3d gaze = user.truth().X_WorldHead.linear().col(0);
  const Eigen::Vector3d to = (Eigen::Vector3d(2.0, 3.0, 0.6) - user.truth().X_WorldHead.translation()).normalized();
  EXPECT_NEAR(gaze.dot(to), 1.0, 1e-6);
  // The resting palm walked along with the body.
  EXPECT_NEAR((user.truth().X_WorldPalm.translation() - (user.truth().X_WorldPelvis * user.X_PelvisRestPalm()).translation())
                  .norm(),
              0.0, 0.01);
}

TEST(SimulatedUser, ExampleScenariosRunAndTouchTheBoardWhereItIs) {
  for (const std::string name : {"reach_and_push_wall", "push_door"}) {
    auto world = makeWorld(true, 0.85);
    SimulatedUser user(hwall::sim::parseScenarioFile(std::string(HWALL_SOURCE_DIR) + "/scenarios/" + name + ".yaml"));
    user.addTo(*world);
    int contact_steps = 0;
    double max_force = 0.0;
    stepTo(*world, user, user.scenario().duration_s(), [&](const hwall::sim::UserTruth& truth) {
      contact_steps += truth.in_contact;
      // During push and hold (the touch-down at the end of the reach is a short impact).
      const bool pressing = truth.action == hwall::sim::UserAction::Kind::Push ||
                            truth.action == hwall::sim::UserAction::Kind::Hold;
      if (pressing) max_force = std::max(max_force, truth.f_World_onBoard.norm());
      ASSERT_TRUE(truth.X_WorldPalm.translation().allFinite());
    });
    EXPECT_GT(contact_steps, 500) << name;
    // The wall push stays a push (15 N scripted), not a blow. (The door scenario against a
    // fixed board drives the hand along its arc into the board: large forces by design.)
    if (name == "reach_and_push_wall") {
      EXPECT_LT(max_force, 16.0) << name;
    }
    EXPECT_FALSE(user.truth().in_contact) << name;
  }
}

TEST(SimulatedUser, DoorPushFollowsTheSwingOfAHingedBoard) {
  // A door (a board on a vertical revolving joint with a torsion spring, like the arm's door
  // impedance): the hand pushes it open through the scripted sweep and stays on it.
  auto world = dart::simulation::World::create("door");
  world->setTimeStep(1e-3);
  auto skel = dart::dynamics::Skeleton::create("door");
  dart::dynamics::RevoluteJoint::Properties joint;
  joint.mAxis = Eigen::Vector3d::UnitZ();
  joint.mT_ParentBodyToJoint.translation() << 0.85 - 0.0025, -0.25, 1.2;
  auto pair = skel->createJointAndBodyNodePair<dart::dynamics::RevoluteJoint>(nullptr, joint);
  pair.second->setName("board_link");
  auto shape = std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(0.005, 0.50, 0.30));
  auto* node = pair.second->createShapeNodeWith<dart::dynamics::VisualAspect, dart::dynamics::CollisionAspect,
                                                dart::dynamics::DynamicsAspect>(shape);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << 0.0, 0.25, 0.0;  // the door leaf extends from the hinge to +y
  node->setRelativeTransform(X);
  pair.second->setMass(1.0);
  pair.first->setDampingCoefficient(0, 0.5);
  pair.first->setSpringStiffness(0, 10.0);  // Nm/rad: 5 Nm (15 N at the hand) at 30 deg
  world->addSkeleton(skel);
  skel->setGravity(Eigen::Vector3d::Zero());
  pair.second->setGravityMode(false);

  SimulatedUser user(hwall::sim::parseScenarioFile(std::string(HWALL_SOURCE_DIR) + "/scenarios/push_door.yaml"));
  user.addTo(*world);
  const auto& actions = user.scenario().actions;
  const auto door_it = std::find_if(actions.begin(), actions.end(), [](const hwall::sim::UserAction& a) {
    return a.kind == hwall::sim::UserAction::Kind::PushDoor;
  });
  ASSERT_NE(door_it, actions.end());
  const hwall::sim::UserAction& door = *door_it;
  int steps = 0, contact = 0;
  stepTo(*world, user, door.start_s + door.duration_s, [&](const hwall::sim::UserTruth& truth) {
    if (truth.t_s > door.start_s + 0.3) {
      ++steps;
      contact += truth.in_contact;
    }
  });
  EXPECT_GT(contact, 0.9 * steps);
  // The door opened by about the scripted sweep (it follows the hand; the hand presses on it).
  EXPECT_NEAR(pair.first->getPosition(0), door.sweep_rad, 3.0 * M_PI / 180.0);
  // The door resists with its spring: hand force ~ torque / lever arm, beyond the 12 N pressed.
  const double lever_m = 0.35;
  EXPECT_NEAR(user.truth().f_World_onBoard.norm(), 10.0 * pair.first->getPosition(0) / lever_m, 3.0);
}

}  // namespace

// ---- live commands (SimulatedUser::command: the virtual user of hwall_py/vr) ----------------

hwall::sim::UserAction oneAction(const std::string& yaml) {
  return hwall::sim::parseScenarioString("actions: [" + yaml + "]", "command").actions.front();
}

TEST(SimulatedUser, LiveReachRetargetedMidwayLandsOnTheNewGoalWithoutAJump) {
  auto world = makeWorld(false);
  SimulatedUser user(hwall::sim::parseScenarioString(
      "start: {x_m: 1.35, y_m: 0.0, yaw_deg: 180}\nactions:\n  - stand: {duration_s: 4.0}\n", "live"));
  user.addTo(*world);
  const double end_s = user.scenario().duration_s();
  stepTo(*world, user, 0.2);
  user.command(oneAction("{reach: {to: [0.90, 0.10, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.8}}"),
               world->getTime());
  stepTo(*world, user, 0.6);
  const Eigen::Vector3d before = user.truth().X_WorldPalmTarget.translation();
  // The displayed wall moved 6 cm to the left: a new reach from where the hand is.
  user.command(oneAction("{reach: {to: [0.90, 0.16, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.6}}"),
               world->getTime());
  double jump = 0.0;
  Eigen::Vector3d last = before;
  stepTo(*world, user, 1.6, [&](const hwall::sim::UserTruth& truth) {
    jump = std::max(jump, (truth.X_WorldPalmTarget.translation() - last).norm());
    last = truth.X_WorldPalmTarget.translation();
  });
  EXPECT_LT(jump, 0.01);  // the target moves on from the hand, not from the old goal's end
  EXPECT_NEAR((user.truth().X_WorldPalm.translation() - Eigen::Vector3d(0.90, 0.16, 1.25)).norm(), 0.0, 0.01);
  EXPECT_DOUBLE_EQ(user.scenario().duration_s(), end_s);  // a stand fills the time up to the end
  // A look cut short keeps the head where it was: no jump to the look's goal.
  user.command(oneAction("{look: {at: [0.9, 1.5, 1.6], duration_s: 1.0}}"), world->getTime());
  stepTo(*world, user, 1.8);
  const Eigen::Vector3d gaze = user.truth().X_WorldHead.linear().col(0);
  user.command(oneAction("{stand: {duration_s: 0.5}}"), world->getTime());
  stepTo(*world, user, 1.85);
  EXPECT_LT((user.truth().X_WorldHead.linear().col(0) - gaze).norm(), 0.01);
  // Refused: a walk (its duration is the file's timeline's) and a command past the end.
  EXPECT_THROW(user.command(oneAction("{walk: {to: [1.0, 0.0]}}"), world->getTime()), std::invalid_argument);
  EXPECT_THROW(user.command(oneAction("{stand: {duration_s: 0.5}}"), end_s + 0.1), std::invalid_argument);
}
