// hwall::control force estimation against the simulated rig (hwall::sim::RigWorld, in
// process): the arm holds its home posture by joint PD plus gravity compensation while a
// known force pushes the board at the panel origin; MomentumObserver (KDL's momentum
// observer) and StaticWrenchEstimator (pinv(J^T)(g - tau)) must recover the force, its
// (zero) moment and f_perp, exactly without sensor noise and within what the sensor noise
// explains with it. Pushing into the board gives a positive f_perp. Bad input (NaN, wrong
// size) gives valid == false and leaves the estimators as if it had never come; the observer
// converges after a reset (also one taken while the arm moves); update() does not allocate.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <kdl/chainexternalwrenchestimator.hpp>

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "hwall/control/force_estimation.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_world.hpp"

// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::control::MomentumObserver;
using hwall::control::MomentumObserverConfig;
using hwall::control::normalForce_N;
using hwall::control::StaticWrenchEstimator;
using hwall::control::Vector6d;
using hwall::control::WrenchEstimate;
using hwall::model::RobotModel;

const std::string kRigUrdf = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
constexpr double kDeg = M_PI / 180.0;
constexpr double kSensorNoise_Nm = 0.05;  // the iiwa's torque sensors, as in cpp/testing/hwall/testing/demo_rig.hpp
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::VectorXd homePosture() {
  Eigen::VectorXd q(7);
  q << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  return q * kDeg;
}

hwall::sim::RigWorldConfig rigConfig(double noise_sigma_Nm) {
  hwall::sim::RigWorldConfig config;
  config.urdf_path = kRigUrdf;
  config.q0_rad = homePosture();
  // Friction and damping act on the motor side of the sensors: the estimators must not see them.
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, 0.5);
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 0.2);
  config.torque_sensor.noise_sigma_Nm = noise_sigma_Nm;
  config.seed = 7;
  return config;
}

// The simulated rig with the arm held at a posture by joint PD plus gravity compensation
// (from hwall's dynamics), and a force on the board at the panel origin.
class HeldRig {
 public:
  explicit HeldRig(double noise_sigma_Nm)
      : model_(RobotModel::fromUrdfFile(kRigUrdf)),
        dynamics_(model_),
        kinematics_(model_),
        rig_(rigConfig(noise_sigma_Nm)),
        q_hold_(homePosture()) {
    // The panel origin in board_link (the URDF's board_to_panel joint), from DART itself.
    const dart::dynamics::SkeletonPtr& skeleton = rig_.skeleton();
    p_BoardPanel_m_ = skeleton->getBodyNode("panel")->getTransform(skeleton->getBodyNode("board_link")).translation();
    // Base (iiwa_link_0) = world moved up the cart, same axes: forces are the same vectors.
    EXPECT_TRUE(skeleton->getBodyNode("iiwa_link_0")->getWorldTransform().linear().isIdentity(1e-12));
    kp_ << 1000, 1000, 600, 600, 200, 100, 50;
    kd_ << 60, 60, 30, 30, 6, 4, 2;
  }

  const hwall::sim::RigState& step(const Eigen::Vector3d& f_World_N) {
    const hwall::sim::RigState& s = rig_.state();
    tau_ = hwall::model::gravityTorques(model_, dynamics_, s.q_rad);
    tau_.array() += kp_.array() * (q_hold_ - s.q_rad).array() - kd_.array() * s.qdot_rad_s.array();
    rig_.setJointTorqueCommand(tau_);
    rig_.applyExternalForce("board_link", f_World_N, p_BoardPanel_m_);
    return rig_.step();
  }
  void hold(const Eigen::VectorXd& q_rad) { q_hold_ = q_rad; }

  const hwall::sim::RigState& state() const { return rig_.state(); }
  const RobotModel& model() const { return model_; }
  Eigen::Isometry3d X_BasePanel() { return hwall::model::forwardKinematics(model_, kinematics_, rig_.state().q_rad); }
  Eigen::MatrixXd panelJacobian() { return hwall::model::tipJacobian(model_, kinematics_, rig_.state().q_rad); }

 private:
  RobotModel model_;
  hwall::model::DynamicsData dynamics_;
  hwall::model::RobotData kinematics_;
  hwall::sim::RigWorld rig_;
  Eigen::VectorXd q_hold_;
  Eigen::Matrix<double, 7, 1> kp_, kd_;
  Eigen::VectorXd tau_;
  Eigen::Vector3d p_BoardPanel_m_;
};

// Both estimators, fed each step's state.
struct Estimators {
  explicit Estimators(const RobotModel& model) : observer(model, MomentumObserverConfig{}), fixed(model) {}
  void update(const hwall::sim::RigState& s) {
    from_observer = observer.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    from_static = fixed.update(s.q_rad, s.tau_measured_Nm);
  }
  MomentumObserver observer;
  StaticWrenchEstimator fixed;
  WrenchEstimate from_observer, from_static;
};

