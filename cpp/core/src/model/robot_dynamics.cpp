#include "hwall/model/robot_dynamics.hpp"

#include <stdexcept>
#include <string>
#include <vector>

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
      jacobian_(chain_->getNrOfJoints()),
      tables_(std::make_unique<Tables>(*chain_, g_Base_m_s2)) {
  if (!g_Base_m_s2.allFinite()) {
    throw std::invalid_argument(
        "TickDynamicsSolver: gravity must be finite (e.g. (0, 0, -9.81) m/s^2 in the base frame)");
  }
}

// One pass over the chain for everything of TickDynamics (KDL's FK, Jacobian, ChainDynParam's
// CRBA and two RNE passes each walk the segments again; together they were most of the
// controller's tick). Base-frame vectors throughout:
// - forward: each segment's pose T_s = T_{s-1} pose_s(q) (KDL's Segment::pose), its joint's
//   axis a_j and a point o_j on it, its centre of mass c_s and inertia I_s about it;
// - J: [a_j x (p_tip - o_j); a_j];
// - g: g_j = a_j . ((h - m o_j) x (-g_vec)) over the subtree's mass m and first moment h;
// - C qdot: Newton-Euler with qdd = 0 and no gravity: omega, alpha and the acceleration of
//   each segment's origin forward, F = m a_c and N = I alpha + omega x I omega, then
//   tau_j = a_j . (sum (N + c x F) - o_j x sum F) over the subtree;
// - M: sum over bodies of m J_v^T J_v + J_w^T I J_w (J_v col j = a_j x (c - o_j), J_w col j = a_j).
// Only for chains of revolute (and fixed) joints with unit scale and no offset; any other
// chain uses KDL's solvers. test_robot_dynamics holds both equal.
struct TickDynamicsSolver::Tables {
  struct Segment {
    int joint = -1;                            // index into q, -1: fixed
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();    // in the frame before the joint
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // a point of the axis, same frame
    double mass_kg = 0.0;
    Eigen::Vector3d com = Eigen::Vector3d::Zero();     // in the segment's tip frame
    Eigen::Matrix3d inertia_com = Eigen::Matrix3d::Zero();  // about the com, tip frame axes
  };
  bool supported = true;
  std::vector<Segment> segments;
  // Workspace, per segment.
  std::vector<Eigen::Vector3d> a, o, c, p;
  std::vector<Eigen::Matrix3d> R, I;
  Eigen::Vector3d g_Base = Eigen::Vector3d::Zero();

