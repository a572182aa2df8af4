#include "hwall/control/force_estimation.hpp"

#include <Eigen/Eigenvalues>
#include <kdl/chainexternalwrenchestimator.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "hwall/model/robot_dynamics.hpp"

// Sign convention shared by both estimators (derived from the sensors, not assumed):
// a joint torque sensor reads the torque its joint transmits to the child link, so for the
// arm's links (Newton-Euler of the subtree beyond each joint)
//     tau_measured = M(q) qdd + C(q, qdot) qdot + g(q) - J^T F_env,
// where F_env is the wrench the environment exerts on the board (at the panel origin, base
// frame) and J the panel Jacobian with that reference point. Motor friction and damping act
// before the sensor and do not appear. Hence:
// - at rest, J^T F_env = g(q) - tau_measured  (StaticWrenchEstimator);
// - KDL's observer models M qdd + C qdot + g = tau + tau_ext with tau its torque input; fed
//   tau_measured, its tau_ext is J^T F_env and its wrench F_env itself (MomentumObserver).

namespace hwall::control {
namespace {

bool hasSize(const Eigen::Ref<const Eigen::VectorXd>& v, int n) { return v.size() == n; }

Vector6d rotateWrench(const Eigen::Matrix3d& R_AB, const Vector6d& F_B) {
  Vector6d F_A;
  F_A.head<3>() = R_AB * F_B.head<3>();
  F_A.tail<3>() = R_AB * F_B.tail<3>();
  return F_A;
}

void requireConfig(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("MomentumObserverConfig: " + message);
}

void validate(const MomentumObserverConfig& c) {
  requireConfig(std::isfinite(c.sample_frequency_Hz) && c.sample_frequency_Hz > 0.0,
                "sample_frequency_Hz must be > 0 (the controller tick rate, e.g. 1000), got " +
                    std::to_string(c.sample_frequency_Hz));
  // Without the low-pass, the discrete observer's error shrinks by (1 - gain * dt) per tick:
  // monotonically only for gain * dt < 1.
  requireConfig(std::isfinite(c.gain_per_s) && c.gain_per_s > 0.0 && c.gain_per_s < c.sample_frequency_Hz,
                "gain_per_s must be in (0, sample_frequency_Hz) (e.g. 200 for a 5 ms time constant at 1 kHz), got " +
                    std::to_string(c.gain_per_s));
  requireConfig(std::isfinite(c.filter_constant) && c.filter_constant >= 0.0 && c.filter_constant < 1.0,
                "filter_constant must be in [0, 1) (0 = no low-pass), got " + std::to_string(c.filter_constant));
  requireConfig(std::isfinite(c.pinv_eps) && c.pinv_eps > 0.0,
                "pinv_eps must be > 0 (e.g. 1e-5), got " + std::to_string(c.pinv_eps));
  requireConfig(c.pinv_max_iterations > 0,
                "pinv_max_iterations must be > 0 (e.g. 150), got " + std::to_string(c.pinv_max_iterations));
  requireConfig(c.g_Base_m_s2.allFinite(), "g_Base_m_s2 must be finite (e.g. (0, 0, -9.81))");
}

}  // namespace

double normalForce_N(const Eigen::Vector3d& f_Base_N, const Eigen::Isometry3d& X_BasePanel) {
  return -X_BasePanel.linear().col(2).dot(f_Base_N);
}

// ---------------------------------------------------------------------------------------------
// MomentumObserver

struct MomentumObserver::Impl {
  Impl(const hwall::model::RobotModel& m, const MomentumObserverConfig& config)
      : model(m),
        chain(m.sharedChain()),
        observer(*chain, KDL::Vector(config.g_Base_m_s2.x(), config.g_Base_m_s2.y(), config.g_Base_m_s2.z()),
                 config.sample_frequency_Hz, config.gain_per_s, config.filter_constant, config.pinv_eps,
                 config.pinv_max_iterations),
        kinematics(m),
        q(m.numJoints()),
        qdot(m.numJoints()),
        tau(m.numJoints()),
        zeros(m.numJoints()),
        tau_ext(m.numJoints()),
        tau_ext_Nm(Eigen::VectorXd::Zero(m.numJoints())) {}

  bool finiteOfSize(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b) const {
    const int n = model.numJoints();
    return hasSize(a, n) && hasSize(b, n) && a.allFinite() && b.allFinite();
  }

