#include "hwall/tracking/robot_shapes.hpp"

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

namespace hwall::tracking {

namespace {

Eigen::Isometry3d toIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  X.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return X;
}

}  // namespace

bool PosedShape::contains(const Eigen::Vector3f& p) const {
  if ((p - p_BaseCentre_m).squaredNorm() > bound_radius_m * bound_radius_m) return false;
  const Eigen::Vector3f q = X_ShapeBase * p;
  switch (type) {
    case CollisionShape::Type::Box:
      return std::abs(q.x()) <= half_m.x() + padding_m && std::abs(q.y()) <= half_m.y() + padding_m &&
             std::abs(q.z()) <= half_m.z() + padding_m;
    case CollisionShape::Type::Cylinder: {
      if (std::abs(q.z()) > half_m.z() + padding_m) return false;
      const float r = half_m.x() + padding_m;
      return q.x() * q.x() + q.y() * q.y() <= r * r;
    }
    case CollisionShape::Type::Sphere: {
      const float r = half_m.x() + padding_m;
      return q.squaredNorm() <= r * r;
    }
  }
  return false;
}

RobotShapes RobotShapes::fromUrdfFile(const std::string& urdf_path, const std::vector<std::string>& joint_names,
                                      const std::string& base_link) {
  std::ifstream file(urdf_path);
  if (!file) throw std::runtime_error("RobotShapes: cannot read the URDF '" + urdf_path + "' (give description/hwall_rig.urdf)");
  std::stringstream text;
  text << file.rdbuf();
  return fromUrdfString(text.str(), joint_names, base_link);
}

RobotShapes RobotShapes::fromUrdfString(const std::string& urdf_xml, const std::vector<std::string>& joint_names,
                                        const std::string& base_link) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) throw std::runtime_error("RobotShapes: the URDF does not parse (urdfdom rejected it)");
  if (!model->getLink(base_link)) throw std::runtime_error("RobotShapes: the URDF has no link '" + base_link + "'");
  RobotShapes out;
  out.joint_names_ = joint_names;
  std::map<std::string, int> index;
  std::function<void(const urdf::LinkConstSharedPtr&, int, const urdf::JointConstSharedPtr&)> add =
      [&](const urdf::LinkConstSharedPtr& link, int parent, const urdf::JointConstSharedPtr& joint) {
        const int me = static_cast<int>(out.links_.size());
        index[link->name] = me;
        out.links_.push_back(link->name);
        Joint j;
        j.parent = parent;
        if (joint) {
          j.X_ParentJoint = toIsometry(joint->parent_to_joint_origin_transform);
          j.axis = Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
          if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS) {
            const auto it = std::find(joint_names.begin(), joint_names.end(), joint->name);
            if (it == joint_names.end())
              throw std::runtime_error("RobotShapes: the URDF's moving joint '" + joint->name +
                                       "' is not among the given joint names (give the model's joint names)");
            j.q_index = static_cast<int>(it - joint_names.begin());
          } else if (joint->type != urdf::Joint::FIXED) {
            throw std::runtime_error("RobotShapes: joint '" + joint->name +
                                     "' is neither fixed nor revolute (the self-filter poses only those)");
          }
        }
        out.joints_.push_back(j);
        for (const urdf::CollisionSharedPtr& c : link->collision_array) {
          if (!c || !c->geometry) continue;
          CollisionShape s;
          s.link = link->name;
          s.X_LinkShape = toIsometry(c->origin);
          switch (c->geometry->type) {
            case urdf::Geometry::BOX: {
              const auto& b = static_cast<const urdf::Box&>(*c->geometry);
              s.type = CollisionShape::Type::Box;
              s.half_m = 0.5 * Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
              break;
            }
            case urdf::Geometry::CYLINDER: {
              const auto& cy = static_cast<const urdf::Cylinder&>(*c->geometry);
              s.type = CollisionShape::Type::Cylinder;
              s.half_m = Eigen::Vector3d(cy.radius, cy.radius, 0.5 * cy.length);
              break;
            }
            case urdf::Geometry::SPHERE: {
              const auto& sp = static_cast<const urdf::Sphere&>(*c->geometry);
              s.type = CollisionShape::Type::Sphere;
              s.half_m = Eigen::Vector3d::Constant(sp.radius);
              break;
            }
            default:
              throw std::runtime_error("RobotShapes: link '" + link->name +
                                       "' has a mesh collision; the self-filter needs boxes, cylinders or spheres");
          }
          out.shapes_.push_back(s);
          out.shape_link_.push_back(me);
        }
        for (const urdf::LinkSharedPtr& child : link->child_links) add(child, me, child->parent_joint);
      };
  add(model->getRoot(), -1, nullptr);
  out.base_index_ = index.at(base_link);
  return out;
}

