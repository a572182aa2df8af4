#include "hwall/tracking/tracker_params.hpp"

#include <cmath>
#include <cstdio>

namespace hwall::tracking {

std::vector<TrackerField> trackerFields(TrackerParams& p) {
  auto d = [](const char* name, double& v, double lo, double hi, const char* unit, const char* meaning) {
    TrackerField f{name, &v, nullptr, lo, hi, unit, meaning};
    return f;
  };
  auto i = [](const char* name, int& v, double lo, double hi, const char* unit, const char* meaning) {
    TrackerField f{name, nullptr, &v, lo, hi, unit, meaning};
    return f;
  };
  return {
      i("expected_width", p.expected_width, 16, 4096, "px", "the organised cloud's width (Kinect: 640)"),
      i("expected_height", p.expected_height, 16, 4096, "px", "the organised cloud's height (Kinect: 480)"),
      d("max_joint_age_s", p.max_joint_age_s, 0.001, 0.5, "s", "joint state this far from the cloud's stamp is stale"),
      d("volume_min_x_m", p.volume_min_x_m, -5, 5, "m", "user volume, base frame"),
      d("volume_max_x_m", p.volume_max_x_m, -5, 10, "m", "user volume, base frame"),
      d("volume_min_y_m", p.volume_min_y_m, -10, 10, "m", "user volume, base frame"),
      d("volume_max_y_m", p.volume_max_y_m, -10, 10, "m", "user volume, base frame"),
      d("volume_min_z_m", p.volume_min_z_m, -3, 3, "m", "user volume, base frame"),
      d("volume_max_z_m", p.volume_max_z_m, -3, 4, "m", "user volume, base frame"),
      d("self_filter_padding_m", p.self_filter_padding_m, 0.0, 0.2, "m", "robot self-filter padding (Kinect noise at 3 m: 14 mm)"),
      d("board_front_margin_m", p.board_front_margin_m, -0.02, 0.05, "m", "points this far in front of the board's face are never the robot"),
      d("floor_search_max_z_m", p.floor_search_max_z_m, -3, 1, "m", "floor candidates below this base z"),
      d("floor_ransac_threshold_m", p.floor_ransac_threshold_m, 0.002, 0.1, "m", "RANSAC inlier distance"),
      d("floor_max_tilt_deg", p.floor_max_tilt_deg, 0.5, 45, "deg", "the floor's largest tilt from base horizontal"),
      d("floor_distance_m", p.floor_distance_m, 0.0, 0.3, "m", "points this close above the floor are removed"),
      i("floor_min_points", p.floor_min_points, 10, 1000000, "points", "fewer floor candidates or inliers: no floor yet"),
      d("voxel_m", p.voxel_m, 0.002, 0.05, "m", "voxel-grid leaf size"),
      d("cluster_tolerance_m", p.cluster_tolerance_m, 0.005, 0.2, "m", "Euclidean clustering distance (> voxel_m)"),
      i("cluster_min_points", p.cluster_min_points, 1, 100000, "points", "smaller clusters are dropped"),
      i("person_min_points", p.person_min_points, 10, 1000000, "points", "a person's cluster at least this big"),
      d("person_min_height_m", p.person_min_height_m, 0.2, 2.5, "m", "a person's cluster at least this tall"),
      d("user_merge_radius_m", p.user_merge_radius_m, 0.0, 2.0, "m", "small clusters this close (horizontal) to the top join the user"),
      d("person_separation_m", p.person_separation_m, 0.0, 1.5, "m", "person-like clusters whose footprints come this close are one person"),
      d("head_radius_m", p.head_radius_m, 0.05, 0.2, "m", "head sphere radius"),
      d("head_cap_m", p.head_cap_m, 0.03, 0.4, "m", "top of the user fitted as the head"),
      d("reach_min_m", p.reach_min_m, 0.0, 1.0, "m", "a reaching hand is this far ahead of the head (horizontal)"),
      d("hand_radius_m", p.hand_radius_m, 0.03, 0.3, "m", "hand points within this of the extremity"),
      d("hand_depth_m", p.hand_depth_m, 0.01, 0.3, "m", "hand points within this behind the extremity"),
      d("palm_face_band_m", p.palm_face_band_m, 0.002, 0.1, "m", "depth of the face the palm is measured on"),
      d("hand_thickness_m", p.hand_thickness_m, 0.0, 0.08, "m", "palm to back of the hand"),
      i("hand_min_points", p.hand_min_points, 1, 10000, "points", "fewer: the hand is hidden"),
      i("hand_full_points", p.hand_full_points, 1, 100000, "points", "this many: full confidence (>= hand_min_points)"),
      d("normal_max_flatness", p.normal_max_flatness, 0.0, 1.0, "", "palm normal estimated below this eigenvalue ratio"),
      d("palm_accel_psd_m2_s3", p.palm_accel_psd_m2_s3, 1e-3, 1e4, "m^2/s^3", "palm's white-acceleration spectral density"),
      d("head_accel_psd_m2_s3", p.head_accel_psd_m2_s3, 1e-3, 1e4, "m^2/s^3", "head's white-acceleration spectral density"),
      d("palm_meas_sigma_m", p.palm_meas_sigma_m, 1e-4, 0.1, "m", "palm measurement noise"),
      d("head_meas_sigma_m", p.head_meas_sigma_m, 1e-4, 0.1, "m", "head measurement noise"),
      d("gate_m", p.gate_m, 0.01, 2.0, "m", "measurements farther from the prediction are rejected"),
      d("track_timeout_s", p.track_timeout_s, 0.01, 5.0, "s", "no accepted measurement this long: track lost"),
      d("max_prediction_s", p.max_prediction_s, 0.0, 0.5, "s", "longest prediction to the publish time"),
      i("warmup_updates", p.warmup_updates, 1, 100, "updates", "confidence ramps over a new track's first updates"),
      d("palm_radius_m", p.palm_radius_m, 0.005, 0.1, "m", "the palm's extent tested for the robot hiding it"),
      d("hidden_match_m", p.hidden_match_m, 0.005, 0.5, "m", "with the expected palm hidden, a hand farther than this is not it"),
      d("hidden_hold_s", p.hidden_hold_s, 0.0, 10.0, "s", "a hidden palm's place is held at most this long"),
  };
}

std::vector<std::string> validateTrackerParams(const TrackerParams& params) {
  TrackerParams copy = params;
  std::vector<std::string> problems;
  for (const TrackerField& f : trackerFields(copy)) {
    const double v = f.value_d ? *f.value_d : static_cast<double>(*f.value_i);
    if (!(std::isfinite(v) && v >= f.min && v <= f.max)) {
      char line[320];
      std::snprintf(line, sizeof line, "%s = %g %s is outside %g .. %g (%s)", f.name, v, f.unit, f.min, f.max, f.meaning);
      problems.emplace_back(line);
    }
  }
  auto order = [&](const char* lo_name, double lo, const char* hi_name, double hi) {
    if (!(lo < hi)) problems.push_back(std::string(lo_name) + " must be < " + hi_name + " (the user volume is empty)");
  };
  order("volume_min_x_m", params.volume_min_x_m, "volume_max_x_m", params.volume_max_x_m);
  order("volume_min_y_m", params.volume_min_y_m, "volume_max_y_m", params.volume_max_y_m);
  order("volume_min_z_m", params.volume_min_z_m, "volume_max_z_m", params.volume_max_z_m);
  if (!(params.cluster_tolerance_m > params.voxel_m))
    problems.push_back("cluster_tolerance_m must be > voxel_m (neighbouring voxels would not join)");
  if (params.hand_full_points < params.hand_min_points)
    problems.push_back("hand_full_points must be >= hand_min_points");
  if (params.camera_frame.empty()) problems.push_back("camera_frame is empty (the cloud's frame, camera_depth_optical_frame)");
  return problems;
}

}  // namespace hwall::tracking
