// Rigid-body dynamics of the RobotModel's chain (base -> panel) with KDL::ChainDynParam:
// joint-space mass matrix M(q), Coriolis/centrifugal torques C(q, qdot) qdot and gravity
// torques g(q), with the URDF's inertias (board and tool included).
//
// Same split as RobotData: DynamicsData holds the solver and the buffers, allocated once in
// its constructor, so that the per-tick functions below do not allocate. One per thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include <memory>

#include "hwall/model/robot_model.hpp"

namespace hwall::model {

class DynamicsData {
 public:
  // g_Base_m_s2: gravity in the model's base frame (iiwa_link_0 stands upright on the cart:
  // (0, 0, -9.81)).
  explicit DynamicsData(const RobotModel& model,
                        const Eigen::Vector3d& g_Base_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81));
  DynamicsData(const DynamicsData&) = delete;
  DynamicsData& operator=(const DynamicsData&) = delete;

  const Eigen::Vector3d& gravity_Base_m_s2() const { return g_Base_m_s2_; }

 private:
  friend const Eigen::MatrixXd& massMatrix(const RobotModel&, DynamicsData&,
                                           const Eigen::Ref<const Eigen::VectorXd>&);
  friend const Eigen::VectorXd& gravityTorques(const RobotModel&, DynamicsData&,
                                               const Eigen::Ref<const Eigen::VectorXd>&);
  friend const Eigen::VectorXd& coriolisTorques(const RobotModel&, DynamicsData&,
                                                const Eigen::Ref<const Eigen::VectorXd>&,
                                                const Eigen::Ref<const Eigen::VectorXd>&);
  void load(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q_rad, const char* caller);

  std::shared_ptr<const KDL::Chain> chain_;
  Eigen::Vector3d g_Base_m_s2_;
  KDL::ChainDynParam solver_;
  KDL::JntArray q_, qdot_, kdl_torque_;
  KDL::JntSpaceInertiaMatrix kdl_mass_;
  Eigen::MatrixXd mass_;
  Eigen::VectorXd gravity_Nm_;
  Eigen::VectorXd coriolis_Nm_;
};

// Each returns a reference into `data`, overwritten by the next call of the same function.
// Throws std::invalid_argument if a vector does not have model.numJoints() entries or `data`
// belongs to another model (checks, not allocation: safe in the loop with valid input).
const Eigen::MatrixXd& massMatrix(const RobotModel& model, DynamicsData& data,
                                  const Eigen::Ref<const Eigen::VectorXd>& q_rad);  // kg m^2
const Eigen::VectorXd& gravityTorques(const RobotModel& model, DynamicsData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q_rad);  // N m
// C(q, qdot) qdot, N m.
const Eigen::VectorXd& coriolisTorques(const RobotModel& model, DynamicsData& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                       const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s);

// The rigid-body terms of one control tick at the state's (q, qdot), each computed once and
// shared by everything in the tick that needs them (the control law, the SAFE_STOP hold, the
// momentum observer, the static estimator): KDL's FK, tip Jacobian, mass matrix, Coriolis and
// gravity torques.
struct TickDynamics {
  void resize(int num_joints);  // every matrix and vector, once (no allocation afterwards)

  Eigen::Isometry3d X_BaseTip = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;  // tip Jacobian, base frame, tip origin
  Eigen::MatrixXd M_kg_m2;                     // M(q)
  Eigen::VectorXd coriolis_Nm;                 // C(q, qdot) qdot
  Eigen::VectorXd gravity_Nm;                  // g(q)
};

// Computes TickDynamics without throwing or allocating (the control loop's version of
// forwardKinematics, tipJacobian, massMatrix, coriolisTorques and gravityTorques, which throw
// on a wrong size). One per thread; construction allocates.
class TickDynamicsSolver {
 public:
  explicit TickDynamicsSolver(const RobotModel& model,
                              const Eigen::Vector3d& g_Base_m_s2 = Eigen::Vector3d(0.0, 0.0, -9.81));
  ~TickDynamicsSolver();
  TickDynamicsSolver(const TickDynamicsSolver&) = delete;
  TickDynamicsSolver& operator=(const TickDynamicsSolver&) = delete;

  // All of `out` at (q, qdot). false, with `out` partly written, when q, qdot or `out` do not
  // have one value per joint (resize it first) or a KDL solver fails.
  bool compute(const Eigen::Ref<const Eigen::VectorXd>& q_rad, const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s,
               TickDynamics& out) noexcept;
  // The tip pose only; false on a wrong size.
  bool pose(const Eigen::Ref<const Eigen::VectorXd>& q_rad, Eigen::Isometry3d& X_BaseTip) noexcept;
  int numJoints() const { return static_cast<int>(q_.rows()); }

 private:
  bool load(const Eigen::Ref<const Eigen::VectorXd>& q_rad) noexcept;

  std::shared_ptr<const KDL::Chain> chain_;
  KDL::ChainFkSolverPos_recursive fk_solver_;
  KDL::ChainJntToJacSolver jacobian_solver_;
  KDL::ChainDynParam dynamics_solver_;
  KDL::JntArray q_, qdot_, torque_;
  KDL::JntSpaceInertiaMatrix mass_;
  KDL::Jacobian jacobian_;
  KDL::Frame X_frame_;
  // The chain's segments as plain tables, and the one-pass evaluation's workspace
  // (robot_dynamics.cpp).
  struct Tables;
  std::unique_ptr<Tables> tables_;
};

}  // namespace hwall::model
