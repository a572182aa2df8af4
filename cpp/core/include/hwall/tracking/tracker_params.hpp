// Parameters of the depth-camera tracker (hwall::tracking), each with its valid range, unit
// and meaning written once here: the node reads them from launch_ros1/config/tracker.yaml by
// this list, the benchmark and the tests use the same defaults, validateTrackerParams()
// names every bad one. Frames: the robot base (iiwa_link_0) unless the name says otherwise.
#pragma once

#include <string>
#include <vector>

namespace hwall::tracking {

struct TrackerParams {
  // Input contract.
  int expected_width = 640;   // organised cloud, pixels
  int expected_height = 480;
  std::string camera_frame = "camera_depth_optical_frame";
  double max_joint_age_s = 0.05;  // joint state older (or newer) than the cloud by more: stale
  // User volume (crop), base frame. The default holds the floor below the base (z = -0.84 m on
  // the cart) up to above a 1.95 m user's head, from in front of the cart to 3.5 m out; the
  // room's walls (x 5 m, y +-3.5 m) lie outside it.
  double volume_min_x_m = 0.15, volume_max_x_m = 3.5;
  double volume_min_y_m = -1.5, volume_max_y_m = 1.5;
  double volume_min_z_m = -0.95, volume_max_z_m = 1.4;
  // Robot self-filter: points within this of a URDF collision shape posed at the joints.
  double self_filter_padding_m = 0.04;
  // In front of the board (its user-side face, within its rectangle) nothing is the robot:
  // points more than board_front_margin_m in front of that face are kept whatever the padding
  // (the palm on the board sits within the padding of the board and the tool behind it).
  // Negative: also the points that noise put that far behind the face (into the 5 mm board).
  double board_front_margin_m = -0.005;
  // Floor: a RANSAC plane (within floor_max_tilt_deg of horizontal) fitted once on the points
  // below floor_search_max_z_m; points within floor_distance_m above it are removed.
  double floor_search_max_z_m = -0.6;
  double floor_ransac_threshold_m = 0.02;
  double floor_max_tilt_deg = 10.0;
  double floor_distance_m = 0.05;
  int floor_min_points = 500;
  // Downsampling and clustering.
  double voxel_m = 0.012;
  double cluster_tolerance_m = 0.04;
  int cluster_min_points = 20;
  // A person: a cluster at least this big and this tall; smaller clusters within
  // user_merge_radius_m (horizontal) of the person's top join the user (an arm cut off by the
  // robot in front of it).
  int person_min_points = 400;
  // 0.6 m: seen from behind the robot, the cart hides the legs; a 1.5 m user shows about 0.7 m.
  double person_min_height_m = 0.6;
  double user_merge_radius_m = 1.0;
  // Person-like clusters whose footprints on the floor plane come this close (their occupied
  // cells of this size touch) are one person that the robot's arm, seen in front of it, cuts
  // in two; two people stand farther apart. 0: every person-like cluster is a person.
  double person_separation_m = 0.1;
  // Head: a sphere of head_radius_m fitted to the top head_cap_m of the user.
  double head_radius_m = 0.10;
  double head_cap_m = 0.15;
  // Hand: the user's extremity toward the robot, at least reach_min_m (horizontal) ahead of
  // the head; the hand's points lie within hand_radius_m of it and hand_depth_m behind it.
  double reach_min_m = 0.25;
  double hand_radius_m = 0.09;
  double hand_depth_m = 0.07;
  double palm_face_band_m = 0.02;    // the palm's (or back's) face: this thick along the normal, about its median
  double hand_thickness_m = 0.025;   // palm to back of the hand (the bias when the back is seen)
  int hand_min_points = 8;           // fewer: the hand is hidden
  int hand_full_points = 30;         // this many or more: full confidence
  double normal_max_flatness = 0.35; // normal estimated if lambda_min / lambda_mid below this
  // Kalman filters (constant velocity, white-acceleration process noise).
  double palm_accel_psd_m2_s3 = 40.0;
  double head_accel_psd_m2_s3 = 2.0;
  double palm_meas_sigma_m = 0.006;
  double head_meas_sigma_m = 0.012;
  double gate_m = 0.3;               // a measurement this far from the prediction is rejected
  double track_timeout_s = 0.3;      // no accepted measurement this long: the track is lost
  double max_prediction_s = 0.1;     // prediction to the publish time at most this far ahead
  int warmup_updates = 3;            // confidence ramps up over the first updates of a track
  // The palm hidden by the robot (or out of the volume): where a live track expects the palm,
  // palmHiddenFraction of a palm of palm_radius_m about it. Half of it or more hidden: a hand
  // measured farther than hidden_match_m from that place is not the palm (the forearm beside
  // the arm or the tool that hides it): confidence 0, the palm held where it was (no jump), and
  // the expected place kept while it stays hidden, for at most hidden_hold_s (then the track is
  // lost and the next measurement starts a new one). A measurement near it is accepted, its
  // confidence times the share seen.
  double palm_radius_m = 0.035;
  double hidden_match_m = 0.08;
  double hidden_hold_s = 2.0;
};

// One field of TrackerParams: its key in tracker.yaml, valid range (inclusive), unit, meaning.
struct TrackerField {
  const char* name;
  double* value_d = nullptr;  // exactly one of value_d / value_i is set
  int* value_i = nullptr;
  double min;
  double max;
  const char* unit;
  const char* meaning;
};
// Every numeric field (camera_frame is the one string: key "camera_frame").
std::vector<TrackerField> trackerFields(TrackerParams& params);
// One line per problem ("name = value unit is outside min .. max (meaning)" and the cross
// checks: volume min < max); empty when the parameters are valid.
std::vector<std::string> validateTrackerParams(const TrackerParams& params);

}  // namespace hwall::tracking
