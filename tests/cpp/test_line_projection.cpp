// hwall::mapbuild::LineProjector on the rig's URDF: what it calls feasible is checked with the
// RobotModel's own KDL solver (frameForwardKinematics, not the projector's chain loop): the
// panel on the line, the board's orientation, s, the limits and the spheres behind the wall;
// a line through a known pose is found from a nearby start and its s reached; an unreachable
// line never is; no allocation per projection; bad settings are refused by name.
// (Against the numpy reference: tests/python/test_line_projection.py.)
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "hwall/mapbuild/line_projection.hpp"
#include "hwall/model/robot_model.hpp"

// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::mapbuild::LineProjectionSettings;
using hwall::mapbuild::LineProjector;
using hwall::mapbuild::LineSphere;
using hwall::mapbuild::LineTarget;
using hwall::mapbuild::ProjectionOptions;
using hwall::mapbuild::ProjectionOutcome;
using hwall::model::RobotData;
using hwall::model::RobotModel;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kTol = LineProjector::kFeasibleTol;

LineProjectionSettings limitsOf(const RobotModel& model, double margin_rad = 0.0) {
  LineProjectionSettings settings;
  settings.lower_rad = model.limits().lower_rad.array() + margin_rad;
  settings.upper_rad = model.limits().upper_rad.array() - margin_rad;
  return settings;
}

// The line constraints at q, computed with the RobotModel's KDL solver.
struct Residuals {
  double plane, height, normal_t, normal_up, x_up, s, normal_n, y_up;
};

Residuals residualsAt(const RobotModel& model, RobotData& data, const Eigen::VectorXd& q, const LineTarget& target) {
  const Eigen::Isometry3d X = hwall::model::forwardKinematics(model, data, q);
  const Eigen::Vector3d n(std::cos(target.yaw_rad), std::sin(target.yaw_rad), 0.0);
  const Eigen::Vector3d t(-std::sin(target.yaw_rad), std::cos(target.yaw_rad), 0.0);
  const Eigen::Vector3d p = X.translation();
  const Eigen::Matrix3d R = X.rotation();
  return {n.dot(p) - target.d_m, p.z() - target.z_m, R.col(2).dot(t), R(2, 2), R(2, 0), t.dot(p),
          R.col(2).dot(n),       R(2, 1)};
}

class LineProjectionTest : public ::testing::Test {
 protected:
  LineProjectionTest() : model_(RobotModel::fromUrdfFile(kRigUrdf)), data_(model_) {}

  // A random line in the paper grid's range and a random start within the limits.
  void randomCase(std::mt19937& rng, Eigen::VectorXd& q, LineTarget& target, bool with_s) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    q.resize(model_.numJoints());
    for (int j = 0; j < model_.numJoints(); ++j) {
      const double lo = model_.limits().lower_rad[j], hi = model_.limits().upper_rad[j];
      q[j] = lo + (hi - lo) * unit(rng);
    }
    target.yaw_rad = (-45.0 + 90.0 * unit(rng)) * kDeg;
    target.d_m = -0.3 + 1.3 * unit(rng);
    target.z_m = -0.3 + 1.3 * unit(rng);
    target.s_m.reset();
    if (with_s) target.s_m = -0.6 + 1.2 * unit(rng);
  }

  void expectFeasible(const Eigen::VectorXd& q, const LineTarget& target, const ProjectionOutcome& outcome,
                      const LineProjectionSettings& settings) {
    const Residuals r = residualsAt(model_, data_, q, target);
    EXPECT_LE(std::abs(r.plane), kTol);
    EXPECT_LE(std::abs(r.height), kTol);
    EXPECT_LE(std::abs(r.normal_t), kTol);
    EXPECT_LE(std::abs(r.normal_up), kTol);
    EXPECT_GT(r.normal_n, 0.0);
    if (!settings.roll_free) {
      EXPECT_LE(std::abs(r.x_up), kTol);
      EXPECT_GT(r.y_up, 0.0);
    }
    EXPECT_NEAR(outcome.s_m, r.s, 1e-12);
    if (target.s_m) {
      EXPECT_LE(std::abs(r.s - *target.s_m), kTol);
    }
    for (int j = 0; j < q.size(); ++j) {
      EXPECT_GE(q[j], settings.lower_rad[j]);
      EXPECT_LE(q[j], settings.upper_rad[j]);
    }
  }

  RobotModel model_;
  RobotData data_;
};