  Tables(const KDL::Chain& chain, const Eigen::Vector3d& g) : g_Base(g) {
    int joint = 0;
    for (unsigned k = 0; k < chain.getNrOfSegments(); ++k) {
      const KDL::Segment& seg = chain.getSegment(k);
      const KDL::Joint& jt = seg.getJoint();
      Segment t;
      if (jt.getType() != KDL::Joint::None) {
        const bool revolute = jt.getType() == KDL::Joint::RotAxis || jt.getType() == KDL::Joint::RotX ||
                              jt.getType() == KDL::Joint::RotY || jt.getType() == KDL::Joint::RotZ;
        // Unit scale, no offset: what the URDF parser makes (pose(q) turns by q about the
        // axis through JointOrigin(), the child frame's origin).
        supported = supported && revolute &&
                    KDL::Equal(jt.pose(0.0), KDL::Frame(jt.JointOrigin()), 1e-12) &&
                    KDL::Equal(jt.pose(1.0).M, KDL::Rotation::Rot(jt.JointAxis(), 1.0), 1e-12);
        t.joint = joint++;
        const KDL::Vector axis = jt.JointAxis(), origin = jt.JointOrigin();
        t.axis = Eigen::Vector3d(axis.x(), axis.y(), axis.z());
        t.origin = Eigen::Vector3d(origin.x(), origin.y(), origin.z());
      }
      const KDL::RigidBodyInertia& rbi = seg.getInertia();
      t.mass_kg = rbi.getMass();
      const KDL::Vector cog = rbi.getCOG();
      t.com = Eigen::Vector3d(cog.x(), cog.y(), cog.z());
      // KDL stores the rotational inertia about the tip frame's origin: back to the com.
      const KDL::RotationalInertia I_origin = rbi.getRotationalInertia();
      Eigen::Matrix3d Io;
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q) Io(r, q) = I_origin.data[3 * r + q];
      t.inertia_com = Io - t.mass_kg * (t.com.squaredNorm() * Eigen::Matrix3d::Identity() - t.com * t.com.transpose());
      segments.push_back(t);
    }
    const std::size_t n = segments.size();
    a.resize(n);
    o.resize(n);
    c.resize(n);
    p.resize(n);
    R.resize(n);
    I.resize(n);
    force_.resize(n);
    moment_.resize(n);
  }

  // Everything of `out` in one pass; qd: joint speeds.
  void compute(const KDL::Chain& chain, const KDL::JntArray& q, const Eigen::Ref<const Eigen::VectorXd>& qd,
               TickDynamics& out) {
    const std::size_t S = segments.size();
    KDL::Frame T = KDL::Frame::Identity();
    for (std::size_t s = 0; s < S; ++s) {
      const Segment& t = segments[s];
      Eigen::Matrix3d R_prev;
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) R_prev(r, k) = T.M(r, k);
      const Eigen::Vector3d p_prev(T.p.x(), T.p.y(), T.p.z());
      if (t.joint >= 0) {
        a[s] = R_prev * t.axis;
        o[s] = p_prev + R_prev * t.origin;
      } else {
        a[s].setZero();
        o[s] = p_prev;
      }
      T = T * chain.getSegment(static_cast<unsigned>(s)).pose(t.joint >= 0 ? q(t.joint) : 0.0);
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) R[s](r, k) = T.M(r, k);
      p[s] = Eigen::Vector3d(T.p.x(), T.p.y(), T.p.z());
      c[s] = p[s] + R[s] * t.com;
      I[s].noalias() = R[s] * t.inertia_com * R[s].transpose();
    }
    out.X_BaseTip.setIdentity();
    out.X_BaseTip.linear() = R[S - 1];
    out.X_BaseTip.translation() = p[S - 1];
    const Eigen::Vector3d& p_tip = p[S - 1];
    for (std::size_t s = 0; s < S; ++s) {
      const int j = segments[s].joint;
      if (j < 0) continue;
      out.J.col(j).head<3>() = a[s].cross(p_tip - o[s]);
      out.J.col(j).tail<3>() = a[s];
    }

    // Newton-Euler forward (qdd = 0, no gravity), gravity and the mass matrix's sums.
    Eigen::Vector3d omega = Eigen::Vector3d::Zero(), alpha = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_prev = Eigen::Vector3d::Zero(), p_prev = Eigen::Vector3d::Zero();
    out.M_kg_m2.setZero();
    Eigen::Vector3d force_sum = Eigen::Vector3d::Zero(), moment_sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d h_sum = Eigen::Vector3d::Zero();
    double m_sum = 0.0;
    for (std::size_t s = 0; s < S; ++s) {
      const Segment& t = segments[s];
      const Eigen::Vector3d w_joint = t.joint >= 0 ? Eigen::Vector3d(a[s] * qd[t.joint]) : Eigen::Vector3d::Zero();
      const Eigen::Vector3d r_o = o[s] - p_prev;
      const Eigen::Vector3d acc_o = acc_prev + alpha.cross(r_o) + omega.cross(omega.cross(r_o));
      const Eigen::Vector3d alpha_s = alpha + omega.cross(w_joint);
      const Eigen::Vector3d omega_s = omega + w_joint;
      const Eigen::Vector3d r_p = p[s] - o[s];
      const Eigen::Vector3d acc_p = acc_o + alpha_s.cross(r_p) + omega_s.cross(omega_s.cross(r_p));
      const Eigen::Vector3d r_c = c[s] - p[s];
      const Eigen::Vector3d acc_c = acc_p + alpha_s.cross(r_c) + omega_s.cross(omega_s.cross(r_c));
      // The segment's force and its moment about the base origin, summed from the tip below.
      force_[s] = t.mass_kg * acc_c;
      moment_[s] = I[s] * alpha_s + omega_s.cross(I[s] * omega_s) + c[s].cross(force_[s]);
      omega = omega_s;
      alpha = alpha_s;
      acc_prev = acc_p;
      p_prev = p[s];
    }
    for (std::size_t s = S; s-- > 0;) {
      const Segment& t = segments[s];
      force_sum += force_[s];
      moment_sum += moment_[s];
      m_sum += t.mass_kg;
      h_sum += t.mass_kg * c[s];
      if (t.joint < 0) continue;
      out.coriolis_Nm[t.joint] = a[s].dot(moment_sum - o[s].cross(force_sum));
      out.gravity_Nm[t.joint] = a[s].dot((h_sum - m_sum * o[s]).cross(-g_Base));
    }
    // M = sum over bodies of m Jv^T Jv + Jw^T I Jw, over the body's ancestor joints.
    for (std::size_t b = 0; b < S; ++b) {
      const double m = segments[b].mass_kg;
      if (m == 0.0 && I[b].isZero(0.0)) continue;
      for (std::size_t s = 0; s <= b; ++s) {
        const int i = segments[s].joint;
        if (i < 0) continue;
        const Eigen::Vector3d vi = a[s].cross(c[b] - o[s]);
        const Eigen::Vector3d Ia = I[b] * a[s];
        for (std::size_t u = s; u <= b; ++u) {
          const int j = segments[u].joint;
          if (j < 0) continue;
          const double value = m * vi.dot(a[u].cross(c[b] - o[u])) + Ia.dot(a[u]);
          out.M_kg_m2(i, j) += value;
          if (j != i) out.M_kg_m2(j, i) += value;
        }
      }
    }
  }
  std::vector<Eigen::Vector3d> force_, moment_;
};

TickDynamicsSolver::~TickDynamicsSolver() = default;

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
  if (tables_->supported && !tables_->segments.empty()) {
    if (!load(q_rad)) return false;
    tables_->compute(*chain_, q_, qdot_rad_s, out);
    return true;
  }
  // Any other chain: KDL's solvers, one after the other.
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