// Forces to push with, in the base (= world) axes, from the board's normal n and its up axis.
struct Push {
  const char* name;
  double along_normal_N, along_up_N, along_tangent_N;
};
const std::vector<Push> kPushes = {
    {"straight in, 20 N", -20.0, 0.0, 0.0},
    {"in, down and sideways", -35.0, -8.0, 6.0},
    {"light, 3 N", -3.0, 0.0, 0.0},
    {"pulling out", 10.0, 0.0, -4.0},
};

Eigen::Vector3d pushForce(const Push& push, const Eigen::Isometry3d& X_BasePanel) {
  const Eigen::Matrix3d& R = X_BasePanel.linear();  // columns: tangent x, up y, normal z
  return push.along_normal_N * R.col(2) + push.along_up_N * R.col(1) + push.along_tangent_N * R.col(0);
}

struct Averages {
  Vector6d observer = Vector6d::Zero(), fixed = Vector6d::Zero();
  double observer_normal_N = 0.0, fixed_normal_N = 0.0;
  double fixed_normal_sq = 0.0;  // for the spread of the static estimate
  int count = 0;
  void add(const Estimators& e) {
    observer += e.from_observer.F_Base;
    fixed += e.from_static.F_Base;
    observer_normal_N += e.from_observer.normal_force_N;
    fixed_normal_N += e.from_static.normal_force_N;
    fixed_normal_sq += e.from_static.normal_force_N * e.from_static.normal_force_N;
    ++count;
  }
  Vector6d meanObserver() const { return observer / count; }
  Vector6d meanFixed() const { return fixed / count; }
  double fixedNormalStd() const {
    const double mean = fixed_normal_N / count;
    return std::sqrt(fixed_normal_sq / count - mean * mean);
  }
};

// Applies the push for `settle_s`, then averages both estimates over `average_s` more.
Averages pushAndAverage(HeldRig& rig, Estimators& est, const Eigen::Vector3d& f_World_N, double settle_s,
                        double average_s) {
  for (int k = 0; k < static_cast<int>(settle_s * 1000); ++k) est.update(rig.step(f_World_N));
  Averages averages;
  for (int k = 0; k < static_cast<int>(average_s * 1000); ++k) {
    est.update(rig.step(f_World_N));
    EXPECT_TRUE(est.from_observer.valid);
    EXPECT_TRUE(est.from_static.valid);
    averages.add(est);
  }
  return averages;
}

// Standard deviation of each wrench component and of f_perp of the static estimate from white
// sensor noise sigma: F = P (g - tau) with P = pinv(J^T), so cov F = sigma^2 P P^T.
struct NoiseModel {
  Vector6d wrench_sigma;
  double normal_sigma_N;
};
NoiseModel staticNoise(const Eigen::MatrixXd& J, const Eigen::Isometry3d& X_BasePanel, double sigma_Nm) {
  const Eigen::MatrixXd P = Eigen::MatrixXd(J.transpose()).completeOrthogonalDecomposition().pseudoInverse();
  NoiseModel noise;
  for (int i = 0; i < 6; ++i) noise.wrench_sigma[i] = sigma_Nm * P.row(i).norm();
  noise.normal_sigma_N = sigma_Nm * (X_BasePanel.linear().col(2).transpose() * P.topRows<3>()).norm();
  return noise;
}

Vector6d forceOnly(const Eigen::Vector3d& f) {
  Vector6d F = Vector6d::Zero();
  F.head<3>() = f;
  return F;
}

TEST(ForceEstimation, NormalForceIsThePushAlongMinusTheBoardNormal) {
  for (double yaw_deg : {-45.0, 0.0, 30.0}) {
    const double g = yaw_deg * kDeg;
    Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d n(std::cos(g), std::sin(g), 0.0), t(-std::sin(g), std::cos(g), 0.0), up(0, 0, 1);
    X_BasePanel.linear() << t, up, n;  // columns (t, up, n), as in docs/architecture.md
    X_BasePanel.translation() = Eigen::Vector3d(0.6, 0.1, 0.3);
    EXPECT_NEAR(normalForce_N(-12.0 * n + 5.0 * t - 3.0 * up, X_BasePanel), 12.0, 1e-12);
    EXPECT_NEAR(normalForce_N(4.0 * n, X_BasePanel), -4.0, 1e-12);
    EXPECT_NEAR(normalForce_N(7.0 * t + 2.0 * up, X_BasePanel), 0.0, 1e-12);
  }
}