TEST_F(LineProjectionTest, EveryFeasibleOutcomeIsOnItsLineByTheModelsOwnSolver) {
  for (const bool roll_free : {false, true}) {
    for (const bool with_s : {false, true}) {
      LineProjectionSettings settings = limitsOf(model_, 1.0 * kDeg);
      settings.roll_free = roll_free;
      LineProjector projector(model_.sharedChain(), settings);
      std::mt19937 rng(17 + 2 * roll_free + with_s);
      int feasible = 0;
      const int cases = 400;
      for (int k = 0; k < cases; ++k) {
        Eigen::VectorXd q;
        LineTarget target;
        randomCase(rng, q, target, with_s);
        const ProjectionOutcome outcome = projector.project(q, target, ProjectionOptions{12, false, false});
        if (!outcome.feasible) continue;
        ++feasible;
        expectFeasible(q, target, outcome, settings);
      }
      // Random lines in this range are often reachable: the check above must have had work.
      EXPECT_GT(feasible, cases / 20) << "roll_free " << roll_free << " with_s " << with_s;
      EXPECT_LT(feasible, cases) << "roll_free " << roll_free << " with_s " << with_s;
    }
  }
}

TEST_F(LineProjectionTest, FindsTheLineThroughAKnownPoseFromANearbyStartAndWalksAlongIt) {
  // The authors' home pose turned by A1 puts the board on a wall of yaw = A1 (roll fixed).
  Eigen::VectorXd q_home(7);
  q_home << 20 * kDeg, 30 * kDeg, 0, -90 * kDeg, 0, -30 * kDeg, 0;
  const Eigen::Isometry3d X = hwall::model::forwardKinematics(model_, data_, q_home);
  const Eigen::Vector3d z_P = X.rotation().col(2);
  ASSERT_LT(std::abs(z_P.z()), 1e-12);
  LineTarget target;
  target.yaw_rad = std::atan2(z_P.y(), z_P.x());
  const Eigen::Vector3d n(std::cos(target.yaw_rad), std::sin(target.yaw_rad), 0.0);
  const Eigen::Vector3d t(-n.y(), n.x(), 0.0);
  target.d_m = n.dot(X.translation());
  target.z_m = X.translation().z();
  const double s_home = t.dot(X.translation());
  const LineProjectionSettings settings = limitsOf(model_);
  LineProjector projector(model_.sharedChain(), settings);

  Eigen::VectorXd q = q_home;
  ProjectionOutcome outcome = projector.project(q, target, ProjectionOptions{10, false, false});
  ASSERT_TRUE(outcome.feasible);
  EXPECT_NEAR(outcome.s_m, s_home, 1e-9);
  EXPECT_LT((q - q_home).norm(), 1e-9);  // already there: at most a rounding step

  // A start 0.05 rad off in every joint, with s fixed 3 cm along the line (a walk's step).
  q = q_home.array() + 0.05;
  target.s_m = s_home + 0.03;
  outcome = projector.project(q, target, ProjectionOptions{8, false, true});
  ASSERT_TRUE(outcome.feasible);
  expectFeasible(q, target, outcome, settings);
  EXPECT_NEAR(outcome.s_m, s_home + 0.03, kTol);
}

TEST_F(LineProjectionTest, AnUnreachableLineIsNeverFeasibleAndLocalStartsGiveUp) {
  LineProjector projector(model_.sharedChain(), limitsOf(model_));
  std::mt19937 rng(3);
  for (int k = 0; k < 100; ++k) {
    Eigen::VectorXd q;
    LineTarget target;
    randomCase(rng, q, target, false);
    target.d_m = 2.5;  // beyond the arm's reach (about 1.3 m from the shoulder)
    EXPECT_FALSE(projector.project(q, target, ProjectionOptions{12, false, false}).feasible);
    EXPECT_FALSE(projector.project(q, target, ProjectionOptions{12, false, true}).feasible);
  }
}

TEST_F(LineProjectionTest, StartsAreClippedToTheLimitsAndNonFiniteStartsAreNotFeasible) {
  const LineProjectionSettings settings = limitsOf(model_, 5.0 * kDeg);
  LineProjector projector(model_.sharedChain(), settings);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 10.0);
  LineTarget target{0.0, 0.5, 0.3, std::nullopt};
  projector.project(q, target, ProjectionOptions{0, false, false});
  EXPECT_TRUE(q.isApprox(settings.upper_rad));
  q.setZero();
  q[2] = std::nan("");
  const ProjectionOutcome outcome = projector.project(q, target, ProjectionOptions{10, false, false});
  EXPECT_FALSE(outcome.feasible);
}

