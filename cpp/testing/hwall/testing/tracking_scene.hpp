// Synthetic scenes for the tracker's tests and benchmark: a person of primitives (torso,
// head, legs, arms, a flat palm), the floor and the robot's collision shapes, all rendered by
// the simulated Kinect (hwall::sim::DepthCamera::render of RayPrimitives), with the truth the
// tracker should find. World frame = the rig's: floor z = 0, robot base (iiwa_link_0) at
// (0, 0, base_height_m).
#pragma once

#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "hwall/sim/depth_camera.hpp"
#include "hwall/tracking/robot_shapes.hpp"
#include "hwall/tracking/tracker.hpp"

namespace hwall::testing {

constexpr double kBaseHeight_m = 0.84;

inline Eigen::Isometry3d X_WorldBase() {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation().z() = kBaseHeight_m;
  return X;
}

inline std::string rigUrdfPath() { return std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf"; }

inline std::vector<std::string> iiwaJointNames() {
  std::vector<std::string> names;
  for (int j = 1; j <= 7; ++j) names.push_back("iiwa_joint_" + std::to_string(j));
  return names;
}

// The authors' home pose (sim.yaml's q0_rad).
inline Eigen::VectorXd homeJoints() {
  Eigen::VectorXd q(7);
  q << 0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0;
  return q;
}

// A rotation taking z to `axis` (for capsules and cylinders between two points).
inline Eigen::Matrix3d zTo(const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized()).toRotationMatrix();
}

inline sim::RayPrimitive primitive(sim::RayPrimitive::Type type, const Eigen::Vector3d& half,
                                   const Eigen::Isometry3d& X_WorldShape, int id) {
  sim::RayPrimitive p;
  p.type = type;
  p.half = half;
  p.X_WorldShape = X_WorldShape;
  p.id = id;
  return p;
}

inline sim::RayPrimitive capsuleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r, int id) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = 0.5 * (a + b);
  X.linear() = zTo(b - a);
  return primitive(sim::RayPrimitive::Type::Capsule, Eigen::Vector3d(r, r, 0.5 * (b - a).norm()), X, id);
}

// Ids of the parts (RayPrimitive::id): hitId() says which part each pixel saw.
enum ScenePart { kFloor = 1, kTorso, kHead, kLegs, kArm, kPalm, kRobot = 100 };

struct PersonSpec {
  Eigen::Vector2d p_WorldPelvis_m{1.6, 0.0};
  double height_m = 1.75;
  bool reaching = true;
  Eigen::Vector3d p_WorldPalm_m{0.95, 0.05, 1.25};  // centre of the palm's touching face
  Eigen::Vector3d n_WorldPalm{-1.0, 0.0, 0.0};      // out of the palm, toward the robot
  bool palm_visible = true;
};

struct PersonTruth {
  Eigen::Vector3d p_WorldHead_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_WorldPalm_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_WorldPalm = Eigen::Vector3d::Zero();
};

