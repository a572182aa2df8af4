// The tracker's stages, each a function of its own with its own tests (tests/cpp/
// test_tracking_stages.cpp). Tracker (tracker.hpp) runs them in this order:
//   checkCloud -> cropToUserVolume -> removeFloor -> downsampleVoxels -> removeRobotPoints
//   -> clusterPoints -> chooseUser -> findHand -> findHead -> (Kalman, tracker.hpp)
// The cloud is organised, in the camera's optical frame; from the crop on, points are in the
// robot base frame (iiwa_link_0). PCL (pcl::PointCloud<pcl::PointXYZ>) from the crop on.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hwall/tracking/robot_shapes.hpp"
#include "hwall/tracking/tracker_params.hpp"

namespace hwall::tracking {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// What a frame gave (Ruckig style: a result per call, never an exception for bad data).
enum class TrackResult {
  kTracked,         // head and palm measured in this frame
  kEmptyCloud,      // no points at all
  kAllInvalid,      // every point NaN or infinite
  kUnorganised,     // height 1 (or width 1): not an image
  kWrongSize,       // not expected_width x expected_height, or the buffer is short
  kWrongFrame,      // frame_id is not the camera frame
  kStaleJoints,     // the joint state is too far from the cloud's stamp (the self-filter would miss the arm)
  kBadInput,        // a non-finite camera pose, joint value or stamp
  kNoUser,          // no cluster is a person
  kTwoPeople,       // more than one person in the user volume: whose hand is it?
  kHandHidden,      // the user is there, the reaching hand is not seen
  kOutlier,         // a measurement far from the track's prediction: rejected
};
const char* toString(TrackResult result);

// An organised cloud as it comes (PointCloud2 or the simulator's DepthCloud): x, y, z floats
// at the start of each point, point_step_bytes apart, row-major, NaN = no return.
struct CloudView {
  const unsigned char* data = nullptr;
  std::size_t size_bytes = 0;
  int width = 0;
  int height = 0;
  std::size_t point_step_bytes = 12;
  std::string frame_id;
  double stamp_s = 0.0;
  Eigen::Vector3f at(std::size_t i) const;
};

// Stage 0: the input contract. kTracked if the cloud is usable, else why not (diagnostic
// filled with the problem and the fix). Counts the valid points into *num_valid.
TrackResult checkCloud(const CloudView& cloud, const TrackerParams& params, std::string& diagnostic,
                       std::size_t* num_valid = nullptr);

// The user volume, an axis-aligned box in the base frame.
struct UserVolume {
  Eigen::Vector3f min_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f max_m = Eigen::Vector3f::Zero();
  static UserVolume fromParams(const TrackerParams& params);
  bool contains(const Eigen::Vector3f& p) const {
    return (p.array() >= min_m.array()).all() && (p.array() <= max_m.array()).all();
  }
};

// Stage 1: the valid points of the organised cloud that fall in the volume, in the base frame
// (X_BaseCamera: the optical frame's pose in the base). `pixel_indices` (if given) gets each
// kept point's index in the image.
void cropToUserVolume(const CloudView& cloud, const Eigen::Isometry3d& X_BaseCamera, const UserVolume& volume,
                      Cloud& out, std::vector<int>* pixel_indices = nullptr);

// Floor: n . p = d with n the unit normal pointing up (base frame).
struct FloorPlane {
  Eigen::Vector3f n = Eigen::Vector3f::UnitZ();
  float d = 0.0f;
  int inliers = 0;
  float distance(const Eigen::Vector3f& p) const { return n.dot(p) - d; }
};
// Stage 2a: RANSAC (PCL SACMODEL_PERPENDICULAR_PLANE about base z) on the points below
// floor_search_max_z_m; nullopt if fewer than floor_min_points candidates or inliers.
std::optional<FloorPlane> fitFloor(const Cloud& cloud, const TrackerParams& params);
// Stage 2b: removes the points less than floor_distance_m above the plane (and all below it).
void removeFloor(const FloorPlane& floor, double floor_distance_m, Cloud& cloud);

// Stage 3: voxel-grid downsampling (PCL VoxelGrid: the centroid of each occupied voxel).
void downsampleVoxels(const Cloud& in, double voxel_m, Cloud& out);

// Stage 4: removes the points inside any posed shape (RobotShapes::pose, padded), except those
// in front of the board (`keep`, RobotShapes::frontOfBoard). Returns how many were removed.
std::size_t removeRobotPoints(const std::vector<PosedShape>& shapes, const std::optional<FrontOfBoard>& keep,
                              Cloud& cloud);

// Stage 5: Euclidean clusters (PCL EuclideanClusterExtraction), biggest first.
struct ClusterInfo {
  std::vector<int> indices;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Eigen::Vector3f min_m = Eigen::Vector3f::Zero(), max_m = Eigen::Vector3f::Zero();
  float height_m() const { return max_m.z() - min_m.z(); }
};
std::vector<ClusterInfo> clusterPoints(const Cloud& cloud, double tolerance_m, int min_points);

// Stage 6: the user's points: the one person-like cluster (person_min_points, person_min_height_m)
// plus the other (not person-like) clusters within user_merge_radius_m of its top: the head
// (the neck is thin: often a cluster of its own), a hand the robot's arm cuts off. With a live track
// (`p_BaseHeadTrack`), a person whose top lies farther than user_merge_radius_m from it is
// not the user (continuity). Two or more people: kTwoPeople whatever the track (whose hand
// would it be?); none: kNoUser (the diagnostic says how many, where, and why).
TrackResult chooseUser(const Cloud& cloud, const std::vector<ClusterInfo>& clusters, const TrackerParams& params,
                       const std::optional<Eigen::Vector3f>& p_BaseHeadTrack, std::vector<int>& user_indices,
                       std::string& diagnostic);

// Stage 7: the reaching hand: the extremity of the user toward the robot (the base's z axis),
// at least reach_min_m ahead of the head's vertical; its palm face (PCA normal of the hand's
// points, oriented toward the robot) and the palm's centre, corrected for which face the
// camera sees: seen from the back, the palm is hand_thickness_m further along the normal.
struct HandMeasurement {
  Eigen::Vector3f p_BasePalm_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f n_BasePalm = Eigen::Vector3f::Zero();  // zero when not estimable
  bool normal_valid = false;
  bool back_seen = false;      // the camera saw the back of the hand (bias corrected)
  int face_points = 0;         // points of the face the palm was measured on
  float reach_m = 0.0f;        // extremity's horizontal distance ahead of the head
  std::vector<int> indices;    // the hand's points (into the cloud)
};
TrackResult findHand(const Cloud& cloud, const std::vector<int>& user_indices, const Eigen::Vector3f& p_BaseHeadTop_m,
                     const Eigen::Vector3f& p_BaseCamera_m, const TrackerParams& params, HandMeasurement& hand,
                     std::string& diagnostic);

// Stage 8: the head: a sphere of head_radius_m fitted (Gauss-Newton, fixed radius) to the top
// head_cap_m of the user, away from the hand. `near` (a track's prediction or the user's top)
// limits the search to points within 0.3 m horizontally. Returns false if too few points.
bool findHead(const Cloud& cloud, const std::vector<int>& user_indices, const std::vector<int>& hand_indices,
              const std::optional<Eigen::Vector3f>& near, const Eigen::Vector3f& p_BaseCamera_m,
              const TrackerParams& params, Eigen::Vector3f& p_BaseHead_m);

// The user's top point (robust: the third highest), for findHand's "ahead of the head".
Eigen::Vector3f topPoint(const Cloud& cloud, const std::vector<int>& indices);

}  // namespace hwall::tracking
