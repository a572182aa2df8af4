#include "hwall/model/robot_dynamics.hpp"

#include <stdexcept>
#include <string>

namespace hwall::model {
namespace {

KDL::Vector toKdl(const Eigen::Vector3d& v) { return KDL::Vector(v.x(), v.y(), v.z()); }

// The size check of every per-tick function, with the message naming the caller.
void checkSize(const RobotModel& model, Eigen::Index got, const char* caller, const char* what) {
  if (got != model.numJoints()) {
    throw std::invalid_argument(std::string(caller) + ": " + what + " has " + std::to_string(got) +
                                " entries but the chain '" + model.baseFrame() + "' -> '" + model.tipFrame() +
                                "' has " + std::to_string(model.numJoints()) + " joints");
  }
}

void checkStatus(int status, const char* caller) {
  // ChainDynParam fails only on sizes (checked before) or a chain changed under it; either is
  // a programming error, not bad input.
  if (status < 0) throw std::runtime_error(std::string(caller) + ": KDL::ChainDynParam failed with error " +
                                           std::to_string(status));
}

}  // namespace

DynamicsData::DynamicsData(const RobotModel& model, const Eigen::Vector3d& g_Base_m_s2)
    : chain_(model.sharedChain()),
      g_Base_m_s2_(g_Base_m_s2),
      solver_(*chain_, toKdl(g_Base_m_s2)),
      q_(chain_->getNrOfJoints()),
      qdot_(chain_->getNrOfJoints()),
      kdl_torque_(chain_->getNrOfJoints()),
      kdl_mass_(chain_->getNrOfJoints()),
      mass_(Eigen::MatrixXd::Zero(model.numJoints(), model.numJoints())),
      gravity_Nm_(Eigen::VectorXd::Zero(model.numJoints())),
      coriolis_Nm_(Eigen::VectorXd::Zero(model.numJoints())) {
  if (!g_Base_m_s2.allFinite()) {
    throw std::invalid_argument("DynamicsData: gravity must be finite (e.g. (0, 0, -9.81) m/s^2 in the base frame)");
  }
}

void DynamicsData::load(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                        const char* caller) {
  if (chain_ != model.sharedChain()) {
    throw std::invalid_argument(std::string(caller) +
                                ": this DynamicsData was made for another RobotModel; make one with "
                                "DynamicsData(model) for each model");
  }
  checkSize(model, q_rad.size(), caller, "q");
  q_.data = q_rad;  // same size: no allocation
}

const Eigen::MatrixXd& massMatrix(const RobotModel& model, DynamicsData& data,
                                  const Eigen::Ref<const Eigen::VectorXd>& q_rad) {
  data.load(model, q_rad, "massMatrix");
  checkStatus(data.solver_.JntToMass(data.q_, data.kdl_mass_), "massMatrix");
  data.mass_ = data.kdl_mass_.data;
  return data.mass_;
}

const Eigen::VectorXd& gravityTorques(const RobotModel& model, DynamicsData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q_rad) {
  data.load(model, q_rad, "gravityTorques");
  checkStatus(data.solver_.JntToGravity(data.q_, data.kdl_torque_), "gravityTorques");
  data.gravity_Nm_ = data.kdl_torque_.data;
  return data.gravity_Nm_;
}

const Eigen::VectorXd& coriolisTorques(const RobotModel& model, DynamicsData& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                       const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s) {
  data.load(model, q_rad, "coriolisTorques");
  checkSize(model, qdot_rad_s.size(), "coriolisTorques", "qdot");
  data.qdot_.data = qdot_rad_s;
  checkStatus(data.solver_.JntToCoriolis(data.q_, data.qdot_, data.kdl_torque_), "coriolisTorques");
  data.coriolis_Nm_ = data.kdl_torque_.data;
  return data.coriolis_Nm_;
}

// ---- TickDynamics -----------------------------------------------------------------------------

void TickDynamics::resize(int n) {
  X_BaseTip = Eigen::Isometry3d::Identity();
  J.setZero(6, n);
  M_kg_m2.setZero(n, n);
  coriolis_Nm.setZero(n);
  gravity_Nm.setZero(n);
}

TickDynamicsSolver::TickDynamicsSolver(const RobotModel& model, const Eigen::Vector3d& g_Base_m_s2)
    : chain_(model.sharedChain()),
      fk_solver_(*chain_),
      jacobian_solver_(*chain_),
      dynamics_solver_(*chain_, toKdl(g_Base_m_s2)),
      q_(chain_->getNrOfJoints()),
      qdot_(chain_->getNrOfJoints()),
      torque_(chain_->getNrOfJoints()),
      mass_(chain_->getNrOfJoints()),
      jacobian_(chain_->getNrOfJoints()) {
  if (!g_Base_m_s2.allFinite()) {
    throw std::invalid_argument(
        "TickDynamicsSolver: gravity must be finite (e.g. (0, 0, -9.81) m/s^2 in the base frame)");
  }
}

bool TickDynamicsSolver::load(const Eigen::Ref<const Eigen::VectorXd>& q_rad) noexcept {
  if (q_rad.size() != q_.rows()) return false;
  q_.data = q_rad;  // same size: no allocation
  return true;
}

bool TickDynamicsSolver::pose(const Eigen::Ref<const Eigen::VectorXd>& q_rad, Eigen::Isometry3d& X_BaseTip) noexcept {
  if (!load(q_rad) || fk_solver_.JntToCart(q_, X_frame_) < 0) return false;
  X_BaseTip.setIdentity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X_BaseTip.linear()(r, c) = X_frame_.M(r, c);
    X_BaseTip.translation()(r) = X_frame_.p(r);
  }
  return true;
}

bool TickDynamicsSolver::compute(const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                 const Eigen::Ref<const Eigen::VectorXd>& qdot_rad_s, TickDynamics& out) noexcept {
  const Eigen::Index n = q_.rows();
  if (qdot_rad_s.size() != n || out.J.cols() != n || out.M_kg_m2.rows() != n || out.M_kg_m2.cols() != n ||
      out.coriolis_Nm.size() != n || out.gravity_Nm.size() != n)
    return false;
  if (!pose(q_rad, out.X_BaseTip)) return false;  // loads q_
  qdot_.data = qdot_rad_s;
  if (jacobian_solver_.JntToJac(q_, jacobian_) < 0) return false;
  out.J = jacobian_.data;
  if (dynamics_solver_.JntToMass(q_, mass_) < 0) return false;
  out.M_kg_m2 = mass_.data;
  if (dynamics_solver_.JntToCoriolis(q_, qdot_, torque_) < 0) return false;
  out.coriolis_Nm = torque_.data;
  if (dynamics_solver_.JntToGravity(q_, torque_) < 0) return false;
  out.gravity_Nm = torque_.data;
  return true;
}

}  // namespace hwall::model
