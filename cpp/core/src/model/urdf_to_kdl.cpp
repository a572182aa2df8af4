#include "hwall/model/urdf_to_kdl.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/frames.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <kdl/segment.hpp>
#include <urdf_parser/urdf_parser.h>

namespace hwall::model {
namespace {

KDL::Vector toKdl(const urdf::Vector3& v) { return KDL::Vector(v.x, v.y, v.z); }

KDL::Frame toKdl(const urdf::Pose& pose) {
  return KDL::Frame(KDL::Rotation::Quaternion(pose.rotation.x, pose.rotation.y, pose.rotation.z,
                                              pose.rotation.w),
                    toKdl(pose.position));
}

KDL::Joint toKdlJoint(const urdf::Joint& joint) {
  const KDL::Frame X_ParentJoint = toKdl(joint.parent_to_joint_origin_transform);
  // KDL wants the axis in the parent segment's frame; URDF gives it in the joint frame.
  const KDL::Vector axis_Parent = X_ParentJoint.M * toKdl(joint.axis);
  switch (joint.type) {
    case urdf::Joint::FIXED:
      return KDL::Joint(joint.name, KDL::Joint::None);
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      return KDL::Joint(joint.name, X_ParentJoint.p, axis_Parent, KDL::Joint::RotAxis);
    case urdf::Joint::PRISMATIC:
      return KDL::Joint(joint.name, X_ParentJoint.p, axis_Parent, KDL::Joint::TransAxis);
    default:
      throw UrdfError("URDF joint '" + joint.name +
                      "' is floating or planar; only fixed, revolute, continuous and prismatic "
                      "joints form a KDL chain");
  }
}

KDL::RigidBodyInertia toKdlInertia(const urdf::Link& link) {
  if (!link.inertial) return KDL::RigidBodyInertia::Zero();
  const urdf::Inertial& inertial = *link.inertial;
  if (!(inertial.mass >= 0.0)) {
    throw UrdfError("URDF link '" + link.name + "' has a negative or NaN mass");
  }
  // URDF: inertia tensor in the inertial frame (origin at the centre of mass).
  // KDL: rotational inertia about the centre of mass, axes of the link frame.
  Eigen::Matrix3d I_Inertial;
  I_Inertial << inertial.ixx, inertial.ixy, inertial.ixz,  //
      inertial.ixy, inertial.iyy, inertial.iyz,            //
      inertial.ixz, inertial.iyz, inertial.izz;
  const urdf::Rotation& q = inertial.origin.rotation;
  const Eigen::Matrix3d R_LinkInertial = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
  const Eigen::Matrix3d I_Link = R_LinkInertial * I_Inertial * R_LinkInertial.transpose();
  const KDL::RotationalInertia I_com(I_Link(0, 0), I_Link(1, 1), I_Link(2, 2), I_Link(0, 1),
                                     I_Link(0, 2), I_Link(1, 2));
  return KDL::RigidBodyInertia(inertial.mass, toKdl(inertial.origin.position), I_com);
}

void addChildren(const urdf::Link& parent, KDL::Tree& tree) {
  for (const urdf::LinkSharedPtr& child : parent.child_links) {
    const urdf::Joint& joint = *child->parent_joint;
    const KDL::Segment segment(child->name, toKdlJoint(joint),
                               toKdl(joint.parent_to_joint_origin_transform), toKdlInertia(*child));
    if (!tree.addSegment(segment, parent.name)) {
      throw UrdfError("URDF link '" + child->name + "' could not be added below '" + parent.name +
                      "' (duplicate link name?)");
    }
    addChildren(*child, tree);
  }
}

}  // namespace

KDL::Tree kdlTreeFromUrdf(const std::string& urdf_xml) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) {
    throw UrdfError(
        "the URDF could not be parsed (not well-formed XML, or not a valid <robot>); "
        "check it with `check_urdf` from liburdfdom-tools");
  }
  const urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) throw UrdfError("the URDF has no root link");
  KDL::Tree tree(root->name);
  addChildren(*root, tree);
  return tree;
}

}  // namespace hwall::model
