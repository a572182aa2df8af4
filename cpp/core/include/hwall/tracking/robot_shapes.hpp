// The rig's URDF collision shapes (arm, tool, board, cart: every link's <collision> box,
// cylinder or sphere), posed in the base frame at a measured joint state: what the tracker's
// self-filter removes from the cloud. The URDF's own tree is walked (fixed and revolute
// joints), so links off the controller's base -> panel chain (the cart below the base) are
// posed too. No ROS: urdfdom reads the file.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hwall::tracking {

struct CollisionShape {
  enum class Type { Box, Cylinder, Sphere };
  Type type = Type::Box;
  std::string link;
  Eigen::Isometry3d X_LinkShape = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_m = Eigen::Vector3d::Zero();  // box: half sizes; cylinder: (r, r, half length); sphere: (r, r, r)
};

// A shape posed in the base frame, with its padding and a bounding sphere for a quick reject.
struct PosedShape {
  CollisionShape::Type type = CollisionShape::Type::Box;
  Eigen::Isometry3f X_ShapeBase = Eigen::Isometry3f::Identity();  // base -> shape frame
  Eigen::Vector3f half_m = Eigen::Vector3f::Zero();
  float padding_m = 0.0f;
  Eigen::Vector3f p_BaseCentre_m = Eigen::Vector3f::Zero();
  float bound_radius_m = 0.0f;  // padding included
  // Whether a base-frame point lies within the padding of the shape (box: padded per axis).
  bool contains(const Eigen::Vector3f& p_Base_m) const;
};

// The prism in front of the board's user-side face (+z of the board link), within the
// board's rectangle: no part of the robot is there, so the self-filter keeps what it sees
// there (the palm on the board lies within the padding of the board and of the tool).
struct FrontOfBoard {
  Eigen::Isometry3f X_BoardBase = Eigen::Isometry3f::Identity();  // base -> board link
  Eigen::Vector2f half_m = Eigen::Vector2f::Zero();
  float front_m = 0.0f;  // the prism starts at this board-frame z
  float face_m = 0.0f;   // the board's user-side face (board-frame z)
  bool contains(const Eigen::Vector3f& p_Base_m) const {
    const Eigen::Vector3f q = X_BoardBase * p_Base_m;
    return q.z() >= front_m && std::abs(q.x()) <= half_m.x() && std::abs(q.y()) <= half_m.y();
  }
};

class RobotShapes {
 public:
  // Reads the URDF; `joint_names` is the order of the joint values given to pose() (the
  // controller model's, iiwa_joint_1..7). Throws std::runtime_error naming the problem: a file
  // that does not parse, a base link that is missing, a mesh collision (not supported: give a
  // primitive), a moving joint of the tree that is not in joint_names, a prismatic joint.
  static RobotShapes fromUrdfFile(const std::string& urdf_path, const std::vector<std::string>& joint_names,
                                  const std::string& base_link = "iiwa_link_0");
  static RobotShapes fromUrdfString(const std::string& urdf_xml, const std::vector<std::string>& joint_names,
                                    const std::string& base_link = "iiwa_link_0");

  const std::vector<CollisionShape>& shapes() const { return shapes_; }
  int numJoints() const { return static_cast<int>(joint_names_.size()); }
  // X_BaseLink of a link at q (throws std::invalid_argument on an unknown link or a wrong q size).
  Eigen::Isometry3d linkPose(const Eigen::VectorXd& q_rad, const std::string& link) const;
  // All shapes posed at q, each padded by `padding_m`. Throws std::invalid_argument if q has
  // the wrong size or is not finite.
  void pose(const Eigen::VectorXd& q_rad, double padding_m, std::vector<PosedShape>& out) const;
  // The prism in front of `board_link`'s box collision (its +z face plus margin_m); nullopt if
  // the URDF has no such link or its collision is not one box.
  std::optional<FrontOfBoard> frontOfBoard(const Eigen::VectorXd& q_rad, double margin_m,
                                           const std::string& board_link = "board_link") const;

 private:
  struct Joint {
    int parent = -1;  // index into links_ (-1: the root)
    Eigen::Isometry3d X_ParentJoint = Eigen::Isometry3d::Identity();
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    int q_index = -1;  // -1: fixed
  };
  void linkPoses(const Eigen::VectorXd& q_rad, std::vector<Eigen::Isometry3d>& X_RootLink) const;

  std::vector<std::string> joint_names_;
  std::vector<std::string> links_;   // topological order: a parent before its children
  std::vector<Joint> joints_;        // joints_[k]: the joint into links_[k]
  int base_index_ = -1;
  std::vector<CollisionShape> shapes_;
  std::vector<int> shape_link_;      // index into links_
};

}  // namespace hwall::tracking
