# Parameters of hwall_tracker_node (launch_ros1/session.launch and sim.launch with tracking:=camera).
# Each key is a field of hwall::tracking::TrackerParams; names, ranges, units and meanings are
# hwall::tracking::trackerFields (cpp/core/src/tracking/tracker_params.cpp), docs/tracking.md explains
# the stages. A value outside its range or an unknown key stops the node naming it.
# Frames: the robot base (iiwa_link_0). These are the defaults the benchmark measures.
camera_frame: camera_depth_optical_frame
expected_width: 640        # 16 .. 4096 px: the organised cloud's width (Kinect: 640)
expected_height: 480        # 16 .. 4096 px: the organised cloud's height (Kinect: 480)
max_joint_age_s: 0.05       # 0.001 .. 0.5 s: joint state this far from the cloud's stamp is stale
volume_min_x_m: 0.15       # -5 .. 5 m: user volume, base frame
volume_max_x_m: 3.5        # -5 .. 10 m: user volume, base frame
volume_min_y_m: -1.5       # -10 .. 10 m: user volume, base frame
volume_max_y_m: 1.5        # -10 .. 10 m: user volume, base frame
volume_min_z_m: -0.95      # -3 .. 3 m: user volume, base frame
volume_max_z_m: 1.4        # -3 .. 4 m: user volume, base frame
self_filter_padding_m: 0.04       # 0.0 .. 0.2 m: robot self-filter padding (Kinect noise at 3 m: 14 mm)
board_front_margin_m: -0.005     # -0.02 .. 0.05 m: points this far in front of the board's face are never the robot
floor_search_max_z_m: -0.6       # -3 .. 1 m: floor candidates below this base z
floor_ransac_threshold_m: 0.02       # 0.002 .. 0.1 m: RANSAC inlier distance
floor_max_tilt_deg: 10.0       # 0.5 .. 45 deg: the floor's largest tilt from base horizontal
floor_distance_m: 0.05       # 0.0 .. 0.3 m: points this close above the floor are removed
floor_min_points: 500        # 10 .. 1000000 points: fewer floor candidates or inliers: no floor yet
voxel_m: 0.012      # 0.002 .. 0.05 m: voxel-grid leaf size
cluster_tolerance_m: 0.04       # 0.005 .. 0.2 m: Euclidean clustering distance (> voxel_m)
cluster_min_points: 20         # 1 .. 100000 points: smaller clusters are dropped
person_min_points: 400        # 10 .. 1000000 points: a person's cluster at least this big
person_min_height_m: 0.6        # 0.2 .. 2.5 m: a person's cluster at least this tall
user_merge_radius_m: 1.0        # 0.0 .. 2.0 m: small clusters this close (horizontal) to the top join the user
person_separation_m: 0.1        # 0.0 .. 1.5 m: person-like clusters whose footprints come this close are one person
head_radius_m: 0.10       # 0.05 .. 0.2 m: head sphere radius
head_cap_m: 0.15       # 0.03 .. 0.4 m: top of the user fitted as the head
reach_min_m: 0.25       # 0.0 .. 1.0 m: a reaching hand is this far ahead of the head (horizontal)
hand_radius_m: 0.09       # 0.03 .. 0.3 m: hand points within this of the extremity
hand_depth_m: 0.07       # 0.01 .. 0.3 m: hand points within this behind the extremity
palm_face_band_m: 0.02       # 0.002 .. 0.1 m: depth of the face the palm is measured on
hand_thickness_m: 0.025      # 0.0 .. 0.08 m: palm to back of the hand
hand_min_points: 8          # 1 .. 10000 points: fewer: the hand is hidden
hand_full_points: 30         # 1 .. 100000 points: this many: full confidence (>= hand_min_points)
normal_max_flatness: 0.35       # 0.0 .. 1.0 : palm normal estimated below this eigenvalue ratio
palm_accel_psd_m2_s3: 40.0       # 1e-3 .. 1e4 m^2/s^3: palm's white-acceleration spectral density
head_accel_psd_m2_s3: 2.0        # 1e-3 .. 1e4 m^2/s^3: head's white-acceleration spectral density
palm_meas_sigma_m: 0.006      # 1e-4 .. 0.1 m: palm measurement noise
head_meas_sigma_m: 0.012      # 1e-4 .. 0.1 m: head measurement noise
gate_m: 0.3        # 0.01 .. 2.0 m: measurements farther from the prediction are rejected
track_timeout_s: 0.3        # 0.01 .. 5.0 s: no accepted measurement this long: track lost
max_prediction_s: 0.1        # 0.0 .. 0.5 s: longest prediction to the publish time
warmup_updates: 3          # 1 .. 100 updates: confidence ramps over a new track's first updates
palm_radius_m: 0.035     # 0.005 .. 0.1 m: the palm's extent tested for the robot hiding it
hidden_match_m: 0.08      # 0.005 .. 0.5 m: with the expected palm hidden, a hand farther than this is not it
hidden_hold_s: 2.0        # 0.0 .. 10.0 s: a hidden palm's place is held at most this long
