// External wrench on the board from the joint torque sensors, and f_perp, its push along the
// board normal (the paper's equation 1).
//
// Two estimators, same outputs:
// - MomentumObserver (the main one): the generalised momentum observer (Haddadin, De Luca,
//   Albu-Schaeffer, "Robot Collisions: A Survey on Detection, Isolation, and Identification",
//   IEEE T-RO 33(6), 2017), on the tick's M, C qdot, g and J that the controller has already
//   computed (model::TickDynamics), over the measured period of each tick. Accounts for the
//   arm's own dynamics, so it stays right while the arm moves; first-order response with the
//   configured gain. Its discretisation is KDL::ChainExternalWrenchEstimator's (KDL 1.5.1),
//   so that at a constant period the two agree to rounding (tests/cpp/test_force_estimation.cpp
//   holds them equal to 1e-9 on a trajectory; KDL's is that test's reference only):
//     p_k     = M_k qdot_k
//     beta_k  = tau_k - g_k - (C qdot)_k + (M_k - M_{k-1}) / dt_k qdot_k    (the C^T qdot - g
//               of the continuous observer, since Mdot = C + C^T, with Mdot a backward difference)
//     I_k     = I_{k-1} + (beta_k + rf_{k-1}) dt_k
//     r_k     = K_O (p_k - I_k - p_0)
//     rf_k    = a rf_{k-1} + (1 - a) r_k         (a = filter_constant; KDL's low-pass)
//     F_k     = pinv(J_k^T) rf_k                 (singular values of J below pinv_eps: dropped)
//   KDL computes the last step with an SVD of J^T in the tip frame; the pseudo-inverse is
//   rotation-equivariant, so this one uses the eigen-decomposition of J J^T in the base frame
//   (the one the controller computes once per tick for its damped pseudo-inverse too).
// - StaticWrenchEstimator (the baseline): F = pinv(J^T) (g(q) - tau_measured); right only
//   at rest, no lag. (The sensors read tau_measured = M qdd + C qdot + g - J^T F for the
//   wrench F the environment exerts on the board: force_estimation.cpp derives it.)
// The wrench is the one the environment (the hand) exerts on the board, at the panel origin,
// expressed in the base frame: rows 0-2 force (N), rows 3-5 moment (N m) about the panel
// origin. Both assume the contact acts on the board, i.e. on the chain's tip body.
//
// Lifecycle: construct (allocates), reset(...) at start or after a gap in the state stream,
// then update(...) once per tick: noexcept and allocation-free (tested with the project's
// allocation counter). Inputs with a NaN, of the wrong size or a period that is not finite
// and > 0 give an estimate with valid == false (its numbers: the last valid estimate) and
// leave the internal state untouched; a reset() with such input cannot restart the observer,
// so the next good update() restarts it at its own state (as does an update() before any
// reset()).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <memory>

#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"

namespace hwall::control {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct WrenchEstimate {
  bool valid = false;
  Vector6d F_Base = Vector6d::Zero();  // force N (0-2), moment N m about the panel origin (3-5)
  double normal_force_N = 0.0;         // f_perp = -n . f: positive when pushing into the board
  // The momentum observer's onset channel (MomentumObserverConfig::onset_gain_per_s > 0): f_perp
  // of the same residual at a higher gain and without the low-pass, for the contact's onset
  // only (faster, noisier). 0 while the channel is off; the static estimator leaves it 0.
  double onset_normal_force_N = 0.0;
};

// f_perp of a force on the board: the push along the board normal (panel z axis, pointing at
// the user), positive into the board. -n . f.
double normalForce_N(const Eigen::Vector3d& f_Base_N, const Eigen::Isometry3d& X_BasePanel);

struct MomentumObserverConfig {
  double sample_frequency_Hz = 1000.0;  // the nominal tick rate: the period of update(q, qdot, tau)
  double gain_per_s = 400.0;            // observer bandwidth K_O: ~2.5 ms time constant
  double filter_constant = 0.5;         // low-pass a on the external torque estimate, [0, 1)
  double pinv_eps = 1e-5;               // singular values of J below this are dropped from pinv(J^T)
  int pinv_max_iterations = 150;        // of KDL's SVD (the reference estimator's; ours does not iterate)
  // The onset channel: a second residual on the same beta (same p_0, its own integral) at this
  // gain, with no low-pass; 0 = off. The main estimate (normal_force_N, F_Base) is unchanged
  // by it. First-order lag 1 / onset_gain_per_s instead of 1 / gain_per_s plus the low-pass's
  // a / (1 - a) ticks: on an elastic arm the hand's push first accelerates the link, which the
  // observer sees through the link-side velocity (K^-1 d(tau_J)/dt), so the channel's noise
  // grows with its gain; the controller compares it with its own, higher threshold.
  double onset_gain_per_s = 0.0;
  Eigen::Vector3d g_Base_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81);
};

