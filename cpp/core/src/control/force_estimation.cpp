#include "hwall/control/force_estimation.hpp"

#include <Eigen/Eigenvalues>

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
// - the momentum observer models M qdd + C qdot + g = tau + tau_ext with tau its torque
//   input (KDL's convention too); fed tau_measured, its tau_ext is J^T F_env and its wrench
//   F_env itself (MomentumObserver).

namespace hwall::control {
namespace {

bool hasSize(const Eigen::Ref<const Eigen::VectorXd>& v, int n) { return v.size() == n; }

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
  requireConfig(std::isfinite(c.onset_gain_per_s) && c.onset_gain_per_s >= 0.0 && c.onset_gain_per_s < c.sample_frequency_Hz,
                "onset_gain_per_s must be in [0, sample_frequency_Hz) (0 = no onset channel; e.g. 600), got " +
                    std::to_string(c.onset_gain_per_s));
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

bool JacobianSquare::compute(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J) noexcept {
  if (J.cols() == 0 || !J.allFinite()) return false;
  JJt.noalias() = J * J.transpose();
  eigen.compute(JJt);  // fixed 6 x 6: no allocation
  return eigen.info() == Eigen::Success;
}

// ---------------------------------------------------------------------------------------------
// MomentumObserver

struct MomentumObserver::Impl {
  Impl(const hwall::model::RobotModel& m, const MomentumObserverConfig& c)
      : config(c),
        n(m.numJoints()),
        solver(m, c.g_Base_m_s2),
        M_previous(Eigen::MatrixXd::Zero(n, n)),
        p0(Eigen::VectorXd::Zero(n)),
        integral(Eigen::VectorXd::Zero(n)),
        beta(Eigen::VectorXd::Zero(n)),
        r(Eigen::VectorXd::Zero(n)),
        tau_ext_Nm(Eigen::VectorXd::Zero(n)),
        integral_onset(Eigen::VectorXd::Zero(n)),
        r_onset(Eigen::VectorXd::Zero(n)) {
    own_tick.resize(n);
  }

  bool finiteOfSize(const Eigen::Ref<const Eigen::VectorXd>& v) const { return hasSize(v, n) && v.allFinite(); }

  void restart(const Eigen::Ref<const Eigen::MatrixXd>& M, const Eigen::Ref<const Eigen::VectorXd>& qdot) {
    M_previous = M;
    p0.noalias() = M * qdot;
    integral.setZero();
    tau_ext_Nm.setZero();
    integral_onset.setZero();
    r_onset.setZero();
    estimate = WrenchEstimate{};
    started = true;
  }