TEST(ForceEstimation, WithoutSensorNoiseBothRecoverTheAppliedWrenchExactly) {
  HeldRig rig(0.0);
  Estimators est(rig.model());
  est.observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  pushAndAverage(rig, est, Eigen::Vector3d::Zero(), 0.5, 0.0);  // settle the PD
  for (const Push& push : kPushes) {
    SCOPED_TRACE(push.name);
    const Eigen::Vector3d f_World_N = pushForce(push, rig.X_BasePanel());
    const Averages a = pushAndAverage(rig, est, f_World_N, 0.5, 0.1);
    const double true_normal_N = normalForce_N(f_World_N, rig.X_BasePanel());
    // What is left is DART against KDL (round-off) and the last micro-motion of the PD.
    EXPECT_LT((a.meanFixed() - forceOnly(f_World_N)).cwiseAbs().maxCoeff(), 1e-3) << a.meanFixed().transpose();
    EXPECT_LT((a.meanObserver() - forceOnly(f_World_N)).cwiseAbs().maxCoeff(), 1e-3) << a.meanObserver().transpose();
    EXPECT_NEAR(a.fixed_normal_N / a.count, true_normal_N, 1e-3);
    EXPECT_NEAR(a.observer_normal_N / a.count, true_normal_N, 1e-3);
  }
}

TEST(ForceEstimation, WithSensorNoiseBothRecoverTheWrenchWithinWhatTheNoiseExplains) {
  HeldRig rig(kSensorNoise_Nm);
  Estimators est(rig.model());
  est.observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  pushAndAverage(rig, est, Eigen::Vector3d::Zero(), 0.5, 0.0);
  for (const Push& push : kPushes) {
    SCOPED_TRACE(push.name);
    const Eigen::Vector3d f_World_N = pushForce(push, rig.X_BasePanel());
    const Averages a = pushAndAverage(rig, est, f_World_N, 0.6, 0.3);
    const NoiseModel noise = staticNoise(rig.panelJacobian(), rig.X_BasePanel(), kSensorNoise_Nm);
    // A mean of N white samples deviates by sigma / sqrt(N); 5 of those, plus the 1e-3 N the
    // noise-free test allows. The observer low-passes the same noise with unit DC gain, which
    // leaves the spread of a long mean unchanged (the mean keeps only the noise near 0 Hz):
    // the same bound holds for it.
    const double root_n = std::sqrt(static_cast<double>(a.count));
    const Vector6d fixed_bound = 5.0 * noise.wrench_sigma / root_n + Vector6d::Constant(1e-3);
    const Vector6d& observer_bound = fixed_bound;
    const Vector6d truth = forceOnly(f_World_N);
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(a.meanFixed()[i], truth[i], fixed_bound[i]) << "static, row " << i;
      EXPECT_NEAR(a.meanObserver()[i], truth[i], observer_bound[i]) << "observer, row " << i;
    }
    const double true_normal_N = normalForce_N(f_World_N, rig.X_BasePanel());
    EXPECT_NEAR(a.fixed_normal_N / a.count, true_normal_N, 5.0 * noise.normal_sigma_N / root_n + 1e-3);
    EXPECT_NEAR(a.observer_normal_N / a.count, true_normal_N, 5.0 * noise.normal_sigma_N / root_n + 1e-3);
    // The static estimate's spread is the propagated sensor noise: nothing amplifies it or
    // hides it (a sample deviation of N = 300 is within 4 % of sigma at 1 sigma).
    EXPECT_NEAR(a.fixedNormalStd(), noise.normal_sigma_N, 0.25 * noise.normal_sigma_N);
    // And it is small against the 1 N target of the benchmark.
    EXPECT_LT(noise.normal_sigma_N, 0.5);
  }
}

TEST(ForceEstimation, PushingIntoTheBoardGivesPositiveNormalForce) {
  HeldRig rig(kSensorNoise_Nm);
  Estimators est(rig.model());
  est.observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  pushAndAverage(rig, est, Eigen::Vector3d::Zero(), 0.3, 0.0);
  const Eigen::Vector3d n_Base = rig.X_BasePanel().linear().col(2);
  pushAndAverage(rig, est, -15.0 * n_Base, 0.3, 0.0);
  EXPECT_GT(est.from_observer.normal_force_N, 10.0);
  EXPECT_GT(est.from_static.normal_force_N, 10.0);
  pushAndAverage(rig, est, 15.0 * n_Base, 0.3, 0.0);
  EXPECT_LT(est.from_observer.normal_force_N, -10.0);
  EXPECT_LT(est.from_static.normal_force_N, -10.0);
}

