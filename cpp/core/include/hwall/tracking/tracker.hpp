// hwall::tracking::Tracker: the user's head and reaching palm from one organised depth cloud
// (the stages of stages.hpp), filtered by constant-velocity Kalman filters and predicted to
// the publish time. Plain input and output structs and a result per frame (Ruckig style):
//
//   Tracker tracker(params, RobotShapes::fromUrdfFile(urdf, model.jointNames()));
//   TrackerInput in{cloud_view, X_BaseCamera, q_rad, joints_stamp_s, publish_time_s};
//   const TrackerOutput& out = tracker.update(in);   // out.result, out.diagnostic, out.confidence
//
// Bad input (tracker.hpp's TrackResult other than kTracked) gives a diagnostic naming the
// problem and the fix, confidence 0, and the last published palm and head unchanged (no jump:
// the positions are held, the velocities reported zero). A track that has had no accepted
// measurement for track_timeout_s is lost; the next measurement starts a new one
// (re-acquisition, without the gate). No ROS here: the node (cpp/nodes/tracker_node.cpp)
// wires topics, tf and parameters.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <optional>
#include <string>
#include <vector>

#include "hwall/tracking/kalman.hpp"
#include "hwall/tracking/robot_shapes.hpp"
#include "hwall/tracking/stages.hpp"
#include "hwall/tracking/tracker_params.hpp"

namespace hwall::tracking {

struct TrackerInput {
  CloudView cloud;
  Eigen::Isometry3d X_BaseCamera = Eigen::Isometry3d::Identity();  // optical frame in the base
  Eigen::VectorXd q_rad;           // measured joints nearest the cloud's stamp (RobotShapes order)
  double joints_stamp_s = 0.0;
  double publish_time_s = 0.0;     // predict to this time (latency compensation); <= stamp: no prediction
};

// Point counts after each stage (for diagnostics, the node's log and the benchmark).
struct StageCounts {
  std::size_t valid = 0, cropped = 0, after_floor = 0, voxels = 0, after_self_filter = 0;
  std::size_t clusters = 0, user = 0, hand = 0;
};

// CPU time of each stage in this frame (this thread's clock, ms): for the benchmark's
// per-stage figures. A stage not reached is 0.
struct StageTimes {
  double check_ms = 0, voxels_ms = 0, self_filter_ms = 0, cluster_ms = 0, user_ms = 0, hand_ms = 0, head_ms = 0,
         kalman_ms = 0;
};

struct TrackerOutput {
  TrackResult result = TrackResult::kNoUser;
  std::string diagnostic;          // empty when tracked
  double stamp_s = 0.0;            // the time the positions are for (publish time)
  Eigen::Vector3d p_BaseHead_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BasePalm_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_BaseHead_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_BasePalm_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_BasePalm = Eigen::Vector3d::Zero();  // zero if unknown
  double confidence = 0.0;         // [0, 1]; 0 = not tracked: ignore the positions
  bool track_lost = true;          // no live track (the next measurement re-acquires)
  bool back_of_hand_seen = false;
  // The share of the palm the robot hides where the live track expects it (palmHiddenFraction;
  // 0 without a live track). Half or more: see TrackerParams::hidden_match_m.
  double palm_hidden_fraction = 0.0;
  // This frame's palm and head as measured (before the filters; valid when result is
  // kTracked or kOutlier): for evaluation.
  Eigen::Vector3d p_BasePalmMeasured_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BaseHeadMeasured_m = Eigen::Vector3d::Zero();
  StageCounts counts;
  StageTimes times;
};

class Tracker {
 public:
  // Throws std::invalid_argument listing the bad parameters (validateTrackerParams).
  Tracker(TrackerParams params, RobotShapes robot);

  const TrackerOutput& update(const TrackerInput& input);
  const TrackerOutput& output() const { return out_; }
  const TrackerParams& params() const { return params_; }
  const RobotShapes& robot() const { return robot_; }
  // The last frame's user points (base frame; empty if none): the node's segmented cloud.
  const Cloud& userCloud() const { return user_cloud_; }
  const std::optional<FloorPlane>& floor() const { return floor_; }
  // Forgets the tracks and the floor (a new session, a moved camera).
  void reset();

 private:
  const TrackerOutput& reject(TrackResult result, std::string diagnostic, double stamp_s);

  TrackerParams params_;
  RobotShapes robot_;
  UserVolume volume_;
  std::optional<FloorPlane> floor_;
  Eigen::Isometry3d X_BaseCamera_floor_ = Eigen::Isometry3d::Identity();
  ConstantVelocityKalman palm_kf_, head_kf_;
  double last_accept_s_ = -1e300;
  int updates_ = 0;
  TrackerOutput out_;
  // Buffers reused frame to frame.
  Cloud cropped_, voxels_, user_cloud_;
  VoxelAccumulator voxel_sums_;
  std::vector<PosedShape> shapes_;
  std::vector<PosedShape> occluders_;  // the robot's shapes unpadded, without the (transparent) board
  // A hidden palm's hold: its expected place when it went out of sight, and since when.
  bool hold_ = false;
  Eigen::Vector3d p_held_ = Eigen::Vector3d::Zero();
  double hold_start_s_ = 0.0;
  std::vector<int> user_indices_;
};

}  // namespace hwall::tracking