  void restart(const Eigen::Ref<const Eigen::VectorXd>& q_rad, const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) {
    q.data = q_rad;
    qdot.data = qdot_rad_s;
    // KDL differentiates M(q) against the M of its previous call (zero before the first, some
    // old posture after a gap) and setInitialMomentum does not update that memory: the first
    // update would see a huge Mdot * qdot kick. One call at rest (qdot = 0, so that Mdot is
    // multiplied by zero) stores M(q); setInitialMomentum then clears the integral and the
    // filter that call touched and sets the momentum offset M(q) qdot.
    observer.JntToExtWrench(q, zeros, zeros, wrench_Panel);
    observer.setInitialMomentum(q, qdot);
    tau_ext_Nm.setZero();
    estimate = WrenchEstimate{};
    started = true;
  }

  const hwall::model::RobotModel model;  // a copy (shares the chain): the caller's may go
  std::shared_ptr<const KDL::Chain> chain;  // KDL's observer keeps a reference to it
  KDL::ChainExternalWrenchEstimator observer;
  hwall::model::RobotData kinematics;
  KDL::JntArray q, qdot, tau, zeros, tau_ext;
  KDL::Wrench wrench_Panel;
  Eigen::VectorXd tau_ext_Nm;
  WrenchEstimate estimate;
  bool started = false;
};

MomentumObserver::MomentumObserver(const hwall::model::RobotModel& model, const MomentumObserverConfig& config)
    : impl_((validate(config), std::make_unique<Impl>(model, config))) {}

MomentumObserver::~MomentumObserver() = default;

void MomentumObserver::reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                             const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) {
  Impl& d = *impl_;
  if (!d.finiteOfSize(q_rad, qdot_rad_s)) {
    // Not thrown: reset is called from the control loop after a gap. A bad state cannot
    // start the observer, so the next good update() starts it instead.
    d.started = false;
    d.estimate.valid = false;
    return;
  }
  d.restart(q_rad, qdot_rad_s);
}

const WrenchEstimate& MomentumObserver::update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) {
  Impl& d = *impl_;
  if (!d.finiteOfSize(q_rad, qdot_rad_s) || !hasSize(tau_measured_Nm, d.model.numJoints()) ||
      !tau_measured_Nm.allFinite()) {
    d.estimate.valid = false;  // the last estimate's numbers stay, flagged
    return d.estimate;
  }
  if (!d.started) d.restart(q_rad, qdot_rad_s);  // update() before any (good) reset()
  d.q.data = q_rad;
  d.qdot.data = qdot_rad_s;
  d.tau.data = tau_measured_Nm;
  if (d.observer.JntToExtWrench(d.q, d.qdot, d.tau, d.wrench_Panel) < 0) {
    // Only the SVD of J^T can fail here (sizes were checked); the momentum integral was
    // updated consistently before it, so the next tick can still succeed.
    d.estimate.valid = false;
    return d.estimate;
  }
  d.observer.getEstimatedJntTorque(d.tau_ext);
  d.tau_ext_Nm = d.tau_ext.data;

  // KDL gives the wrench at the end-effector (panel) origin but in the panel's axes
  // (it rotates its Jacobian into the tip frame); the header's wrench is in base axes.
  const Eigen::Isometry3d X_BasePanel =
      hwall::model::forwardKinematics(d.model, d.kinematics, q_rad);
  Vector6d F_Panel;
  for (int i = 0; i < 6; ++i) F_Panel[i] = d.wrench_Panel(i);  // force 0-2, torque 3-5
  d.estimate.F_Base = rotateWrench(X_BasePanel.linear(), F_Panel);
  d.estimate.normal_force_N = normalForce_N(d.estimate.F_Base.head<3>(), X_BasePanel);
  d.estimate.valid = true;
  return d.estimate;
}

const Eigen::VectorXd& MomentumObserver::externalJointTorques_Nm() const { return impl_->tau_ext_Nm; }

// ---------------------------------------------------------------------------------------------
// StaticWrenchEstimator

namespace {
const StaticWrenchEstimatorConfig& validated(const StaticWrenchEstimatorConfig& c) {
  using Named = std::pair<const char*, double>;
  for (const auto& [name, value] : {Named{"damp_below_sigma", c.damp_below_sigma}, Named{"max_damping", c.max_damping}}) {
    if (!(std::isfinite(value) && value > 0.0)) {
      throw std::invalid_argument(std::string("StaticWrenchEstimatorConfig.") + name + " = " + std::to_string(value) +
                                  " must be finite and > 0 (default 0.05)");
    }
  }
  return c;
}
}  // namespace

