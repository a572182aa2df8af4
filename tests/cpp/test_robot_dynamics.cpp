// hwall::model dynamics (KDL::ChainDynParam on the rig's chain iiwa_link_0 -> panel): the mass
// matrix is symmetric positive definite and, with the gravity and Coriolis torques, equals
// DART's independent dynamics of the same URDF (the simulated rig, cart welded) on random
// postures; the Coriolis torques satisfy the energy identity qdot^T C qdot = qdot^T Mdot qdot / 2;
// bad sizes throw naming the function; the per-tick functions do not allocate.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <cmath>
#include <cstddef>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_world.hpp"

// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::model::coriolisTorques;
using hwall::model::DynamicsData;
using hwall::model::gravityTorques;
using hwall::model::massMatrix;
using hwall::model::RobotModel;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
constexpr int kPostures = 200;

// Uniform in the joint limits (pulled in by 1 % of the range, clear of DART's limit checks).
Eigen::VectorXd randomPosture(const RobotModel& model, std::mt19937_64& rng) {
  Eigen::VectorXd q(model.numJoints());
  for (int j = 0; j < model.numJoints(); ++j) {
    const double lo = model.limits().lower_rad[j], hi = model.limits().upper_rad[j];
    std::uniform_real_distribution<double> u(lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo));
    q[j] = u(rng);
  }
  return q;
}

Eigen::VectorXd randomVelocity(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.5, 1.5);  // rad/s, the iiwa's joints reach 1.7..3.1
  Eigen::VectorXd qdot(n);
  for (int j = 0; j < n; ++j) qdot[j] = u(rng);
  return qdot;
}

// The simulated rig's DART skeleton (root welded: the cart stands on the floor) at (q, qdot).
class DartArm {
 public:
  DartArm() : rig_(config()) {}

  void set(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) {
    const dart::dynamics::SkeletonPtr& skeleton = rig_.skeleton();
    for (int j = 0; j < rig_.numJoints(); ++j) {
      skeleton->setPosition(rig_.armDofIndices()[j], q[j]);
      skeleton->setVelocity(rig_.armDofIndices()[j], qdot[j]);
    }
  }
  // DART's equation of motion is M qdd + C(q, qdot) qdot + g(q) = tau: same split as KDL's.
  Eigen::MatrixXd mass() const { return restrict(rig_.skeleton()->getMassMatrix()); }
  Eigen::VectorXd gravity() const { return restrict(rig_.skeleton()->getGravityForces()); }
  Eigen::VectorXd coriolis() const { return restrict(rig_.skeleton()->getCoriolisForces()); }
  const hwall::sim::RigWorld& rig() const { return rig_; }

 private:
  static hwall::sim::RigWorldConfig config() {
    hwall::sim::RigWorldConfig c;
    c.urdf_path = kRigUrdf;
    return c;
  }
  Eigen::VectorXd restrict(const Eigen::VectorXd& all) const {
    Eigen::VectorXd out(rig_.numJoints());
    for (int j = 0; j < rig_.numJoints(); ++j) out[j] = all[rig_.armDofIndices()[j]];
    return out;
  }
  Eigen::MatrixXd restrict(const Eigen::MatrixXd& all) const {
    Eigen::MatrixXd out(rig_.numJoints(), rig_.numJoints());
    for (int r = 0; r < rig_.numJoints(); ++r) {
      for (int c = 0; c < rig_.numJoints(); ++c) out(r, c) = all(rig_.armDofIndices()[r], rig_.armDofIndices()[c]);
    }
    return out;
  }

  hwall::sim::RigWorld rig_;
};

TEST(RobotDynamics, MassMatrixIsSymmetricPositiveDefinite) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  std::mt19937_64 rng(11);
  for (int k = 0; k < kPostures; ++k) {
    const Eigen::VectorXd q = randomPosture(model, rng);
    const Eigen::MatrixXd M = massMatrix(model, data, q);
    ASSERT_EQ(M.rows(), 7);
    ASSERT_EQ(M.cols(), 7);
    EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M);
    // The lightest inertia is the board and tool about joint 7: well above zero.
    EXPECT_GT(eig.eigenvalues().minCoeff(), 1e-3) << "q = " << q.transpose();
  }
}

