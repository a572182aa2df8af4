#include "hwall/tracking/tracker.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace hwall::tracking {

namespace {

std::string joinLines(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += "\n  " + l;
  return out;
}

bool poseMoved(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const double angle = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  return (a.translation() - b.translation()).norm() > 0.01 || angle > 0.5 * 3.14159265358979323846 / 180.0;
}

// This thread's CPU time (ms): the stage times.
double cpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// Adds the time since the last lap to `slot`.
struct Laps {
  double last = cpuMs();
  void lap(double& slot) {
    const double now = cpuMs();
    slot += now - last;
    last = now;
  }
};

}  // namespace

Tracker::Tracker(TrackerParams params, RobotShapes robot)
    : params_(std::move(params)),
      robot_(std::move(robot)),
      palm_kf_(params_.palm_accel_psd_m2_s3, params_.palm_meas_sigma_m),
      head_kf_(params_.head_accel_psd_m2_s3, params_.head_meas_sigma_m) {
  const std::vector<std::string> problems = validateTrackerParams(params_);
  if (!problems.empty()) throw std::invalid_argument("tracker parameters:" + joinLines(problems));
  volume_ = UserVolume::fromParams(params_);
}

void Tracker::reset() {
  floor_.reset();
  palm_kf_.reset();
  head_kf_.reset();
  last_accept_s_ = -1e300;
  updates_ = 0;
  hold_ = false;
  out_ = TrackerOutput{};
  user_cloud_.clear();
}

const TrackerOutput& Tracker::reject(TrackResult result, std::string diagnostic, double stamp_s) {
  // No jump: the last published positions are held; nothing is claimed about motion.
  out_.result = result;
  out_.diagnostic = std::move(diagnostic);
  if (std::isfinite(stamp_s)) out_.stamp_s = stamp_s;
  out_.v_BaseHead_mps.setZero();
  out_.v_BasePalm_mps.setZero();
  out_.confidence = 0.0;
  out_.track_lost = !(hold_ || stamp_s - last_accept_s_ <= params_.track_timeout_s);
  return out_;
}