  const MomentumObserverConfig config;
  const int n;
  hwall::model::TickDynamicsSolver solver;  // for reset(q, qdot) and update(q, qdot, tau) only
  hwall::model::TickDynamics own_tick;
  JacobianSquare own_square;
  Eigen::MatrixXd M_previous;  // M_{k-1}
  Eigen::VectorXd p0, integral, beta, r;
  Eigen::VectorXd tau_ext_Nm;  // rf
  Eigen::VectorXd integral_onset, r_onset;  // the onset channel (onset_gain_per_s)
  Vector6d J_rf = Vector6d::Zero();
  WrenchEstimate estimate;
  bool started = false;
};

MomentumObserver::MomentumObserver(const hwall::model::RobotModel& model, const MomentumObserverConfig& config)
    : impl_((validate(config), std::make_unique<Impl>(model, config))) {}

MomentumObserver::~MomentumObserver() = default;

void MomentumObserver::reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                             const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) noexcept {
  Impl& d = *impl_;
  // Not thrown: reset is called from the control loop after a gap. A bad state cannot start
  // the observer, so the next good update() starts it instead.
  if (!d.finiteOfSize(q_rad) || !d.finiteOfSize(qdot_rad_s) || !d.solver.compute(q_rad, qdot_rad_s, d.own_tick)) {
    d.started = false;
    d.estimate.valid = false;
    return;
  }
  d.restart(d.own_tick.M_kg_m2, qdot_rad_s);
}

void MomentumObserver::reset(const hwall::model::TickDynamics& tick,
                             const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) noexcept {
  Impl& d = *impl_;
  const Eigen::MatrixXd& M_kg_m2 = tick.M_kg_m2;
  if (M_kg_m2.rows() != d.n || M_kg_m2.cols() != d.n || !M_kg_m2.allFinite() || !d.finiteOfSize(qdot_rad_s)) {
    d.started = false;
    d.estimate.valid = false;
    return;
  }
  d.restart(M_kg_m2, qdot_rad_s);
}

const WrenchEstimate& MomentumObserver::update(const hwall::model::TickDynamics& tick, const JacobianSquare& square,
                                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm,
                                               double dt_s) noexcept {
  Impl& d = *impl_;
  const int n = d.n;
  if (!d.finiteOfSize(qdot_rad_s) || !d.finiteOfSize(tau_measured_Nm) || !(std::isfinite(dt_s) && dt_s > 0.0) ||
      tick.M_kg_m2.rows() != n || tick.M_kg_m2.cols() != n || tick.J.cols() != n || !hasSize(tick.coriolis_Nm, n) ||
      !hasSize(tick.gravity_Nm, n) || !tick.M_kg_m2.allFinite() || !tick.coriolis_Nm.allFinite() ||
      !tick.gravity_Nm.allFinite()) {
    d.estimate.valid = false;  // the last estimate's numbers stay, flagged
    return d.estimate;
  }
  if (!d.started) d.restart(tick.M_kg_m2, qdot_rad_s);  // update() before any (good) reset()
  const Eigen::MatrixXd& M = tick.M_kg_m2;
  // beta = tau - g - C qdot + Mdot qdot with Mdot = (M_k - M_{k-1}) / dt (KDL's order of
  // operations, so that the two agree to rounding).
  d.M_previous = (M - d.M_previous) / dt_s;  // Mdot, in M_previous's storage (no allocation)
  d.beta.noalias() = d.M_previous * qdot_rad_s;
  d.beta += tau_measured_Nm - tick.gravity_Nm - tick.coriolis_Nm;
  d.M_previous = M;
  d.integral += (d.beta + d.tau_ext_Nm) * dt_s;
  d.r.noalias() = M * qdot_rad_s;
  d.r = d.config.gain_per_s * (d.r - d.integral - d.p0);
  d.tau_ext_Nm = d.config.filter_constant * d.tau_ext_Nm + (1.0 - d.config.filter_constant) * d.r;
  const bool onset_channel = d.config.onset_gain_per_s > 0.0;
  if (onset_channel) {
    // The onset channel: the same beta and p_0, its own integral, no low-pass.
    d.integral_onset += (d.beta + d.r_onset) * dt_s;
    d.r_onset.noalias() = M * qdot_rad_s;
    d.r_onset = d.config.onset_gain_per_s * (d.r_onset - d.integral_onset - d.p0);
  }

  // pinv(J^T) rf = U diag(1 / sigma^2) U^T J rf over the singular values sigma >= pinv_eps
  // (J = U S V^T, J J^T = U S^2 U^T; KDL drops those below eps the same way).
  d.J_rf.noalias() = tick.J * d.tau_ext_Nm;
  Vector6d coefficients;
  coefficients.noalias() = square.eigen.eigenvectors().transpose() * d.J_rf;
  const double eps2 = d.config.pinv_eps * d.config.pinv_eps;
  for (int i = 0; i < 6; ++i) {
    const double sigma2 = square.eigen.eigenvalues()[i];
    coefficients[i] = sigma2 < eps2 ? 0.0 : coefficients[i] / sigma2;
  }
  d.estimate.F_Base.noalias() = square.eigen.eigenvectors() * coefficients;
  d.estimate.normal_force_N = normalForce_N(d.estimate.F_Base.head<3>(), tick.X_BaseTip);
  d.estimate.onset_normal_force_N = 0.0;
  if (onset_channel) {
    d.J_rf.noalias() = tick.J * d.r_onset;
    coefficients.noalias() = square.eigen.eigenvectors().transpose() * d.J_rf;
    for (int i = 0; i < 6; ++i) {
      const double sigma2 = square.eigen.eigenvalues()[i];
      coefficients[i] = sigma2 < eps2 ? 0.0 : coefficients[i] / sigma2;
    }
    Vector6d F_onset;
    F_onset.noalias() = square.eigen.eigenvectors() * coefficients;
    d.estimate.onset_normal_force_N = normalForce_N(F_onset.head<3>(), tick.X_BaseTip);
  }
  d.estimate.valid = d.estimate.F_Base.allFinite() && std::isfinite(d.estimate.onset_normal_force_N);
  return d.estimate;
}

const WrenchEstimate& MomentumObserver::update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept {
  Impl& d = *impl_;
  if (!d.finiteOfSize(q_rad) || !d.finiteOfSize(qdot_rad_s) || !d.finiteOfSize(tau_measured_Nm) ||
      !d.solver.compute(q_rad, qdot_rad_s, d.own_tick) || !d.own_square.compute(d.own_tick.J)) {
    d.estimate.valid = false;
    return d.estimate;
  }
  return update(d.own_tick, d.own_square, qdot_rad_s, tau_measured_Nm, 1.0 / d.config.sample_frequency_Hz);
}

const Eigen::VectorXd& MomentumObserver::externalJointTorques_Nm() const noexcept { return impl_->tau_ext_Nm; }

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
  // so nothing allocates, and a quarter of the cost of a JacobiSVD of the 6 x 7 J (for the
  // updates not given the controller's).
  JacobianSquare square;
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
                                                    const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept {
  Impl& d = *impl_;
  if (!d.square.compute(J)) {
    d.estimate.valid = false;
    return d.estimate;
  }
  return update(J, d.square, X_BasePanel, gravity_Nm, tau_measured_Nm);
}

const WrenchEstimate& StaticWrenchEstimator::update(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J,
                                                    const JacobianSquare& square, const Eigen::Isometry3d& X_BasePanel,
                                                    const Eigen::Ref<const Eigen::VectorXd>& gravity_Nm,
                                                    const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept {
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
  Vector6d J_tau;
  J_tau.noalias() = J * d.tau_ext_Nm;
  Vector6d coefficients;
  coefficients.noalias() = square.eigen.eigenvectors().transpose() * J_tau;
  // The damping of StaticWrenchEstimatorConfig (force_estimation.hpp), in squares.
  const double damp_below2 = d.config.damp_below_sigma * d.config.damp_below_sigma;
  const double max_damping2 = d.config.max_damping * d.config.max_damping;
  for (int i = 0; i < 6; ++i) {
    const double sigma2 = std::max(square.eigen.eigenvalues()[i], 0.0);  // round-off can give -1e-17
    const double damping2 = sigma2 < damp_below2 ? max_damping2 * (1.0 - sigma2 / damp_below2) : 0.0;
    coefficients[i] /= sigma2 + damping2;  // damping2 > 0 whenever sigma2 < damp_below2: never 0 / 0
  }
  d.estimate.F_Base.noalias() = square.eigen.eigenvectors() * coefficients;
  d.estimate.normal_force_N = normalForce_N(d.estimate.F_Base.head<3>(), X_BasePanel);
  d.estimate.valid = true;
  return d.estimate;
}

}  // namespace hwall::control