TEST(RobotDynamics, EqualsDartsDynamicsOfTheSimulatedRig) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  DartArm dart;
  ASSERT_EQ(dart.rig().jointNames(), model.jointNames());
  // The base (iiwa_link_0) is the world translated up the cart: gravity is the same vector.
  ASSERT_TRUE(dart.rig().skeleton()->getBodyNode("iiwa_link_0")->getWorldTransform().linear().isIdentity(1e-12));
  std::mt19937_64 rng(12);
  double worst_g = 0.0, worst_M = 0.0, worst_c = 0.0, largest_c = 0.0;
  for (int k = 0; k < kPostures; ++k) {
    const Eigen::VectorXd q = randomPosture(model, rng);
    const Eigen::VectorXd qdot = randomVelocity(model.numJoints(), rng);
    dart.set(q, qdot);
    // Relative to the largest term, so that the tolerance is "same model, round-off apart".
    const Eigen::VectorXd g_dart = dart.gravity();
    const Eigen::MatrixXd M_dart = dart.mass();
    const Eigen::VectorXd c_dart = dart.coriolis();
    worst_g = std::max(worst_g, (gravityTorques(model, data, q) - g_dart).cwiseAbs().maxCoeff() /
                                    g_dart.cwiseAbs().maxCoeff());
    worst_M = std::max(worst_M, (massMatrix(model, data, q) - M_dart).cwiseAbs().maxCoeff() /
                                    M_dart.cwiseAbs().maxCoeff());
    worst_c = std::max(worst_c, (coriolisTorques(model, data, q, qdot) - c_dart).cwiseAbs().maxCoeff() /
                                    c_dart.cwiseAbs().maxCoeff());
    largest_c = std::max(largest_c, c_dart.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_g, 1e-9);
  EXPECT_LT(worst_M, 1e-9);
  EXPECT_LT(worst_c, 1e-9);
  EXPECT_GT(largest_c, 0.1);  // the velocities were large enough to test the Coriolis terms
}

TEST(RobotDynamics, CoriolisTorquesDoNoWorkBeyondHalfTheMassMatrixRate) {
  // d/dt (qdot^T M qdot / 2) = qdot^T (tau - g) with qdot^T C qdot = qdot^T Mdot qdot / 2:
  // the Coriolis terms move kinetic energy, they do not create it. Mdot from a central
  // difference of M along qdot; independent of DART.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  std::mt19937_64 rng(13);
  const double h_s = 1e-6;
  for (int k = 0; k < kPostures; ++k) {
    const Eigen::VectorXd q = randomPosture(model, rng);
    const Eigen::VectorXd qdot = randomVelocity(model.numJoints(), rng);
    const Eigen::MatrixXd M_plus = massMatrix(model, data, q + h_s * qdot);
    const Eigen::MatrixXd M_minus = massMatrix(model, data, q - h_s * qdot);
    const Eigen::MatrixXd M_dot = (M_plus - M_minus) / (2.0 * h_s);
    const double expected = 0.5 * qdot.dot(M_dot * qdot);
    const double power = qdot.dot(coriolisTorques(model, data, q, qdot));
    EXPECT_NEAR(power, expected, 1e-6 * (1.0 + std::abs(expected))) << "q = " << q.transpose();
  }
}

TEST(RobotDynamics, GravityTorquesAreTheGradientOfThePotentialEnergy) {
  // V(q) = -sum m_i g . p_com_i, from DART's bodies; g(q) = dV/dq by central differences.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  DartArm dart;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.numJoints());
  auto potential_J = [&](const Eigen::VectorXd& q) {
    dart.set(q, zero);
    double v = 0.0;
    const dart::dynamics::SkeletonPtr& skeleton = dart.rig().skeleton();
    for (std::size_t b = 0; b < skeleton->getNumBodyNodes(); ++b) {
      const dart::dynamics::BodyNode* body = skeleton->getBodyNode(b);
      v -= body->getMass() * data.gravity_Base_m_s2().dot(body->getCOM());
    }
    return v;
  };
  std::mt19937_64 rng(14);
  const double h_rad = 1e-6;
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd q = randomPosture(model, rng);
    const Eigen::VectorXd g = gravityTorques(model, data, q);
    for (int j = 0; j < model.numJoints(); ++j) {
      Eigen::VectorXd dq = Eigen::VectorXd::Zero(model.numJoints());
      dq[j] = h_rad;
      const double gradient = (potential_J(q + dq) - potential_J(q - dq)) / (2.0 * h_rad);
      EXPECT_NEAR(g[j], gradient, 1e-5) << "joint " << j << " at q = " << q.transpose();
    }
  }
}

TEST(RobotDynamics, GravityVectorIsTheOneGiven) {
  // Gravity along -y instead of -z: joint 1 (about z) then carries a gravity torque, which it
  // never does with gravity along its axis.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData down(model), sideways(model, Eigen::Vector3d(0.0, -9.81, 0.0));
  Eigen::VectorXd q(7);
  q << 0.0, 0.5, 0.0, -1.5, 0.0, -0.5, 0.0;
  EXPECT_NEAR(gravityTorques(model, down, q)[0], 0.0, 1e-12);
  EXPECT_GT(std::abs(gravityTorques(model, sideways, q)[0]), 1.0);
  EXPECT_EQ(sideways.gravity_Base_m_s2(), Eigen::Vector3d(0.0, -9.81, 0.0));
  EXPECT_THROW(DynamicsData(model, Eigen::Vector3d(0.0, 0.0, NAN)), std::invalid_argument);
}