TEST(ForceEstimation, BadInputGivesInvalidAndLeavesTheStateAsIfItHadNotCome) {
  HeldRig rig(kSensorNoise_Nm);
  const RobotModel& model = rig.model();
  MomentumObserver observer(model, MomentumObserverConfig{}), twin(model, MomentumObserverConfig{});
  StaticWrenchEstimator fixed(model), fixed_twin(model);
  observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  twin.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  const Eigen::Vector3d f_World_N = -12.0 * rig.X_BasePanel().linear().col(2);

  Eigen::VectorXd with_nan = homePosture(), with_inf = homePosture();
  with_nan[3] = kNaN;
  with_inf[5] = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd six = Eigen::VectorXd::Zero(6), eight = Eigen::VectorXd::Zero(8);
  int bad_updates = 0;
  for (int k = 0; k < 400; ++k) {
    const hwall::sim::RigState& s = rig.step(f_World_N);
    if (k % 37 == 5) {
      // Every kind of bad input, between two good ticks; only `observer` and `fixed` see it.
      const WrenchEstimate before = observer.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
      const WrenchEstimate before_static = fixed.update(s.q_rad, s.tau_measured_Nm);
      twin.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
      fixed_twin.update(s.q_rad, s.tau_measured_Nm);
      // Each result is checked at once: update() returns a reference to one stored estimate.
      auto rejected = [&](const WrenchEstimate& r, const WrenchEstimate& last_good, const char* what) {
        EXPECT_FALSE(r.valid) << what;
        EXPECT_EQ(r.F_Base, last_good.F_Base) << what;  // the last valid numbers, flagged
        ++bad_updates;
      };
      rejected(observer.update(with_nan, s.qdot_rad_s, s.tau_measured_Nm), before, "observer, NaN q");
      rejected(observer.update(s.q_rad, with_inf, s.tau_measured_Nm), before, "observer, inf qdot");
      rejected(observer.update(s.q_rad, s.qdot_rad_s, with_nan), before, "observer, NaN tau");
      rejected(observer.update(six, s.qdot_rad_s, s.tau_measured_Nm), before, "observer, 6 q");
      rejected(observer.update(s.q_rad, eight, s.tau_measured_Nm), before, "observer, 8 qdot");
      rejected(observer.update(s.q_rad, s.qdot_rad_s, six), before, "observer, 6 tau");
      rejected(fixed.update(with_nan, s.tau_measured_Nm), before_static, "static, NaN q");
      rejected(fixed.update(s.q_rad, with_inf), before_static, "static, inf tau");
      rejected(fixed.update(six, s.tau_measured_Nm), before_static, "static, 6 q");
      rejected(fixed.update(s.q_rad, eight), before_static, "static, 8 tau");
      continue;
    }
    const WrenchEstimate& a = observer.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    const WrenchEstimate& b = twin.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    ASSERT_TRUE(a.valid);
    // Bit for bit: the bad input changed nothing inside.
    ASSERT_EQ(a.F_Base, b.F_Base) << "tick " << k;
    ASSERT_EQ(observer.externalJointTorques_Nm(), twin.externalJointTorques_Nm());
    ASSERT_EQ(fixed.update(s.q_rad, s.tau_measured_Nm).F_Base, fixed_twin.update(s.q_rad, s.tau_measured_Nm).F_Base);
  }
  EXPECT_GT(bad_updates, 100);
  // And the estimate is the push (the stream was good apart from the injected ticks).
  EXPECT_NEAR(observer.update(rig.state().q_rad, rig.state().qdot_rad_s, rig.state().tau_measured_Nm).normal_force_N,
              12.0, 1.0);
}

// Runs `ticks` of the rig and the observer; returns the largest |f_perp error| and the last.
std::pair<double, double> followPush(HeldRig& rig, MomentumObserver& observer, const Eigen::Vector3d& f_World_N,
                                     int ticks) {
  double worst_N = 0.0, last_N = 0.0;
  for (int k = 0; k < ticks; ++k) {
    const hwall::sim::RigState& s = rig.step(f_World_N);
    const WrenchEstimate& e = observer.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    EXPECT_TRUE(e.valid);
    last_N = std::abs(e.normal_force_N - normalForce_N(f_World_N, rig.X_BasePanel()));
    worst_N = std::max(worst_N, last_N);
  }
  return {worst_N, last_N};
}

