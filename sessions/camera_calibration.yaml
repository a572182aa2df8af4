# The simulated rig for `hwall calibrate camera` (docs/tracking.md, "Camera calibration"): no
# targets of its own (session.launch targets:=none: the calibration sends the walls), the user
# standing aside. Format: cpp/sim/include/hwall/sim/scripted_targets.hpp.
#   roslaunch hwall session.launch session:=$(rospack find hwall)/sessions/camera_calibration.yaml \
#       targets:=none camera:=true camera_pose_error_m:="[0.03, -0.02, 0.01]" camera_pose_error_rad:="[0.0, 0.03, 0.01]"
name: camera_calibration
scenario: ../scenarios/camera_calibration.yaml
base_in_world_m: [0.0, 0.0, 0.84]
end_margin_s: 1.0
targets: []