struct StaticWrenchEstimator::Impl {
  Impl(const hwall::model::RobotModel& m, const Eigen::Vector3d& g_Base_m_s2, const StaticWrenchEstimatorConfig& c)
      : model(m),
        config(validated(c)),
        kinematics(m),
        dynamics(m, g_Base_m_s2),
        tau_ext_Nm(Eigen::VectorXd::Zero(m.numJoints())) {}

  const hwall::model::RobotModel model;  // a copy (shares the chain): the caller's may go
  const StaticWrenchEstimatorConfig config;
  hwall::model::RobotData kinematics;
  hwall::model::DynamicsData dynamics;
  Eigen::VectorXd tau_ext_Nm;
  // J's singular values and left vectors, from the 6 x 6 eigenproblem of J J^T: fixed size,
  // so nothing allocates, and a quarter of the cost of a JacobiSVD of the 6 x 7 J.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen_JJt;
  WrenchEstimate estimate;
};

StaticWrenchEstimator::StaticWrenchEstimator(const hwall::model::RobotModel& model,
                                             const Eigen::Vector3d& g_Base_m_s2,
                                             const StaticWrenchEstimatorConfig& config)
    : impl_(std::make_unique<Impl>(model, g_Base_m_s2, config)) {}

StaticWrenchEstimator::~StaticWrenchEstimator() = default;

const WrenchEstimate& StaticWrenchEstimator::update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                                    const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) {
  Impl& d = *impl_;
  const int n = d.model.numJoints();
  if (!hasSize(q_rad, n) || !hasSize(tau_measured_Nm, n) || !q_rad.allFinite() || !tau_measured_Nm.allFinite()) {
    d.estimate.valid = false;  // the last estimate's numbers stay, flagged
    return d.estimate;
  }
  const Eigen::Matrix<double, 6, Eigen::Dynamic>& J = hwall::model::tipJacobian(d.model, d.kinematics, q_rad);
  const Eigen::Isometry3d X_BasePanel = hwall::model::forwardKinematics(d.model, d.kinematics, q_rad);
  return update(J, X_BasePanel, hwall::model::gravityTorques(d.model, d.dynamics, q_rad), tau_measured_Nm);
}

const WrenchEstimate& StaticWrenchEstimator::update(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J,
                                                    const Eigen::Isometry3d& X_BasePanel,
                                                    const Eigen::Ref<const Eigen::VectorXd>& gravity_Nm,
                                                    const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) {
  Impl& d = *impl_;
  const int n = d.model.numJoints();
  if (J.cols() != n || !hasSize(gravity_Nm, n) || !hasSize(tau_measured_Nm, n) || !J.allFinite() ||
      !gravity_Nm.allFinite() || !tau_measured_Nm.allFinite() || !X_BasePanel.matrix().allFinite()) {
    d.estimate.valid = false;
    return d.estimate;
  }
  // J^T F_env = g(q) - tau_measured at rest (see the sign derivation at the top).
  d.tau_ext_Nm = gravity_Nm - tau_measured_Nm;
  // With J = U S V^T: J J^T = U S^2 U^T and pinv(J^T) = U S^-2 U^T J, so
  // F = U diag(1 / (sigma^2 + damping^2)) U^T (J tau_ext).
  Eigen::Matrix<double, 6, 6> JJt;
  JJt.noalias() = J * J.transpose();
  d.eigen_JJt.compute(JJt);
  Vector6d J_tau;
  J_tau.noalias() = J * d.tau_ext_Nm;
  Vector6d coefficients;
  coefficients.noalias() = d.eigen_JJt.eigenvectors().transpose() * J_tau;
  // The damping of StaticWrenchEstimatorConfig (force_estimation.hpp), in squares.
  const double damp_below2 = d.config.damp_below_sigma * d.config.damp_below_sigma;
  const double max_damping2 = d.config.max_damping * d.config.max_damping;
  for (int i = 0; i < 6; ++i) {
    const double sigma2 = std::max(d.eigen_JJt.eigenvalues()[i], 0.0);  // round-off can give -1e-17
    const double damping2 = sigma2 < damp_below2 ? max_damping2 * (1.0 - sigma2 / damp_below2) : 0.0;
    coefficients[i] /= sigma2 + damping2;  // damping2 > 0 whenever sigma2 < damp_below2: never 0 / 0
  }
  d.estimate.F_Base.noalias() = d.eigen_JJt.eigenvectors() * coefficients;
  d.estimate.normal_force_N = normalForce_N(d.estimate.F_Base.head<3>(), X_BasePanel);
  d.estimate.valid = true;
  return d.estimate;
}

}  // namespace hwall::control