TEST_F(LineProjectionTest, KeepBehindTheWallHoldsEverySphereBehindThePlane) {
  // Spheres on the forearm and the wrist links, centred on the link frames.
  LineProjectionSettings settings = limitsOf(model_);
  settings.behind_wall_margin_m = 0.05;
  const double radius_m = 0.07;
  for (const char* link : {"iiwa_link_4", "iiwa_link_5", "iiwa_link_6"}) {
    settings.spheres.push_back({model_.frameIndex(link), Eigen::Vector3d::Zero(), radius_m});
  }
  LineProjector projector(model_.sharedChain(), settings);
  LineProjectionSettings no_wall = limitsOf(model_);
  LineProjector free_projector(model_.sharedChain(), no_wall);
  std::mt19937 rng(29);
  // The spheres' worst distance past the wall's limit (> 0: some sphere is in front).
  auto worstSphere = [&](const Eigen::VectorXd& q, const LineTarget& target) {
    const Eigen::Vector3d n(std::cos(target.yaw_rad), std::sin(target.yaw_rad), 0.0);
    double worst = -1.0;
    for (const LineSphere& sphere : settings.spheres) {
      const Eigen::Vector3d c = hwall::model::frameForwardKinematics(model_, data_, q, sphere.frame).translation();
      worst = std::max(worst, n.dot(c) + sphere.radius_m - (target.d_m - *settings.behind_wall_margin_m));
    }
    return worst;
  };
  int feasible = 0, through_the_wall_without_it = 0, active = 0;
  for (int k = 0; k < 400; ++k) {
    Eigen::VectorXd q0;
    LineTarget target;
    randomCase(rng, q0, target, false);
    target.d_m += 0.3;
    Eigen::VectorXd q_free = q0;
    if (free_projector.project(q_free, target, ProjectionOptions{12, false, false}).feasible) {
      through_the_wall_without_it += worstSphere(q_free, target) > 1e-6;
    }
    Eigen::VectorXd q = q0;
    const ProjectionOutcome outcome = projector.project(q, target, ProjectionOptions{12, false, false});
    if (!outcome.feasible) continue;
    ++feasible;
    expectFeasible(q, target, outcome, settings);
    const double worst = worstSphere(q, target);
    EXPECT_LE(worst, kTol);
    active += worst > -1e-6;  // a sphere held at the wall: its row was active
  }
  EXPECT_GT(feasible, 10);
  // Without the rule the same starts often end with a sphere in front of the wall: the rule had work.
  EXPECT_GT(through_the_wall_without_it, 0);
  EXPECT_GT(active, 0);
}

TEST_F(LineProjectionTest, AProjectionDoesNotAllocate) {
  LineProjectionSettings settings = limitsOf(model_);
  settings.behind_wall_margin_m = 0.05;
  settings.spheres.push_back({model_.frameIndex("iiwa_link_5"), Eigen::Vector3d::Zero(), 0.07});
  LineProjector projector(model_.sharedChain(), settings);
  std::mt19937 rng(1);
  Eigen::VectorXd q;
  LineTarget target;
  randomCase(rng, q, target, true);
  g_allocations = 0;
  g_count_allocations = true;
  projector.project(q, target, ProjectionOptions{12, false, false});
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
}

TEST_F(LineProjectionTest, BadSettingsAreRefusedByName) {
  auto message = [&](LineProjectionSettings settings) -> std::string {
    try {
      LineProjector projector(model_.sharedChain(), std::move(settings));
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  LineProjectionSettings wrong_size = limitsOf(model_);
  wrong_size.lower_rad.conservativeResize(6);
  EXPECT_NE(message(wrong_size).find("moving joints"), std::string::npos);
  LineProjectionSettings swapped = limitsOf(model_);
  std::swap(swapped.lower_rad, swapped.upper_rad);
  EXPECT_NE(message(swapped).find("is not below upper limit"), std::string::npos);
  LineProjectionSettings bad_frame = limitsOf(model_);
  bad_frame.behind_wall_margin_m = 0.05;
  bad_frame.spheres.push_back({99, Eigen::Vector3d::Zero(), 0.1});
  EXPECT_NE(message(bad_frame).find("not a chain frame index"), std::string::npos);
  LineProjectionSettings bad_margin = limitsOf(model_);
  bad_margin.behind_wall_margin_m = std::nan("");
  EXPECT_NE(message(bad_margin).find("margin is not finite"), std::string::npos);
  LineProjector projector(model_.sharedChain(), limitsOf(model_));
  Eigen::VectorXd short_q = Eigen::VectorXd::Zero(6);
  EXPECT_THROW(projector.project(short_q, LineTarget{}, ProjectionOptions{}), std::invalid_argument);
}

}  // namespace