TEST(ForceEstimation, ObserverConvergesAfterResetEvenWhileTheArmMoves) {
  HeldRig rig(kSensorNoise_Nm);
  MomentumObserver observer(rig.model(), MomentumObserverConfig{});
  const double f_N = 18.0;
  const Eigen::Vector3d f_World_N = -f_N * rig.X_BasePanel().linear().col(2);

  // Not reset at all: the first update starts the observer at that state.
  const auto [worst0, last0] = followPush(rig, observer, f_World_N, 300);
  EXPECT_LT(last0, 1.0);
  EXPECT_LT(worst0, f_N + 1.0);

  // Reset at rest while pushing: starts from zero (the force is unknown to it), converges in
  // a few of its 5 ms time constants, and never overshoots the truth by more than the noise.
  observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  const auto [worst1, last1] = followPush(rig, observer, f_World_N, 60);
  EXPECT_LT(last1, 1.0);
  EXPECT_LT(worst1, f_N + 1.0);

  // Reset while the arm swings to another posture: the momentum offset M(q) qdot and the
  // derivative of M(q) start from this state, so there is no kick of gain * M * qdot.
  Eigen::VectorXd q_other = homePosture();
  q_other[0] += 0.3;
  q_other[3] += 0.25;
  rig.hold(q_other);
  for (int k = 0; k < 80; ++k) rig.step(f_World_N);
  ASSERT_GT(rig.state().qdot_rad_s.norm(), 0.3) << "the arm should be moving";
  observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);
  const auto [worst2, last2] = followPush(rig, observer, f_World_N, 60);
  EXPECT_LT(last2, 1.5);
  EXPECT_LT(worst2, f_N + 1.5);

  // A reset with bad input is ignored: the next good update restarts the observer.
  Eigen::VectorXd bad = rig.state().q_rad;
  bad[2] = kNaN;
  observer.reset(bad, rig.state().qdot_rad_s);
  const auto [worst3, last3] = followPush(rig, observer, f_World_N, 300);
  EXPECT_LT(last3, 1.0);
  EXPECT_LT(worst3, f_N + 1.5);
}