// A person facing the robot (-x), right arm reaching to the palm (or hanging down).
inline PersonTruth addPerson(const PersonSpec& s, std::vector<sim::RayPrimitive>& out) {
  using Type = sim::RayPrimitive::Type;
  const double h = s.height_m;
  const Eigen::Vector3d pelvis(s.p_WorldPelvis_m.x(), s.p_WorldPelvis_m.y(), 0.0);
  PersonTruth truth;
  truth.p_WorldHead_m = pelvis + Eigen::Vector3d(0, 0, h - 0.10);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = truth.p_WorldHead_m;
  out.push_back(primitive(Type::Sphere, Eigen::Vector3d::Constant(0.10), X, kHead));
  X.translation() = pelvis + Eigen::Vector3d(0, 0, 0.5 * (0.53 + 0.82) * h);
  out.push_back(primitive(Type::Box, Eigen::Vector3d(0.11, 0.18, 0.5 * (0.82 - 0.53) * h), X, kTorso));
  for (const double side : {1.0, -1.0}) {
    out.push_back(capsuleBetween(pelvis + Eigen::Vector3d(0, side * 0.1, 0.07), pelvis + Eigen::Vector3d(0, side * 0.1, 0.53 * h),
                                 0.07, kLegs));
  }
  const Eigen::Vector3d shoulder_r = pelvis + Eigen::Vector3d(0, -0.2, 0.82 * h - 0.04);
  const Eigen::Vector3d shoulder_l = pelvis + Eigen::Vector3d(0, 0.2, 0.82 * h - 0.04);
  out.push_back(capsuleBetween(shoulder_l, pelvis + Eigen::Vector3d(0.02, 0.24, 0.5 * h), 0.045, kArm));
  const Eigen::Vector3d n = s.n_WorldPalm.normalized();
  if (s.reaching) {
    // Palm frame: z = n, y = fingers (up, orthogonalised), box centre half a thickness behind the face.
    Eigen::Vector3d y = Eigen::Vector3d::UnitZ() - n * n.z();
    y.normalize();
    Eigen::Isometry3d X_palm = Eigen::Isometry3d::Identity();
    X_palm.linear().col(0) = y.cross(n);
    X_palm.linear().col(1) = y;
    X_palm.linear().col(2) = n;
    X_palm.translation() = s.p_WorldPalm_m - 0.0125 * n;
    if (s.palm_visible) out.push_back(primitive(Type::Box, Eigen::Vector3d(0.0425, 0.05, 0.0125), X_palm, kPalm));
    const Eigen::Vector3d wrist = s.p_WorldPalm_m - 0.025 * n - 0.05 * y;
    out.push_back(capsuleBetween(shoulder_r, wrist - 0.03 * (wrist - shoulder_r).normalized(), 0.04, kArm));
    truth.p_WorldPalm_m = s.p_WorldPalm_m;
    truth.n_WorldPalm = n;
  } else {
    out.push_back(capsuleBetween(shoulder_r, pelvis + Eigen::Vector3d(0.02, -0.24, 0.5 * h), 0.045, kArm));
  }
  return truth;
}

inline void addFloor(std::vector<sim::RayPrimitive>& out) {
  sim::RayPrimitive p;
  p.type = sim::RayPrimitive::Type::Plane;
  p.half = Eigen::Vector3d::UnitZ();
  p.plane_offset = 0.0;
  p.id = kFloor;
  out.push_back(p);
}

// The robot's collision shapes at q, as the camera sees them (the board is transparent: skipped).
inline void addRobot(const tracking::RobotShapes& robot, const Eigen::VectorXd& q, std::vector<sim::RayPrimitive>& out) {
  using Type = sim::RayPrimitive::Type;
  for (const tracking::CollisionShape& c : robot.shapes()) {
    if (c.link == "board_link") continue;
    const Eigen::Isometry3d X = X_WorldBase() * robot.linkPose(q, c.link) * c.X_LinkShape;
    const Type t = c.type == tracking::CollisionShape::Type::Box        ? Type::Box
                   : c.type == tracking::CollisionShape::Type::Cylinder ? Type::Cylinder
                                                                        : Type::Sphere;
    out.push_back(primitive(t, c.half_m, X, kRobot));
  }
}

// The tracker's view of a rendered frame.
inline tracking::CloudView viewOf(const sim::DepthCloud& cloud, double stamp_s,
                                  const std::string& frame = "camera_depth_optical_frame") {
  tracking::CloudView v;
  v.data = reinterpret_cast<const unsigned char*>(cloud.points.data());
  v.size_bytes = cloud.points.size() * sizeof(Eigen::Vector3f);
  v.width = cloud.width;
  v.height = cloud.height;
  v.point_step_bytes = sizeof(Eigen::Vector3f);
  v.frame_id = frame;
  v.stamp_s = stamp_s;
  return v;
}

inline Eigen::Isometry3d X_BaseCamera(const sim::DepthCamera& camera) { return X_WorldBase().inverse() * camera.pose(); }

}  // namespace hwall::testing