const TrackerOutput& Tracker::update(const TrackerInput& in) {
  out_.counts = StageCounts{};
  out_.times = StageTimes{};
  Laps laps;
  user_cloud_.clear();
  const double stamp = in.cloud.stamp_s;
  std::string why;
  const TrackResult cloud_ok = checkCloud(in.cloud, params_, why, &out_.counts.valid);
  if (cloud_ok != TrackResult::kTracked) return reject(cloud_ok, why, stamp);
  if (!in.X_BaseCamera.matrix().allFinite())
    return reject(TrackResult::kBadInput, "the camera pose is not finite (check the camera's tf)", stamp);
  if (in.q_rad.size() != robot_.numJoints() || !in.q_rad.allFinite())
    return reject(TrackResult::kBadInput,
                  "joint state has " + std::to_string(in.q_rad.size()) + " values (need " +
                      std::to_string(robot_.numJoints()) + " finite ones, in the model's joint order)",
                  stamp);
  if (!(std::abs(stamp - in.joints_stamp_s) <= params_.max_joint_age_s)) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "joint state is %.3f s from the cloud's stamp (> max_joint_age_s %.3f s): the self-filter would miss "
                  "the arm (is /iiwa/joint_states flowing? are the clocks the same?)",
                  stamp - in.joints_stamp_s, params_.max_joint_age_s);
    return reject(TrackResult::kStaleJoints, line, stamp);
  }

  laps.lap(out_.times.check_ms);

  // Crop, floor, voxels: one pass over the image once the floor is known; until then (the
  // first frames, or the camera moved) the cropped points are gathered for the floor's fit.
  if (floor_ && poseMoved(X_BaseCamera_floor_, in.X_BaseCamera)) floor_.reset();  // the camera moved: refit
  if (!floor_) {
    cropToUserVolume(in.cloud, in.X_BaseCamera, volume_, cropped_);
    floor_ = fitFloor(cropped_, params_);
    X_BaseCamera_floor_ = in.X_BaseCamera;
  }
  out_.counts.after_floor = cropFloorVoxels(in.cloud, in.X_BaseCamera, volume_, floor_, params_.floor_distance_m,
                                            params_.voxel_m, voxel_sums_, &out_.counts.cropped);
  voxel_sums_.centroids(voxels_);
  out_.counts.voxels = voxels_.size();
  laps.lap(out_.times.voxels_ms);
  robot_.pose(in.q_rad, params_.self_filter_padding_m, shapes_);
  const std::optional<FrontOfBoard> board = robot_.frontOfBoard(in.q_rad, params_.board_front_margin_m);
  removeRobotPoints(shapes_, board, voxels_);
  out_.counts.after_self_filter = voxels_.size();
  laps.lap(out_.times.self_filter_ms);

  // The user. A hidden palm's hold keeps the track live, for at most hidden_hold_s.
  if (hold_ && !(stamp - hold_start_s_ <= params_.hidden_hold_s)) {
    hold_ = false;
    last_accept_s_ = -1e300;
  }
  const bool live = (hold_ || stamp - last_accept_s_ <= params_.track_timeout_s) && palm_kf_.initialised();
  const std::vector<ClusterInfo> clusters =
      clusterPoints(voxels_, params_.cluster_tolerance_m, params_.cluster_min_points);
  out_.counts.clusters = clusters.size();
  laps.lap(out_.times.cluster_ms);
  std::optional<Eigen::Vector3f> head_track;
  if (live && head_kf_.initialised()) head_track = head_kf_.positionAt(stamp).cast<float>();
  const TrackResult user_ok = chooseUser(voxels_, clusters, params_, head_track, user_indices_, why);
  if (user_ok != TrackResult::kTracked) return reject(user_ok, why, stamp);
  out_.counts.user = user_indices_.size();
  user_cloud_.points.reserve(user_indices_.size());
  for (int i : user_indices_) user_cloud_.points.push_back(voxels_.points[static_cast<std::size_t>(i)]);
  user_cloud_.width = static_cast<std::uint32_t>(user_cloud_.points.size());
  user_cloud_.height = 1;
  laps.lap(out_.times.user_ms);

  const Eigen::Vector3f p_BaseCamera = in.X_BaseCamera.translation().cast<float>();
  const Eigen::Vector3f top = topPoint(voxels_, user_indices_);
  // What can hide the hand from the camera: the robot's shapes, but not the transparent board.
  robot_.pose(in.q_rad, 0.0, occluders_);
  std::size_t kept = 0;
  for (std::size_t s = 0; s < occluders_.size(); ++s)
    if (robot_.shapes()[s].link != "board_link") occluders_[kept++] = occluders_[s];
  occluders_.resize(kept);
  HandMeasurement hand;
  const TrackResult hand_ok = findHand(voxels_, user_indices_, top, p_BaseCamera, params_, hand, why, board);
  out_.counts.hand = hand.indices.size();
  laps.lap(out_.times.hand_ms);
  Eigen::Vector3f head;
  const std::optional<Eigen::Vector3f> near = head_track ? head_track : std::optional<Eigen::Vector3f>(top);
  const bool head_ok = findHead(voxels_, user_indices_, hand.indices, near, p_BaseCamera, params_, head);
  laps.lap(out_.times.head_ms);
  if (!live) {
    palm_kf_.reset();
    head_kf_.reset();
    updates_ = 0;
  }
  // The head keeps its own filter going whatever the hand does.
  if (head_ok && (!head_kf_.initialised() || !live || head_kf_.innovation(stamp, head.cast<double>()) <= params_.gate_m))
    head_kf_.update(stamp, head.cast<double>());
  const Eigen::Vector3d z = hand.p_BasePalm_m.cast<double>();
  const bool hand_seen = hand_ok == TrackResult::kTracked && head_ok;
  // Where the live track expects the palm, and how much of it the robot hides there.
  out_.palm_hidden_fraction = 0.0;
  if (live) {
    const Eigen::Vector3d expected = hold_ ? p_held_ : palm_kf_.positionAt(stamp);
    out_.palm_hidden_fraction =
        palmHiddenFraction(occluders_, expected.cast<float>(), p_BaseCamera, params_.palm_radius_m, volume_);
    if (out_.palm_hidden_fraction >= 0.5) {
      const double apart_m = hand_seen ? (z - expected).norm() : std::numeric_limits<double>::infinity();
      if (apart_m > params_.hidden_match_m) {
        if (!hold_) {
          hold_ = true;
          hold_start_s_ = stamp;
          p_held_ = expected;
        }
        if (hand_seen) {
          out_.p_BasePalmMeasured_m = z;
          out_.p_BaseHeadMeasured_m = head.cast<double>();
        }
        char line[320];
        std::snprintf(line, sizeof line,
                      "the palm is hidden: %.0f %% of where the track expects it is hidden from the camera by the robot "
                      "(or out of the user volume), and %s; held there for up to hidden_hold_s %.1f s",
                      100.0 * out_.palm_hidden_fraction,
                      hand_seen ? ("the hand measured is " + std::to_string(static_cast<int>(std::lround(1e3 * apart_m))) +
                                   " mm from it (> hidden_match_m): not the palm")
                                      .c_str()
                                : "no hand is measured",
                      params_.hidden_hold_s);
        return reject(TrackResult::kHandHidden, line, stamp);
      }
    }
    if (hold_) {
      // The palm is out where it was held (or its place is in view again): the filter starts
      // afresh from this measurement (its velocity from before the hold is stale).
      hold_ = false;
      palm_kf_.reset();
      if (out_.palm_hidden_fraction < 0.5) updates_ = 0;
    }
  }
  if (hand_ok != TrackResult::kTracked) return reject(hand_ok, why, stamp);
  if (!head_ok) return reject(TrackResult::kNoUser, "the user's head is not seen (top of the user cut off?)", stamp);
  out_.p_BasePalmMeasured_m = z;
  out_.p_BaseHeadMeasured_m = head.cast<double>();
  if (live && palm_kf_.initialised() && palm_kf_.innovation(stamp, z) > params_.gate_m) {
    char line[200];
    std::snprintf(line, sizeof line, "palm measured %.2f m from the track's prediction (> gate_m %.2f m): rejected",
                  palm_kf_.innovation(stamp, z), params_.gate_m);
    return reject(TrackResult::kOutlier, line, stamp);
  }
  palm_kf_.update(stamp, z);
  last_accept_s_ = stamp;
  ++updates_;

  const double t_pub = std::clamp(in.publish_time_s, stamp, stamp + params_.max_prediction_s);
  out_.result = TrackResult::kTracked;
  out_.diagnostic.clear();
  out_.stamp_s = t_pub;
  out_.p_BasePalm_m = palm_kf_.positionAt(t_pub);
  out_.v_BasePalm_mps = palm_kf_.velocity();
  out_.p_BaseHead_m = head_kf_.positionAt(t_pub);
  out_.v_BaseHead_mps = head_kf_.velocity();
  out_.n_BasePalm = hand.n_BasePalm.cast<double>();
  out_.back_of_hand_seen = hand.back_seen;
  out_.track_lost = false;
  const double points = std::min(1.0, static_cast<double>(hand.face_points) / params_.hand_full_points);
  const double warm = std::min(1.0, static_cast<double>(updates_) / params_.warmup_updates);
  // Times the share of the expected palm the camera sees (at least 0.1: a measurement accepted
  // is a hand).
  const double seen = std::max(0.1, 1.0 - out_.palm_hidden_fraction);
  out_.confidence = std::clamp(points * warm * seen, 0.0, 1.0);
  laps.lap(out_.times.kalman_ms);
  return out_;
}

}  // namespace hwall::tracking
