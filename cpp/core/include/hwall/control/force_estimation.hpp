// External wrench on the board from the joint torque sensors, and f_perp, its push along the
// board normal (the paper's equation 1).
//
// Two estimators, same inputs and outputs:
// - MomentumObserver (the main one): KDL::ChainExternalWrenchEstimator, a generalised
//   momentum observer. Accounts for the arm's own dynamics (inertia, Coriolis, gravity), so
//   it stays right while the arm moves; first-order response with the configured gain.
// - StaticWrenchEstimator (the baseline): F = pinv(J^T) (g(q) - tau_measured); right only
//   at rest, no lag. (The sensors read tau_measured = M qdd + C qdot + g - J^T F for the
//   wrench F the environment exerts on the board: force_estimation.cpp derives it.)
// The wrench is the one the environment (the hand) exerts on the board, at the panel origin,
// expressed in the base frame: rows 0-2 force (N), rows 3-5 moment (N m) about the panel
// origin. Both assume the contact acts on the board, i.e. on the chain's tip body.
//
// Lifecycle: construct (allocates), reset(q, qdot) at start or after a gap in the state
// stream, then update(...) once per tick (no allocation, except that KDL 1.5.1's
// JntToExtWrench itself makes 3 small Eigen temporaries per call, inside the observer).
// Inputs with a NaN, or of the wrong size, give an estimate with valid == false (its
// numbers: the last valid estimate) and leave the internal state untouched; a reset() with
// such input cannot restart the observer, so the next good update() restarts it at its own
// state (as does an update() before any reset()).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>

#include "hwall/model/robot_model.hpp"

namespace hwall::control {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct WrenchEstimate {
  bool valid = false;
  Vector6d F_Base = Vector6d::Zero();  // force N (0-2), moment N m about the panel origin (3-5)
  double normal_force_N = 0.0;         // f_perp = -n . f: positive when pushing into the board
};

// f_perp of a force on the board: the push along the board normal (panel z axis, pointing at
// the user), positive into the board. -n . f.
double normalForce_N(const Eigen::Vector3d& f_Base_N, const Eigen::Isometry3d& X_BasePanel);

struct MomentumObserverConfig {
  double sample_frequency_Hz = 1000.0;  // the controller tick rate
  double gain_per_s = 400.0;            // observer bandwidth: ~2.5 ms time constant
  double filter_constant = 0.5;         // KDL's low-pass on its external torque estimate [0, 1)
  double pinv_eps = 1e-5;               // KDL's SVD threshold for the Jacobian inverse
  int pinv_max_iterations = 150;
  Eigen::Vector3d g_Base_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81);
};

class MomentumObserver {
 public:
  MomentumObserver(const hwall::model::RobotModel& model, const MomentumObserverConfig& config);
  ~MomentumObserver();
  MomentumObserver(const MomentumObserver&) = delete;
  MomentumObserver& operator=(const MomentumObserver&) = delete;

  void reset(const Eigen::Ref<const Eigen::VectorXd>& q_rad, const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s);
  // tau_measured_Nm: the joint torque sensors (what each joint transmits to its link).
  const WrenchEstimate& update(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                               const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm);
  // tau_ext estimate of the last update, N m per joint.
  const Eigen::VectorXd& externalJointTorques_Nm() const;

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
                               const Eigen::Ref<const Eigen::VectorXd>& tau_measured_Nm);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hwall::control