TEST(ForceEstimation, AtASingularPostureTheStaticEstimateStaysFiniteAndExplainsTheTorques) {
  // q = 0: the arm stretched straight up, joints 1, 3, 5, 7 on one line: J loses rank and
  // pinv(J^T) has no bound without damping. The estimate must stay finite and still explain
  // the torques it can see (J^T F_estimate = J^T F), with F's invisible part left out.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  hwall::model::RobotData kinematics(model);
  hwall::model::DynamicsData dynamics(model);
  StaticWrenchEstimator fixed(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  const Eigen::MatrixXd J = hwall::model::tipJacobian(model, kinematics, q);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  ASSERT_LT(svd.singularValues()[5], 1e-9) << "q = 0 should be singular";
  Vector6d F;
  F << 5.0, -3.0, -20.0, 0.5, -0.4, 0.2;
  const Eigen::VectorXd tau = hwall::model::gravityTorques(model, dynamics, q) - J.transpose() * F;
  const WrenchEstimate& e = fixed.update(q, tau);
  ASSERT_TRUE(e.valid);
  ASSERT_TRUE(e.F_Base.allFinite());
  EXPECT_LT((J.transpose() * e.F_Base - J.transpose() * F).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(e.F_Base.norm(), F.norm() + 1e-6);  // the invisible direction adds nothing
}

TEST(ForceEstimation, StaticEstimatorsDampingIsItsConfigsAndBadValuesAreNamed) {
  // Near the singular q = 0 the smallest singular value is below damp_below_sigma: the
  // configured damping decides the estimate there; the defaults are the ones it always had.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[1] = 0.02;
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(7, 1.5);
  StaticWrenchEstimator by_default(model), explicit_default(model, Eigen::Vector3d(0.0, 0.0, -9.81), {0.05, 0.05}),
      damped_more(model, Eigen::Vector3d(0.0, 0.0, -9.81), {0.05, 0.5});
  const Vector6d F_default = by_default.update(q, tau).F_Base;
  EXPECT_EQ(explicit_default.update(q, tau).F_Base, F_default);
  EXPECT_GT((damped_more.update(q, tau).F_Base - F_default).norm(), 1e-3);
  for (const hwall::control::StaticWrenchEstimatorConfig& bad :
       {hwall::control::StaticWrenchEstimatorConfig{0.0, 0.05}, {kNaN, 0.05}, {0.05, -1.0}, {0.05, kNaN}}) {
    try {
      StaticWrenchEstimator estimator(model, Eigen::Vector3d(0.0, 0.0, -9.81), bad);
      ADD_FAILURE() << "accepted " << bad.damp_below_sigma << ", " << bad.max_damping;
    } catch (const std::invalid_argument& e) {
      const std::string name = bad.damp_below_sigma > 0.0 ? "max_damping" : "damp_below_sigma";
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

TEST(ForceEstimation, ConfigErrorsNameTheParameter) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  auto message = [&](const MomentumObserverConfig& config) -> std::string {
    try {
      MomentumObserver observer(model, config);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no exception";
  };
  MomentumObserverConfig c;
  c.gain_per_s = 0.0;
  EXPECT_NE(message(c).find("gain_per_s"), std::string::npos) << message(c);
  c = MomentumObserverConfig{};
  c.gain_per_s = 2000.0;  // gain * dt >= 1 at 1 kHz
  EXPECT_NE(message(c).find("gain_per_s"), std::string::npos) << message(c);
  c = MomentumObserverConfig{};
  c.filter_constant = 1.0;
  EXPECT_NE(message(c).find("filter_constant"), std::string::npos) << message(c);
  c = MomentumObserverConfig{};
  c.sample_frequency_Hz = kNaN;
  EXPECT_NE(message(c).find("sample_frequency_Hz"), std::string::npos) << message(c);
  c = MomentumObserverConfig{};
  c.g_Base_m_s2.z() = kNaN;
  EXPECT_NE(message(c).find("g_Base_m_s2"), std::string::npos) << message(c);
  EXPECT_EQ(message(MomentumObserverConfig{}), "no exception");
}

TEST(ForceEstimation, StaticEstimateFromAControllersPiecesEqualsTheOneFromQ) {
  // The controller hands in J, the panel pose and g(q) it has already computed; the estimate
  // must be the one the estimator computes itself, and bad pieces must flag it invalid.
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  hwall::model::RobotData kinematics(model);
  hwall::model::DynamicsData dynamics(model);
  StaticWrenchEstimator from_q(model), from_pieces(model);
  Eigen::VectorXd q = homePosture();
  q[0] = 0.3;
  q[3] -= 0.2;
  Vector6d F;
  F << -12.0, 4.0, 6.0, 0.3, -0.2, 0.1;
  const Eigen::MatrixXd J = hwall::model::tipJacobian(model, kinematics, q);
  const Eigen::Isometry3d X = hwall::model::forwardKinematics(model, kinematics, q);
  const Eigen::VectorXd g = hwall::model::gravityTorques(model, dynamics, q);
  const Eigen::VectorXd tau = g - J.transpose() * F;
  const WrenchEstimate a = from_q.update(q, tau);
  const WrenchEstimate& b = from_pieces.update(J, X, g, tau);
  ASSERT_TRUE(a.valid);
  ASSERT_TRUE(b.valid);
  EXPECT_LT((a.F_Base - b.F_Base).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(a.normal_force_N, b.normal_force_N);
  EXPECT_LT((b.F_Base - F).cwiseAbs().maxCoeff(), 1e-6);

  Eigen::VectorXd g_bad = g;
  g_bad[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(from_pieces.update(J, X, g_bad, tau).valid);
  EXPECT_FALSE(from_pieces.update(J.leftCols(6), X, g.head(6), tau.head(6)).valid);
  EXPECT_TRUE(from_pieces.update(J, X, g, tau).valid);
}

TEST(ForceEstimation, UpdatesDoNotAllocate) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  MomentumObserverConfig with_onset;  // the onset channel on (controller.yaml's), so it is counted too
  with_onset.onset_gain_per_s = 400.0;
  MomentumObserver observer(model, with_onset);
  StaticWrenchEstimator fixed(model);
  hwall::model::TickDynamicsSolver solver(model);
  hwall::model::TickDynamics tick;
  tick.resize(7);
  hwall::control::JacobianSquare square;
  Eigen::VectorXd q = homePosture(), qdot = Eigen::VectorXd::Constant(7, 0.1), tau = Eigen::VectorXd::Constant(7, 2.0);
  double checksum = 0.0;

  g_allocations = 0;
  g_count_allocations = true;
  observer.reset(q, qdot);
  for (int k = 0; k < 1000; ++k) {
    q[2] = 1e-4 * k;
    checksum += fixed.update(q, tau).normal_force_N;
    checksum += observer.update(q, qdot, tau).normal_force_N;
    // The controller's way: the tick's terms once, shared, over a measured period.
    ASSERT_TRUE(solver.compute(q, qdot, tick));
    ASSERT_TRUE(square.compute(tick.J));
    observer.reset(tick, qdot);
    checksum += observer.update(tick, square, qdot, tau, 1e-3 + 1e-6 * (k % 7)).onset_normal_force_N;
    checksum += fixed.update(tick.J, square, tick.X_BaseTip, tick.gravity_Nm, tau).normal_force_N;
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(std::isfinite(checksum));
}

// Our observer against KDL's ChainExternalWrenchEstimator (the reference, kept for this test):
// the same discretisation, so at KDL's constant period the wrench and the joint torques
// agree to rounding along a trajectory that moves every joint (Mdot and Coriolis matter)
// under a changing wrench at the panel (plus a torque offset the observer sees as external).
TEST(ForceEstimation, OurObserverEqualsKdlsEstimatorAlongATrajectory) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  const MomentumObserverConfig c;
  MomentumObserver observer(model, c);
  KDL::ChainExternalWrenchEstimator kdl(model.chain(), KDL::Vector(0, 0, -9.81), c.sample_frequency_Hz, c.gain_per_s,
                                        c.filter_constant, c.pinv_eps, c.pinv_max_iterations);
  hwall::model::TickDynamicsSolver solver(model);
  hwall::model::TickDynamics tick;
  tick.resize(7);
  hwall::control::JacobianSquare square;
  const double dt = 1.0 / c.sample_frequency_Hz;
  Eigen::VectorXd amplitude(7), omega(7);
  amplitude << 0.3, 0.2, 0.4, 0.25, 0.5, 0.3, 0.6;
  omega << 1.1, 2.3, 1.7, 3.1, 2.9, 4.3, 5.0;
  auto stateAt = [&](double t, Eigen::VectorXd& q, Eigen::VectorXd& qdot) {
    q = homePosture() + amplitude.cwiseProduct((omega * t).array().sin().matrix());
    qdot = amplitude.cwiseProduct(omega).cwiseProduct((omega * t).array().cos().matrix());
  };
  Eigen::VectorXd q, qdot;
  stateAt(0.0, q, qdot);
  KDL::JntArray kq(7), kqdot(7), ktau(7), kzero(7), kext(7);
  KDL::Wrench kwrench;
  // KDL's start (as this project used it): one call at rest stores M(q), then the momentum.
  kq.data = q;
  kqdot.data = qdot;
  kdl.JntToExtWrench(kq, kzero, kzero, kwrench);
  kdl.setInitialMomentum(kq, kqdot);
  observer.reset(q, qdot);
  double worst_N = 0.0, worst_Nm = 0.0, largest_N = 0.0;
  for (int k = 1; k <= 3000; ++k) {
    const double t = k * dt;
    stateAt(t, q, qdot);
    ASSERT_TRUE(solver.compute(q, qdot, tick));
    ASSERT_TRUE(square.compute(tick.J));
    // Sensor torques: the rigid-body ones (with an acceleration the observer cannot know)
    // minus J^T F for a wrench that turns and grows, plus an offset.
    Vector6d F;
    F << 20.0 * std::sin(3.0 * t), -10.0 + 5.0 * std::cos(2.0 * t), 15.0 * t, 1.0, -0.5 * std::sin(t), 0.3;
    const Eigen::VectorXd tau = tick.gravity_Nm + tick.coriolis_Nm + 0.5 * tick.M_kg_m2 * qdot - tick.J.transpose() * F;
    const WrenchEstimate& ours = observer.update(tick, square, qdot, tau, dt);
    ASSERT_TRUE(ours.valid) << "tick " << k;
    kq.data = q;
    kqdot.data = qdot;
    ktau.data = tau;
    ASSERT_EQ(kdl.JntToExtWrench(kq, kqdot, ktau, kwrench), 0);
    kdl.getEstimatedJntTorque(kext);
    Vector6d F_kdl_Panel;
    for (int i = 0; i < 6; ++i) F_kdl_Panel[i] = kwrench(i);  // KDL: tip axes
    Vector6d F_kdl;
    F_kdl << tick.X_BaseTip.linear() * F_kdl_Panel.head<3>(), tick.X_BaseTip.linear() * F_kdl_Panel.tail<3>();
    worst_N = std::max(worst_N, (ours.F_Base - F_kdl).cwiseAbs().maxCoeff());
    worst_Nm = std::max(worst_Nm, (observer.externalJointTorques_Nm() - kext.data).cwiseAbs().maxCoeff());
    largest_N = std::max(largest_N, F_kdl.cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst_N, 1e-9);
  EXPECT_LE(worst_Nm, 1e-9);
  EXPECT_GT(largest_N, 10.0) << "the comparison saw a real wrench";
  std::printf("ours vs KDL over 3 s: wrench %.3g, joint torques %.3g (largest wrench component %.1f)\n", worst_N,
              worst_Nm, largest_N);
}

// Over measured periods the observer finds the wrench while the arm accelerates: periods
// that wander from 0.5 to 2 ms (jitter, a lost packet); stepping the same observer by the
// nominal 1 ms instead (what KDL's estimator does) misreads M qdd as an external torque.
TEST(ForceEstimation, OverJitteryPeriodsTheMeasuredPeriodFindsTheWrench) {
  const RobotModel model = RobotModel::fromUrdfFile(kRigUrdf);
  MomentumObserver measured(model, MomentumObserverConfig{}), nominal(model, MomentumObserverConfig{});
  hwall::model::TickDynamicsSolver solver(model);
  hwall::model::TickDynamics tick;
  tick.resize(7);
  hwall::control::JacobianSquare square;
  Eigen::VectorXd amplitude(7), omega(7);
  amplitude << 0.2, 0.15, 0.2, 0.2, 0.3, 0.2, 0.3;
  omega << 2.0, 3.0, 2.5, 3.5, 3.0, 4.0, 4.5;
  auto stateAt = [&](double t, Eigen::VectorXd& q, Eigen::VectorXd& qdot, Eigen::VectorXd& qdd) {
    const Eigen::ArrayXd phase = (omega * t).array();
    q = homePosture() + amplitude.cwiseProduct(phase.sin().matrix());
    qdot = amplitude.cwiseProduct(omega).cwiseProduct(phase.cos().matrix());
    qdd = -amplitude.cwiseProduct(omega).cwiseProduct(omega).cwiseProduct(phase.sin().matrix());
  };
  Vector6d F = Vector6d::Zero();
  F << 0.0, 5.0, -20.0, 0.0, 0.0, 0.0;
  Eigen::VectorXd q, qdot, qdd;
  stateAt(0.0, q, qdot, qdd);
  ASSERT_TRUE(solver.compute(q, qdot, tick));
  measured.reset(tick, qdot);
  nominal.reset(tick, qdot);
  const double periods[] = {0.5e-3, 1e-3, 2e-3, 1.3e-3, 0.7e-3};
  double t = 0.0, worst_measured_N = 0.0, worst_nominal_N = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double dt = periods[k % 5];
    t += dt;
    stateAt(t, q, qdot, qdd);
    ASSERT_TRUE(solver.compute(q, qdot, tick));
    ASSERT_TRUE(square.compute(tick.J));
    const Eigen::VectorXd tau = tick.M_kg_m2 * qdd + tick.coriolis_Nm + tick.gravity_Nm - tick.J.transpose() * F;
    const WrenchEstimate& a = measured.update(tick, square, qdot, tau, dt);
    const WrenchEstimate& b = nominal.update(tick, square, qdot, tau, 1e-3);
    ASSERT_TRUE(a.valid && b.valid);
    if (t < 0.1) continue;  // settled
    worst_measured_N = std::max(worst_measured_N, (a.F_Base - F).head<3>().norm());
    worst_nominal_N = std::max(worst_nominal_N, (b.F_Base - F).head<3>().norm());
  }
  std::printf("largest force error over jittery periods: measured %.3f N, nominal 1 ms %.3f N\n", worst_measured_N,
              worst_nominal_N);
  // The measured period leaves the discretisation's error (backward-difference Mdot,
  // rectangle rule) only.
  EXPECT_LT(worst_measured_N, 0.5);
  EXPECT_GT(worst_nominal_N, 5.0 * worst_measured_N);
}

}  // namespace

namespace {
// The onset channel (MomentumObserverConfig::onset_gain_per_s): the same residual at a higher
// gain and without the low-pass. It leaves the main estimate exactly as it was, is 0 when off,
// follows a push step sooner than the main estimate and converges to the same force.
TEST(ForceEstimation, TheOnsetChannelIsFasterAndLeavesTheMainEstimateAlone) {
  HeldRig rig(0.0);
  MomentumObserverConfig off;
  off.gain_per_s = 200.0;
  MomentumObserverConfig on = off;
  on.onset_gain_per_s = 400.0;
  MomentumObserver without(rig.model(), off), with(rig.model(), on);
  const double f_N = 10.0;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (int k = 0; k < 200; ++k) {
    const hwall::sim::RigState& s = rig.step(zero);
    without.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    with.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
  }
  const Eigen::Vector3d push_World_N = -f_N * rig.X_BasePanel().linear().col(2);
  int main_ticks = -1, onset_ticks = -1;
  for (int k = 0; k < 100; ++k) {
    const hwall::sim::RigState& s = rig.step(push_World_N);
    const WrenchEstimate a = without.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    const WrenchEstimate& b = with.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm);
    ASSERT_TRUE(a.valid && b.valid);
    ASSERT_EQ(a.normal_force_N, b.normal_force_N) << "the onset channel changed the main estimate at tick " << k;
    ASSERT_EQ(a.onset_normal_force_N, 0.0);
    if (main_ticks < 0 && b.normal_force_N > 0.63 * f_N) main_ticks = k;
    if (onset_ticks < 0 && b.onset_normal_force_N > 0.63 * f_N) onset_ticks = k;
  }
  ASSERT_GE(main_ticks, 0);
  ASSERT_GE(onset_ticks, 0);
  EXPECT_LT(onset_ticks, main_ticks);
  const hwall::sim::RigState& s = rig.step(push_World_N);
  EXPECT_NEAR(with.update(s.q_rad, s.qdot_rad_s, s.tau_measured_Nm).onset_normal_force_N, f_N, 0.2);
  // Out of range: named.
  MomentumObserverConfig bad = off;
  bad.onset_gain_per_s = 1000.0;
  EXPECT_THROW(MomentumObserver(rig.model(), bad), std::invalid_argument);
}
}  // namespace