void expectInvalidArgument(const std::function<void()>& call, const std::string& function, const std::string& got) {
  try {
    call();
    ADD_FAILURE() << function << " did not throw";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(function), std::string::npos) << message;
    EXPECT_NE(message.find(got), std::string::npos) << message;
    EXPECT_NE(message.find("7 joints"), std::string::npos) << message;
  }
}

TEST(RobotDynamics, WrongSizesThrowNamingTheFunctionAndTheSizes) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  const Eigen::VectorXd q6 = Eigen::VectorXd::Zero(6), q7 = Eigen::VectorXd::Zero(7), q8 = Eigen::VectorXd::Zero(8);
  expectInvalidArgument([&] { massMatrix(model, data, q6); }, "massMatrix", "q has 6 entries");
  expectInvalidArgument([&] { gravityTorques(model, data, q8); }, "gravityTorques", "q has 8 entries");
  expectInvalidArgument([&] { coriolisTorques(model, data, q6, q7); }, "coriolisTorques", "q has 6 entries");
  expectInvalidArgument([&] { coriolisTorques(model, data, q7, q8); }, "coriolisTorques", "qdot has 8 entries");
  // The data of another model (even from the same file) is refused, not misused.
  const RobotModel other = RobotModel::fromUrdfFile(kRigUrdf);
  try {
    gravityTorques(other, data, q7);
    ADD_FAILURE() << "no throw for another model's data";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("another RobotModel"), std::string::npos) << e.what();
  }
  // A failed call leaves the data usable.
  EXPECT_TRUE(gravityTorques(model, data, q7).allFinite());
}

TEST(RobotDynamics, PerTickFunctionsDoNotAllocate) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  DynamicsData data(model);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.3), qdot = Eigen::VectorXd::Constant(7, 0.2);
  double checksum = 0.0;
  g_allocations = 0;
  g_count_allocations = true;
  for (int tick = 0; tick < 1000; ++tick) {
    q[1] = 1e-3 * tick;
    checksum += massMatrix(model, data, q)(1, 2);
    checksum += gravityTorques(model, data, q)[3];
    checksum += coriolisTorques(model, data, q, qdot)[4];
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(std::isfinite(checksum));
  // The counter itself works.
  g_count_allocations = true;
  const DynamicsData another(model);
  g_count_allocations = false;
  EXPECT_GT(g_allocations, 0);
}

// The control tick's one-pass evaluation (TickDynamicsSolver) equals KDL's separate solvers
// (FK, Jacobian, ChainDynParam's M, C qdot and g) at random postures and speeds, and does not
// allocate.
TEST(TickDynamics, OnePassEqualsKdlsSolvers) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  hwall::model::TickDynamicsSolver solver(model);
  hwall::model::TickDynamics tick;
  tick.resize(model.numJoints());
  DynamicsData dynamics(model);
  hwall::model::RobotData kinematics(model);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  double worst_M = 0.0, worst_C = 0.0, worst_g = 0.0, worst_J = 0.0, worst_X = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::VectorXd q(7), qdot(7);
    for (int i = 0; i < 7; ++i) {
      q[i] = 0.9 * unit(rng) * model.limits().upper_rad[i];
      qdot[i] = 1.5 * unit(rng);
    }
    g_allocations = 0;
    g_count_allocations = true;
    const bool ok = solver.compute(q, qdot, tick);
    g_count_allocations = false;
    ASSERT_TRUE(ok);
    EXPECT_EQ(g_allocations, 0);
    worst_M = std::max(worst_M, (tick.M_kg_m2 - massMatrix(model, dynamics, q)).cwiseAbs().maxCoeff());
    worst_C = std::max(worst_C, (tick.coriolis_Nm - coriolisTorques(model, dynamics, q, qdot)).cwiseAbs().maxCoeff());
    worst_g = std::max(worst_g, (tick.gravity_Nm - gravityTorques(model, dynamics, q)).cwiseAbs().maxCoeff());
    worst_J = std::max(worst_J, (tick.J - hwall::model::tipJacobian(model, kinematics, q)).cwiseAbs().maxCoeff());
    worst_X = std::max(worst_X,
                       (tick.X_BaseTip.matrix() - hwall::model::forwardKinematics(model, kinematics, q).matrix())
                           .cwiseAbs()
                           .maxCoeff());
  }
  EXPECT_LT(worst_M, 1e-12);
  EXPECT_LT(worst_C, 1e-11);
  EXPECT_LT(worst_g, 1e-11);
  EXPECT_LT(worst_J, 1e-13);
  EXPECT_LT(worst_X, 1e-13);
  std::printf("one pass vs KDL: M %.2g, C qdot %.2g, g %.2g, J %.2g, X %.2g\n", worst_M, worst_C, worst_g, worst_J,
              worst_X);
  Eigen::VectorXd six = Eigen::VectorXd::Zero(6);
  EXPECT_FALSE(solver.compute(six, six, tick)) << "wrong size: false, no throw";
}

}  // namespace
