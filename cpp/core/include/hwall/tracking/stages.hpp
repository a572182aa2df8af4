// The tracker's stages, each a function of its own with its own tests (tests/cpp/
// test_tracking_stages.cpp). Tracker (tracker.hpp) runs them in this order:
//   checkCloud -> cropFloorVoxels (= cropToUserVolume -> removeFloor -> downsampleVoxels in one
//   pass; fitFloor on the cropped points until a floor is found) -> removeRobotPoints -> clusterPoints -> chooseUser -> findHand -> findHead -> (Kalman, tracker.hpp)
// The cloud is organised, in the camera's optical frame; from the crop on, points are in the
// robot base frame (iiwa_link_0). PCL (pcl::PointCloud<pcl::PointXYZ>) from the crop on.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hwall/tracking/grid_index.hpp"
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

// Stage 3: voxel-grid downsampling: the centroid of each occupied voxel, the voxels being
// floor(p / voxel_m) per axis (PCL VoxelGrid's partition and centroids; a hash of the occupied
// voxels instead of VoxelGrid's sort of every point's index). The accumulator keeps its memory
// from frame to frame.
class VoxelAccumulator {
 public:
  void reset(double voxel_m);
  void add(const Eigen::Vector3f& p_Base_m) {
    const std::uint64_t key = detail::cellKey(p_Base_m, inverse_voxel_);
    if (key != last_key_) {  // the pixels of an image row often fall in the voxel of the last one
      last_key_ = key;
      last_ = grid_.insert(key);
      if (static_cast<std::size_t>(last_) == sums_.size()) sums_.emplace_back(Eigen::Vector4f::Zero());
    }
    sums_[static_cast<std::size_t>(last_)] += Eigen::Vector4f(p_Base_m.x(), p_Base_m.y(), p_Base_m.z(), 1.0f);
    ++points_;
  }
  std::size_t points() const { return points_; }
  std::size_t voxels() const { return sums_.size(); }
  // Each occupied voxel's centroid, in the order the voxels were first met.
  void centroids(Cloud& out) const;

 private:
  detail::GridIndex grid_;
  std::vector<Eigen::Vector4f> sums_;  // x, y, z sums and the count
  float inverse_voxel_ = 1.0f;
  std::uint64_t last_key_ = detail::GridIndex::kEmpty;
  int last_ = -1;
  std::size_t points_ = 0;
};
void downsampleVoxels(const Cloud& in, double voxel_m, Cloud& out);

// Stages 1 to 3 in one pass over the organised cloud, as the tracker runs them: each valid
// pixel into the base frame, kept if it lies in `volume` and (given a floor) at least
// floor_distance_m above it, and added to its voxel (`voxels`, reset to voxel_m here). No
// cloud in between: one transform per valid pixel, one hash look-up per voxel change. The
// same voxels as cropToUserVolume, removeFloor and downsampleVoxels in turn. Returns the
// points kept (in the volume and above the floor); *in_volume (if given): those in the volume.
std::size_t cropFloorVoxels(const CloudView& cloud, const Eigen::Isometry3d& X_BaseCamera, const UserVolume& volume,
                            const std::optional<FloorPlane>& floor, double floor_distance_m, double voxel_m,
                            VoxelAccumulator& voxels, std::size_t* in_volume = nullptr);

// Stage 4: removes the points inside any posed shape (RobotShapes::pose, padded), except those
// in front of the board (`keep`, RobotShapes::frontOfBoard). Returns how many were removed.
std::size_t removeRobotPoints(const std::vector<PosedShape>& shapes, const std::optional<FrontOfBoard>& keep,
                              Cloud& cloud);

// Stage 5: Euclidean clusters, biggest first: the connected components of the graph linking
// points at most tolerance_m apart (single linkage: PCL EuclideanClusterExtraction's
// partition), found by union-find over a grid of tolerance_m cells (a point's neighbours lie
// in its cell and the 26 around it) instead of a kd-tree radius search per point; a cell pair
// already joined costs one look-up.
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
// Person-like clusters whose footprints (occupied cells of person_separation_m on the floor
// plane) touch a higher one's are parts of that person: the robot's arm in front of a user
// cuts the user's cluster in two.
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
  bool at_board = false;       // the hand was sought toward the board's face (`board` given and the user at it)
  std::vector<int> indices;    // the hand's points (into the cloud)
};
// With the `board` (RobotShapes::frontOfBoard) and at least hand_min_points of the user within
// hand_depth_m in front of its face (over its rectangle widened by hand_radius_m), the hand is
// the extremity toward the board's face (against its normal, in 3-D) instead of toward
// the base's z axis, and reach_min_m does not apply: the user is at the board.
TrackResult findHand(const Cloud& cloud, const std::vector<int>& user_indices, const Eigen::Vector3f& p_BaseHeadTop_m,
                     const Eigen::Vector3f& p_BaseCamera_m, const TrackerParams& params, HandMeasurement& hand,
                     std::string& diagnostic, const std::optional<FrontOfBoard>& board = std::nullopt);

// Stage 8: the head: a sphere of head_radius_m fitted (Gauss-Newton, fixed radius) to the top
// head_cap_m of the user, away from the hand. `near` (a track's prediction or the user's top)
// limits the search to points within 0.3 m horizontally. Returns false if too few points.
bool findHead(const Cloud& cloud, const std::vector<int>& user_indices, const std::vector<int>& hand_indices,
              const std::optional<Eigen::Vector3f>& near, const Eigen::Vector3f& p_BaseCamera_m,
              const TrackerParams& params, Eigen::Vector3f& p_BaseHead_m);

// Whether the camera's view of p_Base_m is blocked by one of `occluders` (the robot's shapes
// posed, without the transparent board): the segment from p toward the camera, from skip_m off
// p on, meets a shape (sampled every 5 mm within each shape's bounding sphere).
bool hiddenFromCamera(const std::vector<PosedShape>& occluders, const Eigen::Vector3f& p_Base_m,
                      const Eigen::Vector3f& p_BaseCamera_m, float skip_m = 0.01f);

// The share (0 .. 1) of a palm of radius `radius_m` about p_BasePalm_m that the camera cannot
// see: 9 points (the centre and 8 on the circle, in the plane across the line of sight), each
// hidden if the robot's `occluders` block it (hiddenFromCamera) or it lies outside the user
// volume (out of the tracker's view).
double palmHiddenFraction(const std::vector<PosedShape>& occluders, const Eigen::Vector3f& p_BasePalm_m,
                          const Eigen::Vector3f& p_BaseCamera_m, double radius_m, const UserVolume& volume);

// The user's top point (robust: the third highest), for findHand's "ahead of the head".
Eigen::Vector3f topPoint(const Cloud& cloud, const std::vector<int>& indices);

}  // namespace hwall::tracking