void RobotShapes::linkPoses(const Eigen::VectorXd& q_rad, std::vector<Eigen::Isometry3d>& X_RootLink) const {
  if (q_rad.size() != numJoints())
    throw std::invalid_argument("RobotShapes: " + std::to_string(q_rad.size()) + " joint values for " +
                                std::to_string(numJoints()) + " joints");
  if (!q_rad.allFinite()) throw std::invalid_argument("RobotShapes: a joint value is not finite");
  X_RootLink.resize(links_.size());
  for (std::size_t k = 0; k < links_.size(); ++k) {
    const Joint& j = joints_[k];
    Eigen::Isometry3d X = j.X_ParentJoint;
    if (j.q_index >= 0) X.rotate(Eigen::AngleAxisd(q_rad[j.q_index], j.axis));
    X_RootLink[k] = j.parent < 0 ? X : X_RootLink[static_cast<std::size_t>(j.parent)] * X;
  }
}

Eigen::Isometry3d RobotShapes::linkPose(const Eigen::VectorXd& q_rad, const std::string& link) const {
  const auto it = std::find(links_.begin(), links_.end(), link);
  if (it == links_.end()) throw std::invalid_argument("RobotShapes: no link '" + link + "'");
  std::vector<Eigen::Isometry3d> X;
  linkPoses(q_rad, X);
  return X[static_cast<std::size_t>(base_index_)].inverse() * X[static_cast<std::size_t>(it - links_.begin())];
}

void RobotShapes::pose(const Eigen::VectorXd& q_rad, double padding_m, std::vector<PosedShape>& out) const {
  std::vector<Eigen::Isometry3d> X;
  linkPoses(q_rad, X);
  const Eigen::Isometry3d X_BaseRoot = X[static_cast<std::size_t>(base_index_)].inverse();
  out.resize(shapes_.size());
  for (std::size_t s = 0; s < shapes_.size(); ++s) {
    const CollisionShape& c = shapes_[s];
    const Eigen::Isometry3d X_BaseShape = X_BaseRoot * X[static_cast<std::size_t>(shape_link_[s])] * c.X_LinkShape;
    PosedShape& p = out[s];
    p.type = c.type;
    p.X_ShapeBase = X_BaseShape.inverse().cast<float>();
    p.half_m = c.half_m.cast<float>();
    p.padding_m = static_cast<float>(padding_m);
    p.p_BaseCentre_m = X_BaseShape.translation().cast<float>();
    const double extent = c.type == CollisionShape::Type::Box        ? c.half_m.norm()
                          : c.type == CollisionShape::Type::Cylinder ? std::hypot(c.half_m.x(), c.half_m.z())
                                                                     : c.half_m.x();
    p.bound_radius_m = static_cast<float>(extent + std::sqrt(3.0) * p.padding_m + 1e-4);
  }
}

}  // namespace hwall::tracking

namespace hwall::tracking {

std::optional<FrontOfBoard> RobotShapes::frontOfBoard(const Eigen::VectorXd& q_rad, double margin_m,
                                                      const std::string& board_link) const {
  int found = -1;
  for (std::size_t s = 0; s < shapes_.size(); ++s) {
    if (shapes_[s].link != board_link) continue;
    if (found >= 0 || shapes_[s].type != CollisionShape::Type::Box) return std::nullopt;
    found = static_cast<int>(s);
  }
  if (found < 0) return std::nullopt;
  const CollisionShape& box = shapes_[static_cast<std::size_t>(found)];
  FrontOfBoard f;
  f.X_BoardBase = (linkPose(q_rad, board_link) * box.X_LinkShape).inverse().cast<float>();
  f.half_m = box.half_m.head<2>().cast<float>();
  f.front_m = static_cast<float>(box.half_m.z() + margin_m);
  f.face_m = static_cast<float>(box.half_m.z());
  return f;
}

}  // namespace hwall::tracking