// J J^T of the panel Jacobian and its eigen-decomposition (J's singular values squared and
// left singular vectors), fixed size: computed once per tick and shared by the observer's
// pseudo-inverse, the static estimator's and the controller's damped one.
struct JacobianSquare {
  // false when J is not 6 x n with n > 0 or not finite.
  bool compute(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J) noexcept;
  Eigen::Matrix<double, 6, 6> JJt = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen;
};

class MomentumObserver {
 public:
  // Throws std::invalid_argument naming a bad config value.
  MomentumObserver(const hwall::model::RobotModel& model, const MomentumObserverConfig& config);
  ~MomentumObserver();
  MomentumObserver(const MomentumObserver&) = delete;
  MomentumObserver& operator=(const MomentumObserver&) = delete;

  // Restart at this state: p_0 = M(q) qdot, integral and filter cleared, M_{k-1} = M(q).
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad, const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) noexcept;
  // The same from the tick's M (the controller's tick terms, at the state's q).
  void reset(const hwall::model::TickDynamics& tick, const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) noexcept;

  // One step over the measured period dt_s (> 0) from the tick's terms at (q, qdot):
  // `tick` (M, C qdot, g, J and the panel pose, model::TickDynamicsSolver), J J^T of the same J
  // (`square`), the joint speeds and the torque sensors (what each joint transmits to its link).
  const WrenchEstimate& update(const hwall::model::TickDynamics& tick, const JacobianSquare& square,
                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm, double dt_s) noexcept;
  // Self-contained: computes the tick's terms itself (its own solver, no allocation) and
  // steps over the nominal period 1 / sample_frequency_Hz.
  const WrenchEstimate& update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept;
  // tau_ext estimate (the filtered rf) of the last update, N m per joint.
  const Eigen::VectorXd& externalJointTorques_Nm() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Damping of the static estimator's pseudo-inverse of J^T near singular postures. sigma are
// J's singular values (units mixed: m for the translation rows, 1 for the rotation rows; at
// the rig's board poses 0.06..2, the smallest falling towards 0 as the arm stretches). Above
// damp_below_sigma they are inverted exactly; below, the damping grows smoothly to
// max_damping at sigma = 0 (damping^2 = max_damping^2 (1 - sigma^2 / damp_below_sigma^2)).
// With max_damping >= damp_below_sigma (the defaults) that bounds the gain from torque
// (noise) to wrench by 1 / damp_below_sigma, 20 N per N m, reached at sigma = damp_below_sigma
// (not 1 / (2 max_damping): that is the bound of a constant damping). Both > 0.
struct StaticWrenchEstimatorConfig {
  double damp_below_sigma = 0.05;
  double max_damping = 0.05;
};

class StaticWrenchEstimator {
 public:
  // Throws std::invalid_argument naming a config value that is not finite and > 0.
  StaticWrenchEstimator(const hwall::model::RobotModel& model,
                        const Eigen::Vector3d& g_Base_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81),
                        const StaticWrenchEstimatorConfig& config = {});
  ~StaticWrenchEstimator();
  StaticWrenchEstimator(const StaticWrenchEstimator&) = delete;
  StaticWrenchEstimator& operator=(const StaticWrenchEstimator&) = delete;

  const WrenchEstimate& update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm);
  // The same from the pieces a controller has already computed at this q: the panel
  // Jacobian J (base frame, panel origin), the panel pose and the gravity torques g(q). Saves
  // their second evaluation per tick; the result equals update(q, tau) for those pieces.
  const WrenchEstimate& update(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J,
                               const Eigen::Isometry3d& X_BasePanel,
                               const Eigen::Ref<const Eigen::VectorXd>& gravity_Nm,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept;
  // The same with J J^T's eigen-decomposition too (`square`, of the same J).
  const WrenchEstimate& update(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& J,
                               const JacobianSquare& square, const Eigen::Isometry3d& X_BasePanel,
                               const Eigen::Ref<const Eigen::VectorXd>& gravity_Nm,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hwall::control
