// Robot model of the rig from its URDF: a KDL chain from a base frame to a tip frame
// (default iiwa_link_0 -> panel), with the joint limits the URDF declares.
//
// Pinocchio-like split: RobotModel is immutable and may be shared; RobotData holds the
// preallocated KDL solvers and buffers, one per thread of use, so that the per-tick
// functions (forward kinematics, Jacobian) do not allocate. Dynamics (mass matrix,
// gravity, Coriolis, external wrench observer) will be further solvers in RobotData
// on the same chain; the chain already carries the URDF's inertias for them.
//
// No ROS: the URDF is read with urdfdom and converted by kdlTreeFromUrdf (urdf_to_kdl.hpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace hwall::model {

// What went wrong while building a RobotModel (so callers, e.g. the Python binding, can
// map it to their own error kinds without parsing the message).
enum class RobotModelErrorKind {
  kFileNotFound,      // the URDF path does not name a readable file
  kBadUrdf,           // not XML, XML that urdfdom rejects, or a joint type KDL lacks
  kMissingFrame,      // base or tip frame is not a link of the URDF
  kFrameNotBelowBase, // tip frame exists but does not descend from the base frame
  kTooFewJoints,      // the chain base -> tip has fewer moving joints than required
};

class RobotModelError : public std::runtime_error {
 public:
  RobotModelError(RobotModelErrorKind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  RobotModelErrorKind kind() const noexcept { return kind_; }

 private:
  RobotModelErrorKind kind_;
};

// Limits of the chain's moving joints, in chain order (the URDF's <limit>; a continuous
// joint gets -inf/+inf position limits).
struct JointLimits {
  Eigen::VectorXd lower_rad;
  Eigen::VectorXd upper_rad;
  Eigen::VectorXd velocity_rad_s;
  Eigen::VectorXd effort_Nm;
};

class RobotModel {
 public:
  static constexpr const char* kDefaultBaseFrame = "iiwa_link_0";
  static constexpr const char* kDefaultTipFrame = "panel";
  // The controller and the map builder assume at least 6 DoF (a full pose of the board).
  static constexpr int kMinJoints = 6;

  // Reads and parses the URDF file. Throws RobotModelError naming the problem: a missing
  // file, unparsable URDF, a base/tip frame that is not a link (listing the links that
  // exist), a tip not below the base, or fewer than kMinJoints moving joints.
  static RobotModel fromUrdfFile(const std::string& urdf_path,
                                 const std::string& base_frame = kDefaultBaseFrame,
                                 const std::string& tip_frame = kDefaultTipFrame);
  // Same, from URDF text (`source_name` is only used in error messages).
  static RobotModel fromUrdfString(const std::string& urdf_xml,
                                   const std::string& base_frame = kDefaultBaseFrame,
                                   const std::string& tip_frame = kDefaultTipFrame,
                                   const std::string& source_name = "<URDF string>");

  int numJoints() const { return static_cast<int>(joint_names_.size()); }
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  const JointLimits& limits() const { return limits_; }
  const std::string& baseFrame() const { return frame_names_.front(); }
  const std::string& tipFrame() const { return frame_names_.back(); }

  // Frames on the chain: index 0 is the base frame, index k is the k-th segment (link)
  // after it, the last is the tip. frameIndex() throws std::invalid_argument naming the
  // frame and listing the chain's frames; look indices up once, outside loops.
  const std::vector<std::string>& frameNames() const { return frame_names_; }
  int frameIndex(const std::string& frame) const;

  const KDL::Chain& chain() const { return *chain_; }
  // Shared so that RobotData's solvers (which keep a reference to the chain) stay valid
  // however the RobotModel object is moved or destroyed.
  const std::shared_ptr<const KDL::Chain>& sharedChain() const { return chain_; }

 private:
  RobotModel() = default;

  std::shared_ptr<const KDL::Chain> chain_;
  std::vector<std::string> joint_names_;
  std::vector<std::string> frame_names_;
  JointLimits limits_;
};

// Workspace for one RobotModel: solvers and buffers allocated once, here.
class RobotData {
 public:
  explicit RobotData(const RobotModel& model);

  RobotData(const RobotData&) = delete;  // the KDL solvers hold references to the chain
  RobotData& operator=(const RobotData&) = delete;

 private:
  friend Eigen::Isometry3d frameForwardKinematics(const RobotModel&, RobotData&,
                                                  const Eigen::Ref<const Eigen::VectorXd>&, int);
  friend const Eigen::Matrix<double, 6, Eigen::Dynamic>& tipJacobian(
      const RobotModel&, RobotData&, const Eigen::Ref<const Eigen::VectorXd>&);
  void load(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q_rad,
            const char* caller);

  std::shared_ptr<const KDL::Chain> chain_;
  KDL::ChainFkSolverPos_recursive fk_solver_;
  KDL::ChainJntToJacSolver jacobian_solver_;
  KDL::JntArray q_;
  KDL::Frame X_frame_;
  KDL::Jacobian jacobian_;
};

// X_BaseTip: pose of the tip frame in the base frame. Throws std::invalid_argument if
// q_rad does not have model.numJoints() entries or `data` belongs to another model.
Eigen::Isometry3d forwardKinematics(const RobotModel& model, RobotData& data,
                                    const Eigen::Ref<const Eigen::VectorXd>& q_rad);

// X_BaseFrame for frame model.frameNames()[frame_index] (0 = base: identity).
Eigen::Isometry3d frameForwardKinematics(const RobotModel& model, RobotData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                         int frame_index);
// Same by name (a lookup by string; prefer the index in a loop).
Eigen::Isometry3d frameForwardKinematics(const RobotModel& model, RobotData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                                         const std::string& frame);

// Geometric Jacobian of the tip, expressed in the base frame, reference point at the tip
// origin: rows 0-2 map qdot to the tip's linear velocity, rows 3-5 to its angular
// velocity. The returned matrix lives in `data` and is overwritten by the next call.
const Eigen::Matrix<double, 6, Eigen::Dynamic>& tipJacobian(
    const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q_rad);

}  // namespace hwall::model
