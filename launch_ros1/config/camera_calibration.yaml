# `hwall calibrate camera` (docs/tracking.md, "Camera calibration") and bench_camera_calibration.
# The arm poses: walls the haptic controller brings the board to, one after the other (base
# frame iiwa_link_0, like the session files' targets; each REACHABLE on
# maps/iiwa7_board_roll_fixed.hwmap: `hwall map query MAP X Y Z --yaw-deg YAW`). The
# controller moves the arm there with its own limits (robot.launch first_run:=true: 0.05 m/s),
# and a cloud is taken once the arm has been still for settle_s. Another rig or map: other walls.
poses:
  - {contact_m: [0.80, 0.00, 0.50], yaw_deg: 0}
  - {contact_m: [0.70, 0.30, 0.65], yaw_deg: 25}
  - {contact_m: [0.70, -0.30, 0.35], yaw_deg: -25}
  - {contact_m: [0.60, 0.15, 0.80], yaw_deg: 10}
settle_s: 1.0                 # the arm still (every joint below still_rad_s) this long before a cloud is taken
still_rad_s: 0.01
move_timeout_s: 30.0          # a pose not reached (still) within this is an error
